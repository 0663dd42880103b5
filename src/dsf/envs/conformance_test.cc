// The conformance test every registered environment passes (docs/design.md §4).
// It iterates ListEnvironments(), so an environment added to the registry
// table is tested here with its default parameters without further code.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {
namespace {

std::vector<std::string> RegisteredNames() {
  std::vector<std::string> names;
  for (const EnvInfo& e : ListEnvironments()) names.push_back(e.name);
  return names;
}

std::unique_ptr<Environment> Make(const std::string& name) {
  auto env = MakeEnvironment(name);
  DSF_CHECK_MSG(env.ok(), env.status().message());
  return std::move(env).value();
}

void ExpectWellFormed(const EnvSpec& spec, const TimeStep& ts) {
  ASSERT_EQ(static_cast<int>(ts.obs.x.size()), spec.obs_dim);
  ASSERT_EQ(static_cast<int>(ts.phi.size()), spec.feature_dim);
  for (float x : ts.obs.x) ASSERT_TRUE(std::isfinite(x));
  for (double x : ts.phi) ASSERT_TRUE(std::isfinite(x));
  ASSERT_FALSE(ts.terminated && ts.truncated);
  if (spec.num_states > 0) {
    ASSERT_GE(ts.obs.state, 0);
    ASSERT_LT(ts.obs.state, spec.num_states);
  } else {
    ASSERT_EQ(ts.obs.state, -1);
  }
}

// The action sequences the test plays: each constant action (these hit
// walls and time limits), then uniformly random ones.
int ActionAt(int episode, int t, int num_actions, Rng& actions) {
  if (episode < num_actions) return episode;
  return actions.UniformInt(num_actions);
}

class Conformance : public testing::TestWithParam<std::string> {};

TEST_P(Conformance, SpecIsComplete) {
  auto env = Make(GetParam());
  const EnvSpec& spec = env->Spec();
  EXPECT_EQ(spec.name, GetParam());
  EXPECT_GT(spec.obs_dim, 0);
  EXPECT_GT(spec.num_actions, 0);
  EXPECT_GT(spec.feature_dim, 0);
  EXPECT_GT(spec.max_steps, 0);
  EXPECT_GT(spec.gamma, 0.0);
  EXPECT_LT(spec.gamma, 1.0);
}

TEST_P(Conformance, EpisodesAreWellFormedAndEndByTheStepLimit) {
  auto env = Make(GetParam());
  const EnvSpec spec = env->Spec();
  Rng rng(17), actions(18);
  TimeStep ts;
  const int episodes = spec.num_actions + 8;
  for (int e = 0; e < episodes; ++e) {
    env->Reset(rng, &ts);
    ExpectWellFormed(spec, ts);
    for (double x : ts.phi) EXPECT_EQ(x, 0.0);
    EXPECT_FALSE(ts.terminated || ts.truncated);
    int t = 0;
    while (!ts.terminated && !ts.truncated) {
      ASSERT_LT(t, spec.max_steps) << "episode ran past max_steps";
      env->Step(ActionAt(e, t, spec.num_actions, actions), &ts);
      ++t;
      ExpectWellFormed(spec, ts);
      // truncation exactly at the limit, and only there
      ASSERT_EQ(ts.truncated, !ts.terminated && t == spec.max_steps) << t;
    }
  }
}

TEST_P(Conformance, SameSeedGivesTheSameTrajectory) {
  auto a = Make(GetParam());
  auto b = Make(GetParam());
  const int num_actions = a->Spec().num_actions;
  for (uint64_t seed : {1u, 2u, 3u}) {
    Rng ra(seed), rb(seed), actions(seed + 100);
    TimeStep ta, tb;
    a->Reset(ra, &ta);
    b->Reset(rb, &tb);
    EXPECT_EQ(ta.obs.x, tb.obs.x);
    EXPECT_EQ(ta.obs.state, tb.obs.state);
    while (!ta.terminated && !ta.truncated) {
      const int action = actions.UniformInt(num_actions);
      a->Step(action, &ta);
      b->Step(action, &tb);
      ASSERT_EQ(ta.obs.x, tb.obs.x);
      ASSERT_EQ(ta.phi, tb.phi);
      ASSERT_EQ(ta.terminated, tb.terminated);
      ASSERT_EQ(ta.truncated, tb.truncated);
    }
    // the caller's generators advanced identically
    EXPECT_EQ(ra.NextU64(), rb.NextU64());
  }
}

TEST_P(Conformance, TabularStepsAreOutcomesOfTheModel) {
  auto env = Make(GetParam());
  const TabularModel* model = env->Model();
  const EnvSpec spec = env->Spec();
  if (model == nullptr) {
    // an environment without a model must not claim tabular states
    EXPECT_EQ(spec.num_states, 0);
    return;
  }
  ASSERT_TRUE(model->Validate().ok());
  EXPECT_EQ(model->num_states, spec.num_states);
  EXPECT_EQ(model->num_actions, spec.num_actions);
  EXPECT_EQ(model->feature_dim, spec.feature_dim);
  Rng rng(5), actions(6);
  TimeStep ts;
  for (int e = 0; e < 10; ++e) {
    env->Reset(rng, &ts);
    ASSERT_GT(model->initial[ts.obs.state], 0.0);
    while (!ts.terminated && !ts.truncated) {
      const int s = ts.obs.state;
      const int a = actions.UniformInt(spec.num_actions);
      env->Step(a, &ts);
      // some outcome of (s, a) with positive probability explains the step
      bool found = false;
      for (int o = model->Begin(s, a); o < model->End(s, a) && !found; ++o) {
        const auto phi = model->Phi(o);
        found = model->prob[o] > 0.0 && model->next[o] == ts.obs.state &&
                (model->terminal[o] != 0) == ts.terminated &&
                std::equal(phi.begin(), phi.end(), ts.phi.begin());
      }
      ASSERT_TRUE(found) << "step from s=" << s << " a=" << a;
    }
  }
}

TEST_P(Conformance, StepAfterTheEndAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        auto env = Make(GetParam());
        Rng rng(9);
        TimeStep ts;
        env->Reset(rng, &ts);
        // the first action repeated ends every registered environment by
        // the step limit at the latest
        while (!ts.terminated && !ts.truncated) env->Step(0, &ts);
        env->Step(0, &ts);
      },
      "check failed");
}

INSTANTIATE_TEST_SUITE_P(AllEnvironments, Conformance,
                         testing::ValuesIn(RegisteredNames()),
                         [](const testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace dsf
