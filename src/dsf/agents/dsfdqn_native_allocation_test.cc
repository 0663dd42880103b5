// Checks that DSFDQN on the native engine allocates nothing per step once
// warmed up (docs/design.md §10): Observe with its update (minibatch
// sample, sampled or FQF-proposed fractions, GPI target over a finished
// task, prioritized replay) and acting (the IQN acting view resampled, the
// FQF policy at its proposal for the state; its quantiles with their
// fractions), by
// counting calls to the global operator new. A binary of its own, so the
// replaced operator new sees no other test.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "dsf/agents/dsfdqn.h"
#include "dsf/core/allocation_counter_test_util.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// The main job's shapes (Reacher: obs 6, A 9, D 4; H 64, batch 64,
// N = M = K = 8).
void ExpectNoAllocations(const char* fractions, const char* risk_spec) {
  EnvSpec spec;
  spec.name = "reacher";
  spec.obs_dim = 6;
  spec.num_actions = 9;
  spec.feature_dim = 4;
  spec.gamma = 0.9;
  DsfdqnConfig config;
  config.engine = "native";
  config.fractions = fractions;
  config.network.hidden = 64;
  config.train.batch_size = 64;
  config.num_quantiles = config.target_quantiles = config.eval_quantiles = 8;
  config.proposal.num_fractions = 8;
  config.proposal.hidden = 32;
  config.train.learning_starts = 100;
  config.train.replay.capacity = 1000;  // small, so the ring wraps
  config.train.replay.prioritized = true;
  config.train.target_action = "gpi";
  config.train.target_every = 50;
  config.train.grad_clip = 1.0;
  const auto risk = MakeRiskOperator(risk_spec).value();
  DsfdqnLearner learner(config, spec, *risk);
  Rng rng(1);
  Observation s, s2;
  s.x.assign(6, 0.0f);
  s2.x.assign(6, 0.0f);
  std::vector<double> phi(4);
  auto step = [&](int k) {
    for (float& x : s.x) x = static_cast<float>(rng.Uniform(-1, 1));
    for (float& x : s2.x) x = static_cast<float>(rng.Uniform(-1, 1));
    for (double& x : phi) x = rng.Uniform(-1, 1);
    learner.Observe({s, k % 9, phi, s2, k % 50 == 0}, rng);
  };
  // A finished task (a GPI target network), then the warm-up of a second.
  learner.BeginTask(std::vector<double>{1, 0, 0, 0});
  for (int k = 0; k < 200; ++k) step(k);
  std::unique_ptr<Policy> first = learner.FinishTask();
  learner.BeginTask(std::vector<double>{0.1, 0.2, 0.3, 0.4});
  std::vector<double> quantiles(9 * 8 * 4), psi(9 * 4);
  Fractions eval_fractions;  // its vectors are reused once warm
  step(0);
  learner.ActingPolicy(rng).QuantilesAt(s, quantiles, &eval_fractions);
  learner.Current().Psi(s, psi);
  const long before = testing::heap_allocations.load();
  for (int k = 1; k <= 500; ++k) {
    step(k);
    learner.ActingPolicy(rng).QuantilesAt(s, quantiles, &eval_fractions);
    learner.Current().Psi(s, psi);
  }
  EXPECT_EQ(testing::heap_allocations.load() - before, 0);
  EXPECT_GT(learner.updates(), 400);
}

TEST(DsfdqnNativeHotPath, SampledObserveWithUpdatesAndActingAllocateNothing) {
  ExpectNoAllocations("sampled", "neutral");
}

TEST(DsfdqnNativeHotPath, FixedUnderCvarAllocatesNothing) {
  ExpectNoAllocations("fixed", "cvar(0.25)");
}

TEST(DsfdqnNativeHotPath, ProposedObserveWithUpdatesAndActingAllocateNothing) {
  ExpectNoAllocations("proposed", "neutral");
}

// FQF under CVaR: a' from each row's own bin weights at its proposal.
TEST(DsfdqnNativeHotPath, ProposedUnderCvarAllocatesNothing) {
  ExpectNoAllocations("proposed", "cvar(0.25)");
}

}  // namespace
}  // namespace dsf
