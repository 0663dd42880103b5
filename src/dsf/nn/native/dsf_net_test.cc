// The native DSF network and its loss against libtorch: the forward
// against DsfNetworkImpl, and every parameter's gradient of the quantile
// loss (each form, fixed and sampled fractions, κ = 1 and κ = 0) against
// autograd through DsfNetworkImpl and nn/dsf_loss.h.
#include "dsf/nn/native/dsf_net.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "dsf/nn/dsf_loss.h"
#include "dsf/nn/native/dsf_td_loss.h"
#include "dsf/nn/native/dsf_torch_test_util.h"
#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/threads.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseRelative;
using testing::RandomVector;
using testing::View;

// D = 6: the head's rows go four at a time and then one by one.
constexpr int kB = 8, kO = 6, kA = 5, kD = 6, kH = 16, kC = 8, kN = 5, kM = 7;

DsfShape Shape() {
  return {
      .obs = kO, .actions = kA, .features = kD, .hidden = kH, .cosines = kC};
}

class DsfNetTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

TEST_F(DsfNetTest, LayoutIsTheModulesParameters) {
  const DsfShape shape = Shape();
  DsfNetwork net = testing::TorchDsfNetwork(
      shape, std::vector<float>(shape.NumParams(), 0.0f));
  int64_t total = 0;
  for (const torch::Tensor& p : net->parameters()) total += p.numel();
  EXPECT_EQ(total, shape.NumParams());
  EXPECT_EQ(shape.WeightOffset(DsfShape::kTorso), 0);
  EXPECT_EQ(shape.BiasOffset(DsfShape::kTorso), kH * kO);
  EXPECT_EQ(shape.WeightOffset(DsfShape::kEmbedding), kH * kO + kH);
  EXPECT_EQ(shape.WeightOffset(DsfShape::kHead),
            kH * (kO + 1) + kH * (kC + 1) + kH * (kH + 1));
}

TEST_F(DsfNetTest, ForwardMatchesDsfNetwork) {
  const DsfShape shape = Shape();
  Rng rng(3);
  std::vector<float> params(shape.NumParams());
  InitDsfNet(shape, rng, params);
  DsfNetwork net = testing::TorchDsfNetwork(shape, params);
  const std::vector<float> obs = RandomVector(rng, kB * kO, -2.0, 2.0);
  const std::vector<float> tau = RandomVector(rng, kB * kN, 0.0, 1.0);
  std::vector<int64_t> action(kB);
  for (int64_t& a : action) a = rng.UniformInt(kA);

  std::vector<float> e(kB * kH);
  DsfTorso(shape, params, obs.data(), kB, e.data());
  DsfActivations acts(shape, kB * kN);
  DsfFeatures(shape, params, e.data(), tau.data(), kB, kN, acts);
  std::vector<float> all(kB * kN * kA * kD);
  DsfHeadAll(shape, params, acts.features(), kB * kN, all.data());
  std::vector<float> taken(kB * kN * kD);
  DsfHeadTaken(shape, params, acts.features(), kB, kN, action.data(),
               taken.data());

  torch::NoGradGuard no_grad;
  const torch::Tensor obs_t = View(obs, {kB, kO});
  const torch::Tensor tau_t = View(tau, {kB, kN});
  const torch::Tensor q = net->forward(obs_t, tau_t);  // [B, N, A, D]
  const torch::Tensor a_t =
      torch::tensor(action, torch::kInt64).view({kB, 1, 1, 1});
  ExpectCloseRelative("Embed(obs)", e, net->Embed(obs_t), 1e-6);
  ExpectCloseRelative("forward(obs, tau)", all, q, 1e-5);
  ExpectCloseRelative("forward(obs, tau)[b, :, action_b]", taken,
                      q.gather(2, a_t.expand({kB, kN, 1, kD})).squeeze(2),
                      1e-5);
}

// The τ-embedding's cosines (float Cody–Waite reduction and Cephes
// polynomials, dsf_net.cc) against cos in double of the same float angle
// (π τ)·i. Measured on a grid of 200,001 τ in [0, 1] × i = 1..64 (the test
// runs 20,001 of them): the largest error is 9.2e-8 absolute (below
// ulp(1) = 1.19e-7) and 1.55 ulp where |cos| > 1e-3; near cos's zeros only
// the absolute bound holds (the reduction's error is absolute). Bounds:
// 1.2e-7 and 2 ulp. The largest config, 4096 cosines, is checked on 101 τ.
TEST_F(DsfNetTest, CosinesWithinTwoUlpOfCos) {
  for (const auto& [cosines, taus] : {std::pair{64, 20001}, {4096, 101}}) {
    const DsfShape shape{
        .obs = 1, .actions = 1, .features = 1, .hidden = 1, .cosines = cosines};
    std::vector<float> params(shape.NumParams(), 0.0f);
    std::vector<float> tau(taus);
    for (int t = 0; t < taus; ++t) {
      tau[t] = static_cast<float>(t) / static_cast<float>(taus - 1);
    }
    DsfActivations acts(shape, taus);
    DsfTauEmbedding(shape, params, tau.data(), taus, acts);
    double worst_abs = 0.0, worst_ulp = 0.0;
    for (int t = 0; t < taus; ++t) {
      const float pt = std::numbers::pi_v<float> * tau[t];
      for (int i = 0; i < cosines; ++i) {
        const float x = pt * static_cast<float>(i + 1);
        const double ref = std::cos(static_cast<double>(x));
        const double err =
            std::fabs(acts.cos()[int64_t{t} * cosines + i] - ref);
        worst_abs = std::max(worst_abs, err);
        if (std::fabs(ref) > 1e-3) {
          const double ulp = std::ldexp(1.0, std::ilogb(ref) - 23);
          worst_ulp = std::max(worst_ulp, err / ulp);
        }
      }
    }
    EXPECT_LE(worst_abs, 1.2e-7) << cosines << " cosines";
    EXPECT_LE(worst_ulp, 2.0) << cosines << " cosines";
  }
}

// DsfFeaturesSharedFractions (one τ-embedding for every state) against
// DsfFeatures with the fractions repeated per state: the same arithmetic
// but for the embedding sgemm's blocking, so within float rounding.
TEST_F(DsfNetTest, SharedFractionsMatchPerStateFractions) {
  const DsfShape shape = Shape();
  Rng rng(5);
  std::vector<float> params(shape.NumParams());
  InitDsfNet(shape, rng, params);
  const std::vector<float> obs = RandomVector(rng, kB * kO, -2.0, 2.0);
  const std::vector<float> mid = RandomVector(rng, kN, 0.0, 1.0);
  std::vector<float> repeated;
  for (int s = 0; s < kB; ++s) {
    repeated.insert(repeated.end(), mid.begin(), mid.end());
  }
  std::vector<float> e(kB * kH);
  DsfTorso(shape, params, obs.data(), kB, e.data());
  DsfActivations per_state(shape, kB * kN), shared(shape, kB * kN);
  DsfFeatures(shape, params, e.data(), repeated.data(), kB, kN, per_state);
  DsfFeaturesSharedFractions(shape, params, e.data(), mid.data(), kB, kN,
                             shared);
  const std::vector<float> want(per_state.features(),
                                per_state.features() + kB * kN * kH);
  const std::vector<float> got(shared.features(),
                               shared.features() + kB * kN * kH);
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_NEAR(got[i], want[i], 1e-6 * (1.0 + std::fabs(want[i]))) << i;
  }
}

TEST_F(DsfNetTest, SingleForwardMatchesDsfNetwork) {
  const DsfShape shape = Shape();
  Rng rng(4);
  std::vector<float> params(shape.NumParams());
  InitDsfNet(shape, rng, params);
  DsfNetwork net = testing::TorchDsfNetwork(shape, params);
  DsfSingleForward one(shape, kN);
  for (int k : {1, kN}) {
    const std::vector<float> obs = RandomVector(rng, kO, -2.0, 2.0);
    const std::vector<float> tau = RandomVector(rng, k, 0.0, 1.0);
    std::vector<float> out(k * kA * kD);
    one.Quantiles(params, obs.data(), tau.data(), k, out.data());
    torch::NoGradGuard no_grad;
    ExpectCloseRelative("forward(obs [1, O], tau [1, k])", out,
                        net->forward(View(obs, {1, kO}), View(tau, {1, k})),
                        1e-5);
  }
}

struct LossCase {
  DsfTdLossKind kind;
  DsfLossKind torch_kind;
  bool sampled;  // τ̂ ~ U(0,1) (IQN) rather than the midpoints (QR-DQN)
  double kappa;
  const char* name;
};

std::string CaseName(const ::testing::TestParamInfo<LossCase>& info) {
  return info.param.name;
}

class DsfNetLossTest : public ::testing::TestWithParam<LossCase> {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

// The loss of the taken actions' quantiles against random targets, its
// gradient through the network: native against autograd.
TEST_P(DsfNetLossTest, GradientsMatchAutograd) {
  const LossCase& c = GetParam();
  const DsfShape shape = Shape();
  Rng rng(11);
  std::vector<float> params(shape.NumParams());
  InitDsfNet(shape, rng, params);
  const std::vector<float> obs = RandomVector(rng, kB * kO, -2.0, 2.0);
  std::vector<float> tau(kB * kN);
  for (int s = 0; s < kB; ++s) {
    for (int k = 0; k < kN; ++k) {
      tau[s * kN + k] = c.sampled ? static_cast<float>(rng.Uniform())
                                  : (2.0f * k + 1.0f) / (2.0f * kN);
    }
  }
  // targets around the network's outputs (|δ| on both sides of κ)
  const std::vector<float> target = RandomVector(rng, kB * kM * kD, -1.5, 1.5);
  const std::vector<float> mass(kB * kM, 1.0f / kM);
  const std::vector<float> w = RandomVector(rng, kD, -1.0, 1.0);
  const std::vector<float> weights = RandomVector(rng, kB, 0.5, 1.5);
  std::vector<int64_t> action(kB);
  for (int64_t& a : action) a = rng.UniformInt(kA);

  // native: forward, loss, backward
  std::vector<float> e(kB * kH);
  DsfTorso(shape, params, obs.data(), kB, e.data());
  DsfActivations acts(shape, kB * kN);
  DsfFeatures(shape, params, e.data(), tau.data(), kB, kN, acts);
  std::vector<float> pred(kB * kN * kD);
  DsfHeadTaken(shape, params, acts.features(), kB, kN, action.data(),
               pred.data());
  const DsfTdLossShape ls{
      .batch = kB, .fractions = kN, .targets = kM, .features = kD};
  std::vector<float> sample_loss(kB), g(pred.size()), scratch(ls.ScratchSize());
  const double loss = DsfTdLoss(c.kind, ls, pred, tau, target, mass, w, weights,
                                c.kappa, sample_loss, g, scratch);
  std::vector<float> grad(shape.NumParams());
  DsfBackwardScratch bs(shape, kB, kB * kN);
  DsfBackwardTaken(shape, params, obs.data(), e.data(), kB, kN, action.data(),
                   acts, g.data(), bs, grad);

  // libtorch: DsfdqnLearner::Update's loss on the same quantiles
  DsfNetwork net = testing::TorchDsfNetwork(shape, params);
  const torch::Tensor q =
      net->forward(View(obs, {kB, kO}), View(tau, {kB, kN}));  // [B, N, A, D]
  const torch::Tensor a_t =
      torch::tensor(action, torch::kInt64).view({kB, 1, 1, 1});
  const torch::Tensor pred_t =
      q.gather(2, a_t.expand({kB, kN, 1, kD})).squeeze(2);  // [B, N, D]
  pred_t.retain_grad();
  const torch::Tensor sample_t = DsfSampleLoss(
      c.torch_kind, pred_t, View(tau, {kB, kN}), View(target, {kB, kM, kD}),
      View(mass, {kB, kM}), View(w, {kD}), c.kappa);  // [B]
  const torch::Tensor loss_t = WeightedMeanLoss(sample_t, View(weights, {kB}));
  loss_t.backward();

  EXPECT_NEAR(loss, loss_t.item<double>(),
              1e-5 * std::abs(loss_t.item<double>()));
  ExpectCloseRelative("sample loss", sample_loss, sample_t, 1e-5);
  ExpectCloseRelative("grad of pred", g, pred_t.grad(), 1e-5);
  testing::ExpectDsfGradientsClose(shape, grad, *net, 1e-5);
}

INSTANTIATE_TEST_SUITE_P(
    Forms, DsfNetLossTest,
    ::testing::Values(LossCase{DsfTdLossKind::kBoth, DsfLossKind::kBoth, false,
                               1.0, "BothFixed"},
                      LossCase{DsfTdLossKind::kBoth, DsfLossKind::kBoth, true,
                               1.0, "BothSampled"},
                      LossCase{DsfTdLossKind::kMarginal, DsfLossKind::kMarginal,
                               false, 1.0, "MarginalFixed"},
                      LossCase{DsfTdLossKind::kMarginal, DsfLossKind::kMarginal,
                               true, 1.0, "MarginalSampled"},
                      LossCase{DsfTdLossKind::kProjected,
                               DsfLossKind::kProjected, false, 1.0,
                               "ProjectedFixed"},
                      LossCase{DsfTdLossKind::kProjected,
                               DsfLossKind::kProjected, true, 1.0,
                               "ProjectedSampled"},
                      LossCase{DsfTdLossKind::kBoth, DsfLossKind::kBoth, true,
                               0.0, "BothSampledPinball"},
                      LossCase{DsfTdLossKind::kBoth, DsfLossKind::kBoth, false,
                               0.3, "BothFixedKappa03"}),
    CaseName);

}  // namespace
}  // namespace dsf::native
