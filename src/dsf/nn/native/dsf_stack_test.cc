// DsfStack (dsf_stack.h) against each network's own DsfTorso and
// DsfFeatures (dsf_net.h), which dsf_net_test.cc checks against libtorch.
#include "dsf/nn/native/dsf_stack.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/nn/native/dsf_net.h"

namespace dsf::native {
namespace {

// Reacher's obs, A and D; narrow networks, K = 5 fractions.
constexpr int kO = 6, kA = 9, kD = 4, kH = 24, kC = 16, kK = 5;

DsfShape Shape() {
  return {
      .obs = kO, .actions = kA, .features = kD, .hidden = kH, .cosines = kC};
}

std::vector<std::vector<float>> Networks(int p, Rng& rng) {
  std::vector<std::vector<float>> out(p,
                                      std::vector<float>(Shape().NumParams()));
  for (std::vector<float>& params : out) InitDsfNet(Shape(), rng, params);
  return out;
}

std::vector<float> Uniform(Rng& rng, int n, double lo, double hi) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Uniform(lo, hi));
  return v;
}

// For P = 1, 3, 7 networks and batches of 1 and 6 states at K unsorted
// fractions in (0, 1): each network's τ-embedding is DsfTauEmbedding's
// bit for bit (the same kernels), and its features are DsfTorso's then
// DsfFeatures' at every (state, fraction) row within 1e-6 relative (only the
// torso product's rounding may differ: one [B, O]·[P·H, O]ᵀ product, a gemv
// at B = 1, instead of P products [B, O]·[H, O]ᵀ); at one state, MeanHead
// is the mean of DsfHeadAll's K rows within 1e-6 relative.
TEST(DsfStack, FeaturesEqualEachNetworksOwnForward) {
  const DsfShape shape = Shape();
  Rng rng(3);
  const std::vector<float> tau = Uniform(rng, kK, 0.01, 0.99);
  for (int p : {1, 3, 7}) {
    const std::vector<std::vector<float>> nets = Networks(p, rng);
    const std::vector<std::span<const float>> views(nets.begin(), nets.end());
    DsfStack stack;
    stack.Assign(shape, views, tau, /*max_states=*/6);
    ASSERT_EQ(stack.size(), p);
    ASSERT_EQ(stack.fractions(), kK);
    for (int states : {1, 6}) {
      SCOPED_TRACE(::testing::Message() << "P " << p << ", B " << states);
      const std::vector<float> obs = Uniform(rng, states * kO, -2.0, 2.0);
      std::vector<float> state_tau;  // [B·K] state-major
      for (int s = 0; s < states; ++s) {
        state_tau.insert(state_tau.end(), tau.begin(), tau.end());
      }
      stack.Torso(obs.data(), states);
      for (int i = 0; i < p; ++i) {
        // the network alone
        std::vector<float> e(states * kH);
        DsfActivations acts(shape, states * kK);
        DsfTorso(shape, nets[i], obs.data(), states, e.data());
        DsfFeatures(shape, nets[i], e.data(), state_tau.data(), states, kK,
                    acts);
        const std::vector<float> want(acts.features(),
                                      acts.features() + states * kK * kH);
        const float* got = stack.Features(i, states);
        for (size_t j = 0; j < want.size(); ++j) {
          EXPECT_NEAR(got[j], want[j], 1e-6 * std::max(1.0f, std::abs(want[j])))
              << "network " << i << ", row " << j / kH << ", unit " << j % kH;
        }
        DsfActivations embed(shape, kK);
        DsfTauEmbedding(shape, nets[i], tau.data(), kK, embed);
        const std::span<const float> c = stack.embedding(i);
        EXPECT_TRUE(std::equal(c.begin(), c.end(), embed.embedding()))
            << "network " << i;
        EXPECT_TRUE(std::ranges::equal(stack.params(i), nets[i]));
        if (states != 1) continue;
        // the head at the mean over K: the mean of the K rows' heads
        std::vector<float> heads(kK * shape.out()), mean(shape.out());
        DsfHeadAll(shape, nets[i], want.data(), kK, heads.data());
        stack.MeanHead(i, got, mean.data());
        for (int j = 0; j < shape.out(); ++j) {
          float m = 0.0f;
          for (int q = 0; q < kK; ++q) m += heads[q * shape.out() + j] / kK;
          EXPECT_NEAR(mean[j], m, 1e-6 * std::max(1.0f, std::abs(m)))
              << "network " << i << ", output " << j;
        }
      }
    }
  }
}

// Holds compares values, not addresses: a copy elsewhere is held, one
// changed float, a missing network or other fractions are not.
TEST(DsfStack, HoldsExactlyTheStackedValues) {
  const DsfShape shape = Shape();
  Rng rng(4);
  std::vector<std::vector<float>> nets = Networks(3, rng);
  const std::vector<float> tau = Uniform(rng, kK, 0.01, 0.99);
  std::vector<std::span<const float>> views(nets.begin(), nets.end());
  DsfStack stack;
  stack.Assign(shape, views, tau, 1);
  EXPECT_TRUE(stack.Holds(views, tau));
  const std::vector<std::vector<float>> copies = nets;
  EXPECT_TRUE(stack.Holds(
      std::vector<std::span<const float>>(copies.begin(), copies.end()), tau));
  EXPECT_FALSE(stack.Holds(std::span(views).first(2), tau));
  std::vector<float> other_tau = tau;
  other_tau[2] += 1e-3f;
  EXPECT_FALSE(stack.Holds(views, other_tau));
  nets[1][shape.BiasOffset(DsfShape::kHead) + 3] += 1e-3f;  // in place
  EXPECT_FALSE(stack.Holds(views, tau));
  // an empty stack holds only an empty library
  DsfStack empty;
  empty.Assign(shape, {}, tau, 1);
  EXPECT_EQ(empty.size(), 0);
  EXPECT_TRUE(empty.Holds({}, tau));
  EXPECT_FALSE(empty.Holds(views, tau));
}

}  // namespace
}  // namespace dsf::native
