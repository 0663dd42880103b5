// Checks that the native DSFDQN engine's update and a policy's batch-1
// quantile forward for acting allocate nothing once made (docs/design.md
// §10), by counting calls to the global operator new. A binary of its own,
// so the replaced operator new sees no other test.
#include <gtest/gtest.h>

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/allocation_counter_test_util.h"
#include "dsf/distributional/fractions.h"
#include "dsf/nn/native/dsf_engine.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::native {
namespace {

struct Case {
  bool sampled = true;
  bool proposed = false;
  DsfTdLossKind loss = DsfTdLossKind::kBoth;
  const char* risk = "neutral";
  int library_size = 0;
  bool polyak = false;
  double grad_clip = 0.0;
};

// Allocations of `updates` updates (each followed by one acting forward at
// K fractions) after one warm-up update, at the main job's shapes (Reacher:
// obs 6, A 9, D 4; H 64, batch 64, N = M = K = 8).
long AllocationsOfUpdates(const Case& c, int updates) {
  const std::unique_ptr<RiskOperator> risk = MakeRiskOperator(c.risk).value();
  const Fractions eval = FixedFractions(8);
  const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
  DsfEngineSettings s;
  s.obs_dim = 6;
  s.num_actions = 9;
  s.feature_dim = 4;
  s.hidden = 64;
  s.batch_size = 64;
  s.num_quantiles = s.target_quantiles = s.eval_quantiles = 8;
  s.sampled = c.sampled;
  s.proposed = c.proposed;
  s.entropy_coef = c.proposed ? 0.01 : 0.0;
  s.loss = c.loss;
  s.polyak = c.polyak;
  s.grad_clip = c.grad_clip;
  s.lr_decay_updates = 10;
  s.target_every = 3;
  DsfEngine engine(s, cache);
  Rng rng(1);
  engine.Reset(rng);
  std::vector<std::vector<float>> library_params(
      c.library_size, std::vector<float>(engine.shape().NumParams()));
  for (std::vector<float>& p : library_params) {
    InitDsfNet(engine.shape(), rng, p);
  }
  const std::vector<std::span<const float>> library(library_params.begin(),
                                                    library_params.end());
  std::vector<std::vector<float>> proposal_params;
  if (c.proposed) {
    for (int k = 0; k < c.library_size; ++k) {
      proposal_params.emplace_back(engine.proposal().shape().NumParams());
      InitMlp(engine.proposal().shape().mlp(), rng, proposal_params.back());
    }
  }
  const std::vector<std::span<const float>> proposals(proposal_params.begin(),
                                                      proposal_params.end());
  const int b = 64;
  std::vector<float> obs(b * 6), next_obs(b * 6), phi(b * 4);
  std::vector<float> terminated(b, 0.0f), weights(b, 1.0f), sample_loss(b);
  std::vector<int64_t> action(b);
  for (float& x : obs) x = static_cast<float>(rng.Uniform(-1, 1));
  for (float& x : next_obs) x = static_cast<float>(rng.Uniform(-1, 1));
  for (float& x : phi) x = static_cast<float>(rng.Uniform(-1, 1));
  for (int r = 0; r < b; ++r) action[r] = r % 9;
  terminated[5] = 1.0f;
  const DsfBatch batch{obs, action, phi, next_obs, terminated, weights};
  const std::vector<float> w = {0.1f, 0.2f, 0.3f, 0.4f};
  DsfSingleForward acting(engine.shape(), 8);
  std::vector<float> tau(8), quantiles(8 * 9 * 4);
  engine.Update(batch, w, library, rng, sample_loss, proposals);
  acting.Quantiles(engine.online(), obs.data(), tau.data(), 8,
                   quantiles.data());

  const long before = testing::heap_allocations.load();
  for (int k = 0; k < updates; ++k) {
    engine.Update(batch, w, library, rng, sample_loss, proposals);
    // IQN acts at K fresh fractions
    for (float& x : tau) x = static_cast<float>(rng.Uniform());
    acting.Quantiles(engine.online(), obs.data() + 6 * (k % b), tau.data(), 8,
                     quantiles.data());
  }
  return testing::heap_allocations.load() - before;
}

TEST(DsfEngineHotPath, SampledUpdateAndActingAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates({}, 50), 0);
}

TEST(DsfEngineHotPath, FixedMarginalGpiPolyakClippingAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates({.sampled = false,
                                  .loss = DsfTdLossKind::kMarginal,
                                  .library_size = 3,
                                  .polyak = true,
                                  .grad_clip = 0.5},
                                 50),
            0);
}

TEST(DsfEngineHotPath, SortedRiskValuesOfCvarAndMeanVarianceAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates({.loss = DsfTdLossKind::kProjected,
                                  .risk = "cvar(0.25)",
                                  .library_size = 2},
                                 20),
            0);
  EXPECT_EQ(AllocationsOfUpdates(
                {.risk = "mean_variance(0.1)", .library_size = 2}, 20),
            0);
}

TEST(DsfEngineHotPath, ProposedWithFinishedProposalsAllocatesNothing) {
  EXPECT_EQ(AllocationsOfUpdates({.proposed = true, .library_size = 2}, 20), 0);
  EXPECT_EQ(
      AllocationsOfUpdates(
          {.proposed = true, .risk = "cvar(0.25)", .library_size = 1}, 20),
      0);
}

}  // namespace
}  // namespace dsf::native
