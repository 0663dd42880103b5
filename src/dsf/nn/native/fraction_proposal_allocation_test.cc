// Checks that the native fraction proposal's training forward, backward,
// Adam step and evaluation allocate nothing once made (docs/design.md §10),
// by counting calls to the global operator new. A binary of its own, so the
// replaced operator new sees no other test.
#include <gtest/gtest.h>

#include <vector>

#include "dsf/core/allocation_counter_test_util.h"
#include "dsf/nn/native/fraction_proposal.h"

namespace dsf::native {
namespace {

// Allocations of `updates` rounds (training forward, fraction-loss
// gradient, backward, Adam step, an evaluation at batch B and one at batch
// 1) after one warm-up round, at the design's sizes (H 256, 128, N 32)
// and a batch of 64.
long AllocationsOfUpdates(double entropy_coef, int updates) {
  const int b = 64, h = 256, n = 32;
  FractionProposalSettings settings;
  settings.embedding_dim = h;
  settings.batch_size = b;
  settings.entropy_coef = entropy_coef;
  FractionProposal proposal(settings);
  Rng rng(1);
  proposal.Reset(rng);
  ProposalOutput next(proposal.shape(), b);
  ProposalOutput acting(proposal.shape(), 1);
  std::vector<float> e(b * h), z_edges(b * (n - 1)), z_hat(b * n);
  std::vector<float> d(b * (n - 1));
  for (float& x : e) x = static_cast<float>(rng.Uniform(0, 1));
  for (float& x : z_edges) x = static_cast<float>(rng.Uniform(-1, 1));
  for (float& x : z_hat) x = static_cast<float>(rng.Uniform(-1, 1));
  const auto round = [&](int k) {
    proposal.Forward(e);
    FractionLossGradient(z_edges, z_hat, n, d);
    proposal.Backward(d);
    proposal.Step();
    proposal.Evaluate(e, next);
    proposal.Evaluate(std::span<const float>(e).subspan(h * (k % b), h),
                      acting);
  };
  round(0);

  const long before = testing::heap_allocations.load();
  for (int k = 1; k <= updates; ++k) round(k);
  return testing::heap_allocations.load() - before;
}

TEST(FractionProposalHotPath, TrainingAndEvaluationAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates(0.0, 20), 0);
}

TEST(FractionProposalHotPath, TrainingWithTheEntropyBonusAllocatesNothing) {
  EXPECT_EQ(AllocationsOfUpdates(0.01, 20), 0);
}

}  // namespace
}  // namespace dsf::native
