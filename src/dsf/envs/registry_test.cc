#include "dsf/envs/registry.h"

#include <gtest/gtest.h>

#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {
namespace {

TEST(Registry, ListsEveryEnvironmentWithItsParameters) {
  const std::vector<EnvInfo> envs = ListEnvironments();
  ASSERT_GE(envs.size(), 3u);
  EXPECT_EQ(envs[0].name, "deep_sea_treasure");
  EXPECT_EQ(envs[1].name, "four_room");
  EXPECT_EQ(envs[2].name, "random_mdp");
  EXPECT_EQ(envs[2].parameters,
            "states=20, actions=3, features=2, branches=3, variants=2, "
            "terminal=0.05, seed=0");
  for (const EnvInfo& e : envs) EXPECT_FALSE(e.help.empty()) << e.name;
}

TEST(Registry, MakesEnvironmentsWithTheirSpecs) {
  // docs/design.md §4.1: DST 2 features, γ 0.99, 100 steps; FourRoom obs 14
  auto dst = MakeEnvironment("deep_sea_treasure");
  ASSERT_TRUE(dst.ok()) << dst.status().message();
  EXPECT_EQ((*dst)->Spec().name, "deep_sea_treasure");
  EXPECT_EQ((*dst)->Spec().feature_dim, 2);
  EXPECT_EQ((*dst)->Spec().max_steps, 100);
  EXPECT_DOUBLE_EQ((*dst)->Spec().gamma, 0.99);
  auto mdp = MakeEnvironment("random_mdp(states=5, actions=2, seed=7)");
  ASSERT_TRUE(mdp.ok()) << mdp.status().message();
  EXPECT_EQ((*mdp)->Spec().num_states, 5);
  EXPECT_EQ((*mdp)->Spec().obs_dim, 5);
  EXPECT_EQ((*mdp)->Spec().num_actions, 2);
  EXPECT_EQ((*mdp)->Model()->num_actions, 2);
}

TEST(Registry, NormalizesTheNameToNonDefaultParameters) {
  EXPECT_EQ(MakeEnvironment(" random_mdp ( seed = 7, states=05 ) ")
                .value()
                ->Spec()
                .name,
            "random_mdp(states=5,seed=7)");
  EXPECT_EQ(
      MakeEnvironment("random_mdp(seed=0,terminal=0.05)").value()->Spec().name,
      "random_mdp");
  EXPECT_EQ(MakeEnvironment("random_mdp(terminal=0.1)").value()->Spec().name,
            "random_mdp(terminal=0.1)");
}

TEST(Registry, DeepSeaTreasureObservationParameters) {
  auto one_hot = MakeEnvironment("deep_sea_treasure(one_hot=1)");
  ASSERT_TRUE(one_hot.ok()) << one_hot.status().message();
  EXPECT_EQ((*one_hot)->Spec().obs_dim, 72);
  EXPECT_EQ((*one_hot)->Spec().name, "deep_sea_treasure(one_hot=1)");
  auto bad = MakeEnvironment("deep_sea_treasure(one_hot=2)");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("must be 0 (coordinates) or 1"),
            std::string::npos)
      << bad.status().message();
  auto zero = MakeEnvironment("deep_sea_treasure(scale=0)");
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.status().message().find("scale must be"), std::string::npos)
      << zero.status().message();
}

TEST(Registry, UnknownNameListsEveryEnvironment) {
  auto env = MakeEnvironment("four_rooms");
  ASSERT_FALSE(env.ok());
  EXPECT_EQ(env.status().code(), StatusCode::kNotFound);
  EXPECT_NE(
      env.status().message().find("deep_sea_treasure, four_room, random_mdp"),
      std::string::npos)
      << env.status().message();
}

TEST(Registry, UnknownParameterListsTheEnvironmentsParameters) {
  auto env = MakeEnvironment("random_mdp(size=3)");
  ASSERT_FALSE(env.ok());
  EXPECT_NE(env.status().message().find("'size'"), std::string::npos);
  EXPECT_NE(env.status().message().find("states=20, actions=3"),
            std::string::npos)
      << env.status().message();
  auto four = MakeEnvironment("four_room(seed=1)");
  ASSERT_FALSE(four.ok());
  EXPECT_NE(four.status().message().find("takes no parameters"),
            std::string::npos);
}

TEST(Registry, RejectsBadValuesClearly) {
  const auto message = [](const char* spec) {
    auto env = MakeEnvironment(spec);
    EXPECT_FALSE(env.ok()) << spec;
    return env.ok() ? std::string() : env.status().message();
  };
  EXPECT_NE(message("random_mdp(states=1)").find("states >= 2"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(features=0)").find("features >= 1"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(branches=0)").find("branches"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(terminal=1)").find("0 <= terminal < 1"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(states=2.5)").find("not an integer"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(3)").find("needs a key"), std::string::npos);
  EXPECT_NE(message("random_mdp(seed=1,seed=2)").find("twice"),
            std::string::npos);
  EXPECT_NE(message("random_mdp(seed=1").find("')'"), std::string::npos);
}

}  // namespace
}  // namespace dsf
