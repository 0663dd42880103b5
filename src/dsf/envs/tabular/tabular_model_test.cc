#include "dsf/envs/tabular/tabular_model.h"

#include <gtest/gtest.h>

#include <cmath>

namespace dsf {
namespace {

// One state, two actions: a0 has outcomes 0.25 / 0.75, a1 one outcome.
TabularModel TwoOutcomes() {
  TabularModel m;
  m.num_states = 1;
  m.num_actions = 2;
  m.feature_dim = 1;
  m.initial = {1.0};
  m.begin = {0, 2, 3};
  m.prob = {0.25, 0.75, 1.0};
  m.next = {0, 0, 0};
  m.terminal = {0, 1, 0};
  m.phi = {1.0, 2.0, 3.0};
  return m;
}

TEST(TabularModel, ValidatesAConsistentModel) {
  EXPECT_TRUE(TwoOutcomes().Validate().ok());
}

TEST(TabularModel, RejectsProbabilitiesThatDoNotSumToOne) {
  TabularModel m = TwoOutcomes();
  m.prob[1] = 0.7;
  const Status s = m.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("sum to 0.95"), std::string::npos) << s.message();
  m = TwoOutcomes();
  m.prob[0] = -0.25;
  m.prob[1] = 1.25;
  EXPECT_FALSE(m.Validate().ok());
  m = TwoOutcomes();
  m.initial = {0.5};
  EXPECT_FALSE(m.Validate().ok());
}

TEST(TabularModel, RejectsBadShapesAndStates) {
  TabularModel m = TwoOutcomes();
  m.next[2] = 1;
  EXPECT_NE(m.Validate().message().find("out of range"), std::string::npos);
  m = TwoOutcomes();
  m.phi.pop_back();
  EXPECT_FALSE(m.Validate().ok());
  m = TwoOutcomes();
  m.begin = {0, 3, 3};
  m.prob = {0.25, 0.5, 0.25};
  EXPECT_NE(m.Validate().message().find("no outcomes"), std::string::npos);
  m = TwoOutcomes();
  m.phi[0] = std::nan("");
  EXPECT_FALSE(m.Validate().ok());
}

TEST(SampleOutcome, DrawsByProbability) {
  // 0.25 / 0.75 over 40000 draws: the count of outcome 0 has sd
  // sqrt(40000·0.25·0.75) ≈ 86.6; allow 4 sd around 10000
  const TabularModel m = TwoOutcomes();
  Rng rng(1);
  int zeros = 0;
  for (int i = 0; i < 40000; ++i) zeros += SampleOutcome(m, 0, 0, rng) == 0;
  EXPECT_NEAR(zeros, 10000, 4 * 86.6);
}

TEST(SampleOutcome, DrawsNothingForASingleOutcome) {
  const TabularModel m = TwoOutcomes();
  Rng rng(2);
  Rng copy = rng;
  EXPECT_EQ(SampleOutcome(m, 0, 1, rng), 2);
  EXPECT_EQ(rng.NextU64(), copy.NextU64());
}

}  // namespace
}  // namespace dsf
