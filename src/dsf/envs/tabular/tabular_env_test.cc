#include "dsf/envs/tabular/tabular_env.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "dsf/core/allocation_counter_test_util.h"

namespace {
}  // namespace

// GCC pairs these replacements with malloc/free and warns on a mismatch that
// is not one: both are the global replacements below.

namespace dsf {
namespace {

// Two states, two actions, one feature. Start s0 (0.3) or s1 (0.7).
// a0: stay with φ = 1 (deterministic). a1: 0.5 → s1 φ = 2, 0.5 → end φ = 5.
std::shared_ptr<const TabularModel> Toy() {
  auto m = std::make_shared<TabularModel>();
  m->num_states = 2;
  m->num_actions = 2;
  m->feature_dim = 1;
  m->initial = {0.3, 0.7};
  for (int s = 0; s < 2; ++s) {
    m->begin.push_back(m->NumOutcomes());
    m->prob.push_back(1.0);
    m->next.push_back(s);
    m->terminal.push_back(0);
    m->phi.push_back(1.0);
    m->begin.push_back(m->NumOutcomes());
    m->prob.insert(m->prob.end(), {0.5, 0.5});
    m->next.insert(m->next.end(), {1, 1});
    m->terminal.insert(m->terminal.end(), {0, 1});
    m->phi.insert(m->phi.end(), {2.0, 5.0});
  }
  m->begin.push_back(m->NumOutcomes());
  return m;
}

std::unique_ptr<TabularEnv> MakeToy(int max_steps) {
  EnvSpec spec;
  spec.name = "toy";
  spec.obs_dim = 1;
  spec.num_actions = 2;
  spec.feature_dim = 1;
  spec.num_states = 2;
  spec.max_steps = max_steps;
  return std::make_unique<TabularEnv>(
      Toy(), spec, [](int s, std::span<float> x) { x[0] = 10.0f * s; });
}

TEST(TabularEnv, ResetDrawsTheStartFromTheInitialDistribution) {
  // P(s1) = 0.7; over 20000 resets sd = sqrt(20000·0.21) ≈ 64.8
  auto env = MakeToy(10);
  Rng rng(1);
  TimeStep ts;
  int ones = 0;
  for (int i = 0; i < 20000; ++i) {
    env->Reset(rng, &ts);
    ones += ts.obs.state == 1;
    EXPECT_EQ(ts.obs.x[0], 10.0f * ts.obs.state);
    EXPECT_EQ(ts.phi, std::vector<double>{0.0});
  }
  EXPECT_NEAR(ones, 14000, 4 * 64.8);
}

TEST(TabularEnv, StepCopiesFeaturesAndTerminatesOnTerminalOutcomes) {
  // a1 ends with prob 0.5 and φ = 5, else moves to s1 with φ = 2
  auto env = MakeToy(1000);
  Rng rng(2);
  TimeStep ts;
  int ended = 0;
  for (int i = 0; i < 4000; ++i) {
    env->Reset(rng, &ts);
    env->Step(1, &ts);
    EXPECT_EQ(ts.phi[0], ts.terminated ? 5.0 : 2.0);
    EXPECT_EQ(ts.obs.state, 1);
    EXPECT_FALSE(ts.truncated);
    ended += ts.terminated;
  }
  // sd = sqrt(4000·0.25) ≈ 31.6
  EXPECT_NEAR(ended, 2000, 4 * 31.6);
}

TEST(TabularEnv, TruncatesExactlyAtMaxSteps) {
  auto env = MakeToy(7);
  Rng rng(3);
  TimeStep ts;
  env->Reset(rng, &ts);
  for (int t = 1; t <= 7; ++t) {
    env->Step(0, &ts);
    EXPECT_EQ(ts.phi[0], 1.0);
    EXPECT_EQ(ts.truncated, t == 7);
    EXPECT_FALSE(ts.terminated);
  }
}

TEST(TabularEnv, DeterministicStepsDrawNoRandomNumbers) {
  // two envs reset from equal generators: one takes deterministic steps
  // first, then both take the same stochastic steps and must agree
  auto a = MakeToy(100);
  auto b = MakeToy(100);
  Rng ra(4), rb(4);
  TimeStep ta, tb;
  a->Reset(ra, &ta);
  b->Reset(rb, &tb);
  for (int i = 0; i < 5; ++i) a->Step(0, &ta);
  for (int i = 0; i < 20 && !ta.terminated; ++i) {
    a->Step(1, &ta);
    b->Step(1, &tb);
    EXPECT_EQ(ta.terminated, tb.terminated);
    EXPECT_EQ(ta.phi, tb.phi);
  }
}

TEST(TabularEnv, StepDoesNotAllocate) {
  auto env = MakeToy(1000000);
  Rng rng(5);
  TimeStep ts;
  env->Reset(rng, &ts);
  const long before = testing::heap_allocations.load();
  for (int i = 0; i < 10000; ++i) env->Step(0, &ts);
  EXPECT_EQ(testing::heap_allocations.load() - before, 0);
}

TEST(TabularEnvDeathTest, StepAfterTheEndAborts) {
  auto env = MakeToy(1);
  Rng rng(6);
  TimeStep ts;
  env->Reset(rng, &ts);
  env->Step(0, &ts);
  ASSERT_TRUE(ts.truncated);
  EXPECT_DEATH(env->Step(0, &ts), "Step after the episode ended");
  EXPECT_DEATH(
      {
        env->Reset(rng, &ts);
        env->Step(2, &ts);
      },
      "action < spec_.num_actions");
}

}  // namespace
}  // namespace dsf
