#include "dsf/core/spec.h"

#include <gtest/gtest.h>

namespace dsf {
namespace {

TEST(ParseSpec, ReadsBareNames) {
  const auto s = ParseSpec(" four_room ");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->name, "four_room");
  EXPECT_TRUE(s->args.empty());
}

TEST(ParseSpec, ReadsPositionalAndKeyedArguments) {
  const auto s = ParseSpec("random_mdp(states=20, actions=3,seed = 7)");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->name, "random_mdp");
  ASSERT_EQ(s->args.size(), 3u);
  EXPECT_EQ(s->args[0], (std::pair<std::string, std::string>{"states", "20"}));
  EXPECT_EQ(s->args[2], (std::pair<std::string, std::string>{"seed", "7"}));
  const auto c = ParseSpec("cvar(0.25)");
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->args[0], (std::pair<std::string, std::string>{"", "0.25"}));
}

TEST(ParseSpec, RejectsMalformedText) {
  EXPECT_FALSE(ParseSpec("").ok());
  EXPECT_FALSE(ParseSpec("cvar(0.25").ok());
  EXPECT_FALSE(ParseSpec("cvar(0.25)x").ok());
  EXPECT_FALSE(ParseSpec("f(a,,b)").ok());
  EXPECT_FALSE(ParseSpec("f(=3)").ok());
  EXPECT_FALSE(ParseSpec("f((1))").ok());
}

TEST(SpecNumbers, ParseOrNameTheKey) {
  EXPECT_DOUBLE_EQ(*SpecDouble("beta", "0.75"), 0.75);
  EXPECT_EQ(*SpecInt("levels", "21"), 21);
  const auto bad = SpecInt("levels", "2.5");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("levels"), std::string::npos);
}

}  // namespace
}  // namespace dsf
