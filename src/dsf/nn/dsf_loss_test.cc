#include "dsf/nn/dsf_loss.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "dsf/distributional/quantile_loss.h"
#include "dsf/nn/networks.h"
#include "dsf/nn/threads.h"

namespace dsf {
namespace {

class DsfLossTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SetTorchThreads(1, 1);
    torch::manual_seed(11);
  }
};

std::vector<double> ToVector(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(),
                             c.data_ptr<double>() + c.numel());
}

// One sample, N = M = 2, D = 2, τ̂ = (0.25, 0.75), masses ½, κ = 1,
// w = (½, ½). ρ = |τ − 1{δ<0}|·L(δ), L(δ) = ½δ² for |δ| ≤ 1, |δ| − ½ else.
//   pred   p_k: k=0 (0, 1), k=1 (1, 3)
//   target t_j: j=0 (0.5, 1), j=1 (3, 0)
// Marginal, feature 0 (p = 0, 1; t = 0.5, 3), δ^{jk} = t_j − p_k:
//   (0,0) 0.5: 0.25·0.125 = 0.03125   (0,1) −0.5: 0.25·0.125 = 0.03125
//   (1,0) 3:   0.25·2.5   = 0.625     (1,1) 2:    0.75·1.5   = 1.125
//   ½·1.8125 = 0.90625
// feature 1 (p = 1, 3; t = 1, 0):
//   (0,0) 0: 0                        (0,1) −2: 0.25·1.5 = 0.375
//   (1,0) −1: 0.75·0.5 = 0.375        (1,1) −3: 0.25·2.5 = 0.625
//   ½·1.375 = 0.6875
// marginal = 1.59375.
// Projected: z_pred = (0.5, 2), z_target = (0.75, 1.5):
//   (0,0) 0.25: 0.25·0.03125 = 0.0078125   (0,1) −1.25: 0.25·0.75 = 0.1875
//   (1,0) 1:    0.25·0.5     = 0.125       (1,1) −0.5:  0.25·0.125 = 0.03125
//   ½·0.3515625 = 0.17578125
// both = 1.76953125; with importance weight 2: 3.5390625.
struct HandCase {
  torch::Tensor pred = torch::tensor({0.0f, 1.0f, 1.0f, 3.0f}).view({1, 2, 2});
  torch::Tensor tau_hat = torch::tensor({0.25f, 0.75f}).view({1, 2});
  torch::Tensor target =
      torch::tensor({0.5f, 1.0f, 3.0f, 0.0f}).view({1, 2, 2});
  torch::Tensor mass = torch::tensor({0.5f, 0.5f}).view({1, 2});
  torch::Tensor w = torch::tensor({0.5f, 0.5f});
};

TEST_F(DsfLossTest, MatchesTheHandComputedValueOfEachKind) {
  HandCase c;
  auto loss = [&](DsfLossKind kind) {
    return DsfSampleLoss(kind, c.pred, c.tau_hat, c.target, c.mass, c.w, 1.0)
        .item<double>();
  };
  EXPECT_DOUBLE_EQ(loss(DsfLossKind::kMarginal), 1.59375);
  EXPECT_DOUBLE_EQ(loss(DsfLossKind::kProjected), 0.17578125);
  EXPECT_DOUBLE_EQ(loss(DsfLossKind::kBoth), 1.76953125);
  const torch::Tensor sample =
      DsfSampleLoss(DsfLossKind::kBoth, c.pred, c.tau_hat, c.target, c.mass,
                    c.w, 1.0);
  EXPECT_DOUBLE_EQ(
      WeightedMeanLoss(sample, torch::tensor({2.0f})).item<double>(),
      3.5390625);
}

TEST_F(DsfLossTest, TdErrorsArePairwisePerFeature) {
  HandCase c;
  const torch::Tensor delta = MarginalTdErrors(c.pred, c.target);
  ASSERT_EQ(delta.sizes(), (std::vector<int64_t>{1, 2, 2, 2}));
  // δ^{j=1,k=0}_0 = 3 − 0, δ^{j=0,k=1}_1 = 1 − 3 (see the hand case)
  EXPECT_FLOAT_EQ(delta[0][1][0][0].item<float>(), 3.0f);
  EXPECT_FLOAT_EQ(delta[0][0][1][1].item<float>(), -2.0f);
}

// The batched losses equal the 1-D reference of distributional/ (values and
// gradients) on random inputs with unequal target masses, for κ = 1 and the
// pinball κ = 0: agreement to float rounding, 1e-5 relative.
TEST_F(DsfLossTest, AgreesWithTheReferenceLossesOnRandomInputs) {
  const int64_t b = 3, n = 5, m = 7, d = 3;
  for (const double kappa : {1.0, 0.0}) {
    const torch::Tensor pred =
        torch::randn({b, n, d}).mul(2.0).requires_grad_(true);
    const torch::Tensor tau_hat = std::get<0>(torch::rand({b, n}).sort(1));
    const torch::Tensor target = torch::randn({b, m, d}).mul(2.0);
    torch::Tensor mass = torch::rand({b, m}) + 0.1;
    mass = mass / mass.sum(1, true);
    const torch::Tensor w = torch::tensor({0.2f, 0.5f, 0.3f});
    for (const DsfLossKind kind :
         {DsfLossKind::kMarginal, DsfLossKind::kProjected}) {
      if (pred.grad().defined()) pred.grad().zero_();
      const torch::Tensor loss =
          DsfSampleLoss(kind, pred, tau_hat, target, mass, w, kappa);
      loss.sum().backward();
      const std::vector<double> wd = ToVector(w);
      for (int64_t s = 0; s < b; ++s) {
        const std::vector<double> p = ToVector(pred[s].detach());
        const std::vector<double> th = ToVector(tau_hat[s]);
        const std::vector<double> t = ToVector(target[s]);
        const std::vector<double> ms = ToVector(mass[s]);
        std::vector<double> grad(n * d);
        const double want =
            kind == DsfLossKind::kMarginal
                ? MarginalQuantileLoss(p, th, t, ms, d, kappa, grad)
                : ProjectedQuantileLoss(p, th, t, ms, wd, kappa, grad);
        const double got = loss[s].item<double>();
        EXPECT_NEAR(got, want, 1e-5 * std::max(1.0, std::abs(want)))
            << "kappa " << kappa << " sample " << s;
        const std::vector<double> g = ToVector(pred.grad()[s]);
        for (int64_t k = 0; k < n * d; ++k) {
          EXPECT_NEAR(g[k], grad[k], 1e-5) << "grad " << k;
        }
      }
    }
  }
}

TEST_F(DsfLossTest, IsZeroWhenEveryTargetEqualsEveryPrediction) {
  const torch::Tensor pred = torch::full({2, 3, 2}, 1.5f);
  const torch::Tensor tau_hat = torch::rand({2, 3});
  const torch::Tensor target = torch::full({2, 4, 2}, 1.5f);
  const torch::Tensor mass = torch::full({2, 4}, 0.25f);
  const torch::Tensor w = torch::tensor({0.5f, 0.5f});
  EXPECT_EQ(DsfSampleLoss(DsfLossKind::kBoth, pred, tau_hat, target, mass, w,
                          1.0)
                .abs()
                .sum()
                .item<float>(),
            0.0f);
}

// N = 2, edges τ = (0, 0.4, 1), Z(τ_1) = 1, Z(τ̂) = (0, 3):
// g_1 = 2·1 − 3 − 0 = −1, loss = g_1·τ_1 = −0.4 and ∂loss/∂τ_1 = −1; with
// an entropy bonus 0.1 on entropy 0.5 the loss is −0.4 − 0.05 = −0.45.
TEST_F(DsfLossTest, FractionLossHasTheFqfGradient) {
  const torch::Tensor tau =
      torch::tensor({0.0f, 0.4f, 1.0f}).view({1, 3}).requires_grad_(true);
  const torch::Tensor z_edges = torch::tensor({1.0f}).view({1, 1});
  const torch::Tensor z_hat = torch::tensor({0.0f, 3.0f}).view({1, 2});
  const torch::Tensor entropy = torch::tensor({0.5f});
  const torch::Tensor loss = FractionLoss(tau, z_edges, z_hat, entropy, 0.0);
  EXPECT_FLOAT_EQ(loss.item<float>(), -0.4f);
  loss.backward();
  EXPECT_FLOAT_EQ(tau.grad()[0][1].item<float>(), -1.0f);
  EXPECT_FLOAT_EQ(tau.grad()[0][0].item<float>(), 0.0f);  // τ_0 is pinned
  EXPECT_FLOAT_EQ(FractionLoss(tau, z_edges, z_hat, entropy, 0.1).item<float>(),
                  -0.45f);
}

// The wiring of a DSFDQN update (agents/dsfdqn.cc): the proposal net reads
// the torso embedding, the quantile net reads the detached midpoints.
struct Nets {
  DsfNetwork net{6, 3, 2, DsfNetworkConfig{.hidden = 16, .num_cosines = 8}};
  FractionProposalNet proposal{
      16, FractionProposalConfig{.hidden = 8, .num_fractions = 4}};
  torch::Tensor obs = torch::randn({5, 6});
  torch::Tensor w = torch::tensor({0.4f, 0.6f});
};

bool AnyGrad(const torch::nn::Module& m) {
  for (const torch::Tensor& p : m.parameters()) {
    if (p.grad().defined() && p.grad().abs().sum().item<float>() > 0.0f) {
      return true;
    }
  }
  return false;
}

bool AllGrad(const torch::nn::Module& m) {
  for (const torch::Tensor& p : m.parameters()) {
    if (!p.grad().defined() || p.grad().abs().sum().item<float>() == 0.0f) {
      return false;
    }
  }
  return true;
}

TEST_F(DsfLossTest, QuantileLossTrainsOnlyTheDsfNetwork) {
  Nets n;
  const torch::Tensor e = n.net->Embed(n.obs);       // [B, H]
  const ProposedFractions f = n.proposal->forward(e);
  const torch::Tensor tau_hat = f.tau_hat.detach();  // [B, N]
  const torch::Tensor pred = n.net->Quantiles(e, tau_hat).select(2, 0);
  const torch::Tensor target = torch::randn({5, 4, 2});  // [B, M, D]
  const torch::Tensor mass = f.tau.detach().diff(1, 1);  // [B, M]
  DsfSampleLoss(DsfLossKind::kBoth, pred, tau_hat, target, mass, n.w, 1.0)
      .mean()
      .backward();
  EXPECT_FALSE(AnyGrad(*n.proposal));
  // every parameter tensor of the DSF network (the head through action 0)
  for (const auto& p : n.net->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << p.key();
  }
}

TEST_F(DsfLossTest, FractionLossTrainsOnlyTheProposalNet) {
  Nets n;
  const torch::Tensor e = n.net->Embed(n.obs);  // [B, H]
  const ProposedFractions f = n.proposal->forward(e);
  const int64_t k = f.tau_hat.size(1);
  torch::Tensor z_edges, z_hat;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor interior = f.tau.narrow(1, 1, k - 1);  // [B, N−1]
    z_edges = torch::matmul(n.net->Quantiles(e, interior).select(2, 0),
                            n.w);  // [B, N−1]
  }
  // z_hat comes from the graph of the quantile net: FractionLoss detaches it
  z_hat = torch::matmul(n.net->Quantiles(e, f.tau_hat).select(2, 0),
                        n.w);  // [B, N]
  FractionLoss(f.tau, z_edges, z_hat, f.entropy, 0.01).backward();
  EXPECT_FALSE(AnyGrad(*n.net));
  EXPECT_TRUE(AllGrad(*n.proposal));
}

}  // namespace
}  // namespace dsf
