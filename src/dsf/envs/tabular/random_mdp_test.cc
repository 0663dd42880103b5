#include "dsf/envs/tabular/random_mdp.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

namespace dsf {
namespace {

TEST(RandomMdp, SameSeedGivesTheSameModel) {
  RandomMdpConfig config;
  config.seed = 7;
  const auto a = MakeRandomMdpModel(config);
  const auto b = MakeRandomMdpModel(config);
  EXPECT_EQ(a->prob, b->prob);
  EXPECT_EQ(a->next, b->next);
  EXPECT_EQ(a->terminal, b->terminal);
  EXPECT_EQ(a->phi, b->phi);
}

TEST(RandomMdp, DifferentSeedsGiveDifferentModels) {
  RandomMdpConfig config;
  const auto a = MakeRandomMdpModel(config);
  config.seed = 1;
  const auto b = MakeRandomMdpModel(config);
  EXPECT_NE(a->prob, b->prob);
  EXPECT_NE(a->phi, b->phi);
}

TEST(RandomMdp, OutcomesFollowTheDocumentedConstruction) {
  // defaults: 20 states, 3 actions, 2 features, 3 branches × 2 variants ×
  // (continue, end) = 12 outcomes per (s, a), end mass 0.05
  const RandomMdpConfig config;
  const auto model = MakeRandomMdpModel(config);
  ASSERT_TRUE(model->Validate().ok());
  EXPECT_EQ(model->num_states, 20);
  EXPECT_EQ(model->num_actions, 3);
  EXPECT_EQ(model->feature_dim, 2);
  EXPECT_EQ(model->NumOutcomes(), 20 * 3 * 12);
  for (double mu : model->initial) EXPECT_DOUBLE_EQ(mu, 1.0 / 20);
  for (int s = 0; s < 20; ++s) {
    for (int a = 0; a < 3; ++a) {
      double end_mass = 0.0;
      std::set<int> successors;
      for (int o = model->Begin(s, a); o < model->End(s, a); ++o) {
        if (model->terminal[o]) end_mass += model->prob[o];
        successors.insert(model->next[o]);
        for (double x : model->Phi(o)) {
          EXPECT_GE(x, 0.0);
          EXPECT_LT(x, 1.0);
        }
      }
      EXPECT_NEAR(end_mass, 0.05, 1e-12);
      EXPECT_EQ(successors.size(), 3u);
    }
  }
  // the two variants of one successor carry different features
  const int o = model->Begin(0, 0);
  EXPECT_EQ(model->next[o], model->next[o + 2]);
  EXPECT_NE(model->phi[o * 2], model->phi[(o + 2) * 2]);
  // continuing and ending copies share φ
  EXPECT_EQ(model->phi[o * 2], model->phi[(o + 1) * 2]);
  EXPECT_EQ(model->terminal[o], 0);
  EXPECT_EQ(model->terminal[o + 1], 1);
}

TEST(RandomMdp, RejectsOutOfRangeParameters) {
  const auto fails_on = [](RandomMdpConfig c, const std::string& key) {
    const Status s = c.Validate();
    EXPECT_FALSE(s.ok()) << key;
    EXPECT_NE(s.message().find(key), std::string::npos) << s.message();
  };
  RandomMdpConfig c;
  c.states = 1;
  fails_on(c, "states");
  c = RandomMdpConfig();
  c.features = 0;
  fails_on(c, "features");
  c = RandomMdpConfig();
  c.branches = 0;
  fails_on(c, "branches");
  c = RandomMdpConfig();
  c.branches = 21;
  fails_on(c, "branches");
  c = RandomMdpConfig();
  c.terminal = 1.0;
  fails_on(c, "terminal");
  c.terminal = -0.1;
  fails_on(c, "terminal");
  c = RandomMdpConfig();
  c.actions = 0;
  fails_on(c, "actions");
  // 10^8 states x 3 actions x 3 branches x 2 variants x 2 = 3.6e9 outcomes
  c = RandomMdpConfig();
  c.states = 100000000;
  fails_on(c, "outcomes");
  EXPECT_TRUE(RandomMdpConfig().Validate().ok());
  EXPECT_FALSE(MakeRandomMdp(c).ok());
}

TEST(RandomMdp, ObservationIsOneHotOfTheState) {
  auto env = MakeRandomMdp(RandomMdpConfig()).value();
  EXPECT_EQ(env->Spec().obs_dim, 20);
  EXPECT_DOUBLE_EQ(env->Spec().gamma, 0.9);
  Rng rng(4);
  TimeStep ts;
  env->Reset(rng, &ts);
  for (int t = 0; t < 5 && !ts.terminated; ++t) {
    ASSERT_GE(ts.obs.state, 0);
    for (int i = 0; i < 20; ++i) {
      EXPECT_EQ(ts.obs.x[i], i == ts.obs.state ? 1.0f : 0.0f);
    }
    env->Step(t % 3, &ts);
  }
}

TEST(RandomMdp, WithoutTerminationEpisodesTruncateAtOneHundred) {
  RandomMdpConfig config;
  config.terminal = 0.0;
  auto env = MakeRandomMdp(config).value();
  EXPECT_EQ(env->Model()->NumOutcomes(), 20 * 3 * 6);
  Rng rng(5);
  TimeStep ts;
  env->Reset(rng, &ts);
  int steps = 0;
  while (!ts.terminated && !ts.truncated) {
    env->Step(steps % 3, &ts);
    ++steps;
  }
  EXPECT_EQ(steps, kRandomMdpMaxSteps);
  EXPECT_TRUE(ts.truncated);
  EXPECT_FALSE(ts.terminated);
}

}  // namespace
}  // namespace dsf
