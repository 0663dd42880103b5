#include "dsf/nn/networks.h"

#include <gtest/gtest.h>
#include <torch/utils.h>

#include <cmath>
#include <string>

#include "dsf/nn/threads.h"

extern "C" int openblas_get_num_threads();

namespace dsf {
namespace {

constexpr int kB = 3;
constexpr int kN = 5;
constexpr int kA = 9;
constexpr int kD = 4;
constexpr int kObs = 6;

// Shape violations abort through DSF_CHECK (a programming error, STYLE.md
// rule 6), so they are tested with death tests; "threadsafe" re-executes the
// binary, safe with libtorch's thread pools.
class NetworksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    SetTorchThreads(1, 1);
    torch::manual_seed(7);
  }
};

FractionProposalConfig ProposalConfig() {
  FractionProposalConfig config;
  config.num_fractions = kN;
  return config;
}

bool HasNonzeroGrad(const torch::nn::Module& m, const std::string& name) {
  const torch::Tensor* p = m.named_parameters().find(name);
  if (p == nullptr || !p->grad().defined()) return false;
  return p->grad().abs().sum().item<float>() > 0.0f;
}

TEST_F(NetworksTest, CosineEmbeddingMatchesHandComputedValues) {
  const torch::Tensor tau = torch::tensor({{0.5f, 0.0f}});  // [1, 2]
  const torch::Tensor e = CosineEmbedding(tau, 64);         // [1, 2, 64]
  ASSERT_EQ(e.sizes(), (std::vector<int64_t>{1, 2, 64}));
  // τ = 0.5: i = 1 → cos(π/2) = 0, i = 2 → cos(π) = −1, i = 4 → cos(2π) = 1
  EXPECT_NEAR(e[0][0][0].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(e[0][0][1].item<float>(), -1.0f, 1e-6);
  EXPECT_NEAR(e[0][0][3].item<float>(), 1.0f, 1e-6);
  // τ = 0: cos(0) = 1 for every i
  EXPECT_NEAR(e[0][1].sum().item<float>(), 64.0f, 1e-5);
}

TEST_F(NetworksTest, SfNetworkOutputsPsiPerActionAndFeature) {
  SfNetwork net(kObs, kA, kD);
  const torch::Tensor psi = net->forward(torch::randn({kB, kObs}));
  EXPECT_EQ(psi.sizes(), (std::vector<int64_t>{kB, kA, kD}));
  // two hidden layers of 256 by default: 3 Linear layers, 6 tensors
  EXPECT_EQ(net->parameters().size(), 6u);
}

TEST_F(NetworksTest, DsfNetworkOutputsQuantilesPerFractionActionFeature) {
  DsfNetwork net(kObs, kA, kD);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor tau = torch::rand({kB, kN});
  EXPECT_EQ(net->Embed(obs).sizes(), (std::vector<int64_t>{kB, 256}));
  EXPECT_EQ(net->forward(obs, tau).sizes(),
            (std::vector<int64_t>{kB, kN, kA, kD}));
}

TEST_F(NetworksTest, DsfNetworkIsAFunctionOfTau) {
  DsfNetwork net(kObs, kA, kD);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor tau = torch::rand({kB, kN});
  const torch::Tensor other = torch::rand({kB, kN});
  const torch::Tensor out = net->forward(obs, tau);
  EXPECT_TRUE(torch::equal(out, net->forward(obs, tau)));
  EXPECT_GT((out - net->forward(obs, other)).abs().max().item<float>(), 1e-4);
  // each τ column gives the same result alone as inside the batch
  const torch::Tensor col = net->forward(obs, tau.narrow(1, 2, 1));
  EXPECT_TRUE(torch::allclose(col, out.narrow(1, 2, 1), 1e-5, 1e-6));
}

TEST_F(NetworksTest, ProposalNetGivesIncreasingEdgesMidpointsAndEntropy) {
  FractionProposalNet net(256, ProposalConfig());
  const ProposedFractions f = net->forward(torch::randn({kB, 256}));
  ASSERT_EQ(f.tau.sizes(), (std::vector<int64_t>{kB, kN + 1}));
  ASSERT_EQ(f.tau_hat.sizes(), (std::vector<int64_t>{kB, kN}));
  ASSERT_EQ(f.entropy.sizes(), (std::vector<int64_t>{kB}));
  for (int b = 0; b < kB; ++b) {
    EXPECT_EQ(f.tau[b][0].item<float>(), 0.0f);
    EXPECT_EQ(f.tau[b][kN].item<float>(), 1.0f);
    for (int k = 0; k < kN; ++k) {
      const float lo = f.tau[b][k].item<float>();
      const float hi = f.tau[b][k + 1].item<float>();
      EXPECT_LT(lo, hi);
      EXPECT_NEAR(f.tau_hat[b][k].item<float>(), 0.5f * (lo + hi), 1e-6);
    }
    EXPECT_GT(f.entropy[b].item<float>(), 0.0f);
    EXPECT_LE(f.entropy[b].item<float>(), std::log(float{kN}) + 1e-6f);
  }
}

TEST_F(NetworksTest, ProposalNetSendsNoGradientIntoTheTorso) {
  DsfNetwork dsf(kObs, kA, kD);
  FractionProposalNet proposal(256, ProposalConfig());
  const torch::Tensor embedding = dsf->Embed(torch::randn({kB, kObs}));
  const ProposedFractions f = proposal->forward(embedding);
  (f.tau_hat.pow(2).sum() + f.entropy.sum()).backward();
  EXPECT_FALSE(dsf->named_parameters()["torso.weight"].grad().defined());
  EXPECT_TRUE(HasNonzeroGrad(*proposal, "mlp.0.weight"));
  EXPECT_TRUE(HasNonzeroGrad(*proposal, "mlp.4.weight"));
}

TEST_F(NetworksTest, DsfLossReachesTorsoEmbeddingAndHead) {
  DsfNetwork net(kObs, kA, kD);
  net->forward(torch::randn({kB, kObs}), torch::rand({kB, kN}))
      .pow(2)
      .sum()
      .backward();
  for (const char* name : {"torso.weight", "torso.bias", "tau_embedding.weight",
                           "hidden.weight", "head.weight", "head.bias"}) {
    EXPECT_TRUE(HasNonzeroGrad(*net, name)) << name;
  }
}

TEST_F(NetworksTest, ConfigsListTheirFieldsWithValidDefaults) {
  SfNetworkConfig sf;
  DsfNetworkConfig dsf;
  FractionProposalConfig proposal;
  TorchThreadsConfig threads;
  EXPECT_TRUE(ValidateFields([&](FieldVisitor& v) { sf.Fields(v); }).ok());
  EXPECT_TRUE(ValidateFields([&](FieldVisitor& v) { dsf.Fields(v); }).ok());
  EXPECT_TRUE(
      ValidateFields([&](FieldVisitor& v) { proposal.Fields(v); }).ok());
  EXPECT_TRUE(ValidateFields([&](FieldVisitor& v) { threads.Fields(v); }).ok());
  proposal.lr = 0.0;
  EXPECT_FALSE(
      ValidateFields([&](FieldVisitor& v) { proposal.Fields(v); }).ok());
}

TEST_F(NetworksTest, SetTorchThreadsSetsBothPools) {
  SetTorchThreads(2, 1);
  EXPECT_EQ(at::get_num_threads(), 2);
  EXPECT_EQ(openblas_get_num_threads(), 1);
  SetTorchThreads(1, 2);
  EXPECT_EQ(at::get_num_threads(), 1);
  EXPECT_EQ(openblas_get_num_threads(), 2);
  SetTorchThreads(1, 1);
}

TEST_F(NetworksTest, WrongShapesAbortWithTheActualShape) {
  SfNetwork sf(kObs, kA, kD);
  DsfNetwork dsf(kObs, kA, kD);
  FractionProposalNet proposal(256, ProposalConfig());
  EXPECT_DEATH(sf->forward(torch::randn({kB, kObs + 1})),
               "obs has shape \\[3, 7\\]");
  EXPECT_DEATH(sf->forward(torch::randn({kObs})), "obs has shape \\[6\\]");
  EXPECT_DEATH(sf->forward(torch::zeros({kB, kObs}, torch::kDouble)),
               "obs has shape");
  EXPECT_DEATH(
      dsf->forward(torch::randn({kB, kObs}), torch::rand({kB + 1, kN})),
      "tau has shape \\[4, 5\\]");
  EXPECT_DEATH(dsf->Quantiles(torch::randn({kB, 128}), torch::rand({kB, kN})),
               "embedding has shape");
  EXPECT_DEATH(proposal->forward(torch::randn({kB, 64})),
               "embedding has shape");
  EXPECT_DEATH(CosineEmbedding(torch::rand({kN})), "tau has shape");
}

}  // namespace
}  // namespace dsf
