#include "dsf/envs/action_discretizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace dsf {
namespace {

std::vector<double> ControlVector(const ActionDiscretizer& a, int i) {
  const auto c = a.Control(i);
  return std::vector<double>(c.begin(), c.end());
}

TEST(ActionDiscretizer, GridOfThreeLevelsOnTwoActuatorsIsInProductOrder) {
  const auto grid = ActionDiscretizer::Grid(2, 3);
  ASSERT_TRUE(grid.ok()) << grid.status().message();
  ASSERT_EQ(grid->size(), 9);
  ASSERT_EQ(grid->num_actuators(), 2);
  // the last actuator varies fastest
  const std::vector<std::vector<double>> expected = {{-1, -1}, {-1, 0}, {-1, 1},
                                                     {0, -1},  {0, 0},  {0, 1},
                                                     {1, -1},  {1, 0},  {1, 1}};
  for (int i = 0; i < 9; ++i) EXPECT_EQ(ControlVector(*grid, i), expected[i]);
}

TEST(ActionDiscretizer, GridIndexIsTheMixedRadixNumberOfTheLevels) {
  const auto grid = ActionDiscretizer::Grid(3, 7);
  ASSERT_TRUE(grid.ok());
  ASSERT_EQ(grid->size(), 343);
  // index = l0·49 + l1·7 + l2 with value −1 + 2l/6
  const int l0 = 2, l1 = 6, l2 = 3;
  const auto c = grid->Control(l0 * 49 + l1 * 7 + l2);
  EXPECT_DOUBLE_EQ(c[0], -1.0 + 2.0 * 2 / 6);
  EXPECT_EQ(c[1], 1.0);
  EXPECT_EQ(c[2], 0.0);  // the middle level of an odd grid is exactly zero
}

TEST(ActionDiscretizer, IndexInvertsControl) {
  const auto grid = ActionDiscretizer::Grid(3, 21);
  ASSERT_TRUE(grid.ok());
  EXPECT_EQ(grid->size(), 9261);
  for (int i = 0; i < grid->size(); ++i) {
    ASSERT_EQ(grid->Index(grid->Control(i)), i);
  }
  const std::vector<double> outside = {0.0, 0.0, 0.01};
  EXPECT_EQ(grid->Index(outside), -1);
  const std::vector<double> too_short = {0.0, 0.0};
  EXPECT_EQ(grid->Index(too_short), -1);
}

TEST(ActionDiscretizer, TwoLevelsAreTheCorners) {
  const auto grid = ActionDiscretizer::Grid(1, 2);
  ASSERT_TRUE(grid.ok());
  ASSERT_EQ(grid->size(), 2);
  EXPECT_EQ(grid->Control(0)[0], -1.0);
  EXPECT_EQ(grid->Control(1)[0], 1.0);
}

TEST(ActionDiscretizer, GridRejectsBadArguments) {
  const auto one_level = ActionDiscretizer::Grid(3, 1);
  ASSERT_FALSE(one_level.ok());
  EXPECT_EQ(one_level.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(one_level.status().message().find("levels"), std::string::npos);
  EXPECT_FALSE(ActionDiscretizer::Grid(0, 3).ok());
  EXPECT_FALSE(ActionDiscretizer::Grid(2, -4).ok());
  // 2^21 actions is past the cap; 2^20 is on it
  EXPECT_FALSE(ActionDiscretizer::Grid(21, 2).ok());
  EXPECT_FALSE(ActionDiscretizer::Grid(3, 1 << 20).ok());
  EXPECT_TRUE(ActionDiscretizer::Grid(1, 1 << 20).ok());
}

TEST(ActionDiscretizer, FromListKeepsTheOrderGiven) {
  const auto list =
      ActionDiscretizer::FromList({{0.5, -0.25}, {1.0, 1.0}, {0.0, 0.0}});
  ASSERT_TRUE(list.ok()) << list.status().message();
  ASSERT_EQ(list->size(), 3);
  ASSERT_EQ(list->num_actuators(), 2);
  EXPECT_EQ(ControlVector(*list, 0), (std::vector<double>{0.5, -0.25}));
  EXPECT_EQ(ControlVector(*list, 2), (std::vector<double>{0.0, 0.0}));
  const std::vector<double> c = {1.0, 1.0};
  EXPECT_EQ(list->Index(c), 1);
}

TEST(ActionDiscretizer, FromListRejectsBadLists) {
  EXPECT_FALSE(ActionDiscretizer::FromList({}).ok());
  EXPECT_FALSE(ActionDiscretizer::FromList({{}}).ok());
  EXPECT_FALSE(ActionDiscretizer::FromList({{0.0, 0.0}, {0.0}}).ok());
  EXPECT_FALSE(ActionDiscretizer::FromList({{1.5}}).ok());
  EXPECT_FALSE(ActionDiscretizer::FromList({{std::nan("")}}).ok());
}

TEST(ActionDiscretizerDeathTest, ControlOutOfRangeAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto grid = ActionDiscretizer::Grid(2, 3);
  ASSERT_TRUE(grid.ok());
  EXPECT_DEATH(grid->Control(9), "check failed");
  EXPECT_DEATH(grid->Control(-1), "check failed");
}

}  // namespace
}  // namespace dsf
