#include "dsf/nn/stacked_networks.h"

#include <gtest/gtest.h>

#include <vector>

#include "dsf/nn/threads.h"

namespace dsf {
namespace {

// Reacher shapes (docs/design.md §4.2) with a narrow hidden layer to stay fast.
constexpr int kObs = 6;
constexpr int kA = 9;
constexpr int kD = 4;
constexpr int kH = 32;
constexpr int kB = 5;
constexpr int kK = 7;

class StackedNetworksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SetTorchThreads(1, 1);
    torch::manual_seed(11);
  }
};

// Largest |a − b| over all elements.
float MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<float>();
}

std::vector<SfNetwork> SfNets(int n, const SfNetworkConfig& config) {
  std::vector<SfNetwork> nets;
  for (int i = 0; i < n; ++i) nets.emplace_back(kObs, kA, kD, config);
  return nets;
}

std::vector<DsfNetwork> DsfNets(int n, const DsfNetworkConfig& config) {
  std::vector<DsfNetwork> nets;
  for (int i = 0; i < n; ++i) nets.emplace_back(kObs, kA, kD, config);
  return nets;
}

// The stacked forward is each network's own forward, slot by slot; float
// matmuls of width ≤ 32 agree to a few ulps of values of order 1, so 1e-5.
TEST_F(StackedNetworksTest, SfForwardEqualsEachNetworksOwnForward) {
  SfNetworkConfig config;
  config.hidden = kH;
  config.hidden_layers = 3;
  std::vector<SfNetwork> nets = SfNets(3, config);
  StackedSfNetworks stacked(3, nets[0]);
  for (int p = 0; p < 3; ++p) stacked.Set(p, nets[p]);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor psi = stacked.Forward(obs).clone();
  ASSERT_EQ(psi.sizes(), (std::vector<int64_t>{3, kB, kA, kD}));
  torch::NoGradGuard no_grad;
  for (int p = 0; p < 3; ++p) {
    EXPECT_LT(MaxAbsDiff(psi[p], nets[p]->forward(obs)), 1e-5f) << "slot " << p;
  }
  // slots really differ: distinct random networks
  EXPECT_GT(MaxAbsDiff(psi[0], psi[1]), 1e-3f);
}

TEST_F(StackedNetworksTest, SfSetReplacesOnlyThatSlot) {
  SfNetworkConfig config;
  config.hidden = kH;
  std::vector<SfNetwork> nets = SfNets(3, config);
  StackedSfNetworks stacked(2, nets[0]);
  stacked.Set(0, nets[0]);
  stacked.Set(1, nets[1]);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor before = stacked.Forward(obs).clone();
  stacked.Set(1, nets[2]);
  const torch::Tensor after = stacked.Forward(obs).clone();
  torch::NoGradGuard no_grad;
  EXPECT_EQ(MaxAbsDiff(after[0], before[0]), 0.0f);
  EXPECT_LT(MaxAbsDiff(after[1], nets[2]->forward(obs)), 1e-5f);
  EXPECT_GT(MaxAbsDiff(after[1], before[1]), 1e-3f);
}

TEST_F(StackedNetworksTest, SfMatchesOnlyTheSameArchitecture) {
  SfNetworkConfig config;
  config.hidden = kH;
  SfNetwork a(kObs, kA, kD, config);
  StackedSfNetworks stacked(1, a);
  EXPECT_TRUE(stacked.Matches(SfNetwork(kObs, kA, kD, config)));
  SfNetworkConfig deeper = config;
  deeper.hidden_layers = 3;
  EXPECT_FALSE(stacked.Matches(SfNetwork(kObs, kA, kD, deeper)));
  SfNetworkConfig wider = config;
  wider.hidden = kH + 1;
  EXPECT_FALSE(stacked.Matches(SfNetwork(kObs, kA, kD, wider)));
  EXPECT_FALSE(stacked.Matches(SfNetwork(kObs, kA + 1, kD, config)));
}

TEST_F(StackedNetworksTest, DsfForwardEqualsEachNetworksOwnForward) {
  DsfNetworkConfig config;
  config.hidden = kH;
  config.num_cosines = 16;
  std::vector<DsfNetwork> nets = DsfNets(3, config);
  StackedDsfNetworks stacked(3, nets[0]);
  for (int p = 0; p < 3; ++p) stacked.Set(p, nets[p]);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor tau = torch::rand({kB, kK});  // one row per observation
  const torch::Tensor q = stacked.Forward(obs, tau).clone();
  ASSERT_EQ(q.sizes(), (std::vector<int64_t>{3, kB, kK, kA, kD}));
  torch::NoGradGuard no_grad;
  for (int p = 0; p < 3; ++p) {
    EXPECT_LT(MaxAbsDiff(q[p], nets[p]->forward(obs, tau)), 1e-5f)
        << "slot " << p;
  }
  EXPECT_GT(MaxAbsDiff(q[0], q[2]), 1e-3f);
}

// One row of fractions shared by every observation (the evaluation
// midpoints) gives what the network gives for that row repeated B times.
TEST_F(StackedNetworksTest, DsfSharedFractionRowEqualsRepeatedRows) {
  DsfNetworkConfig config;
  config.hidden = kH;
  std::vector<DsfNetwork> nets = DsfNets(2, config);
  StackedDsfNetworks stacked(2, nets[0]);
  for (int p = 0; p < 2; ++p) stacked.Set(p, nets[p]);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor tau = torch::rand({1, kK});
  const torch::Tensor e = stacked.Embed(obs);
  const torch::Tensor c = stacked.TauEmbedding(tau);
  ASSERT_EQ(c.sizes(), (std::vector<int64_t>{2, 1, kK, kH}));
  const torch::Tensor q = stacked.Quantiles(e, c).clone();
  torch::NoGradGuard no_grad;
  for (int p = 0; p < 2; ++p) {
    EXPECT_LT(MaxAbsDiff(q[p], nets[p]->forward(obs, tau.expand({kB, kK}))),
              1e-5f);
  }
}

TEST_F(StackedNetworksTest, DsfSetReplacesASlotAndMatchesChecksWidth) {
  DsfNetworkConfig config;
  config.hidden = kH;
  std::vector<DsfNetwork> nets = DsfNets(2, config);
  StackedDsfNetworks stacked(1, nets[0]);
  stacked.Set(0, nets[0]);
  const torch::Tensor obs = torch::randn({kB, kObs});
  const torch::Tensor tau = torch::rand({kB, kK});
  stacked.Forward(obs, tau);
  stacked.Set(0, nets[1]);
  const torch::Tensor q = stacked.Forward(obs, tau).clone();
  torch::NoGradGuard no_grad;
  EXPECT_LT(MaxAbsDiff(q[0], nets[1]->forward(obs, tau)), 1e-5f);
  EXPECT_TRUE(stacked.Matches(nets[1]));
  DsfNetworkConfig wider = config;
  wider.hidden = kH * 2;
  EXPECT_FALSE(stacked.Matches(DsfNetwork(kObs, kA, kD, wider)));
  DsfNetworkConfig fewer_cosines = config;
  fewer_cosines.num_cosines = 8;
  EXPECT_FALSE(stacked.Matches(DsfNetwork(kObs, kA, kD, fewer_cosines)));
}

// A smaller batch after a larger one reuses the buffers and still gives the
// right answer.
TEST_F(StackedNetworksTest, BatchSizeMayChangeBetweenCalls) {
  SfNetworkConfig config;
  config.hidden = kH;
  std::vector<SfNetwork> nets = SfNets(2, config);
  StackedSfNetworks stacked(2, nets[0]);
  for (int p = 0; p < 2; ++p) stacked.Set(p, nets[p]);
  stacked.Forward(torch::randn({8, kObs}));
  const torch::Tensor obs = torch::randn({1, kObs});
  const torch::Tensor psi = stacked.Forward(obs).clone();
  ASSERT_EQ(psi.sizes(), (std::vector<int64_t>{2, 1, kA, kD}));
  torch::NoGradGuard no_grad;
  EXPECT_LT(MaxAbsDiff(psi[1], nets[1]->forward(obs)), 1e-5f);
}

// With two intra-op threads and one slot's layer output above ATen's grain
// of 32768 elements (SF: B 260 × H 128; DSF: B 40 × K 7 × H 128) each layer
// is one whole-stack op (the other tests run slot by slot); the answer is
// the same.
TEST_F(StackedNetworksTest, WholeStackLayersWithTwoThreadsGiveTheSameAnswer) {
  SetTorchThreads(2, 1);
  for (int p : {1, 3}) {
    SfNetworkConfig sf_config;
    sf_config.hidden = 128;
    std::vector<SfNetwork> sf = SfNets(p, sf_config);
    StackedSfNetworks sf_stack(p, sf[0]);
    DsfNetworkConfig dsf_config;
    dsf_config.hidden = 128;
    std::vector<DsfNetwork> dsf = DsfNets(p, dsf_config);
    StackedDsfNetworks dsf_stack(p, dsf[0]);
    for (int i = 0; i < p; ++i) {
      sf_stack.Set(i, sf[i]);
      dsf_stack.Set(i, dsf[i]);
    }
    const torch::Tensor sf_obs = torch::randn({260, kObs});
    const torch::Tensor obs = torch::randn({40, kObs});
    const torch::Tensor tau = torch::rand({40, kK});
    const torch::Tensor psi = sf_stack.Forward(sf_obs).clone();
    const torch::Tensor q = dsf_stack.Forward(obs, tau).clone();
    torch::NoGradGuard no_grad;
    for (int i = 0; i < p; ++i) {
      EXPECT_LT(MaxAbsDiff(psi[i], sf[i]->forward(sf_obs)), 1e-5f) << p;
      EXPECT_LT(MaxAbsDiff(q[i], dsf[i]->forward(obs, tau)), 1e-5f) << p;
    }
  }
  SetTorchThreads(1, 1);
}

}  // namespace
}  // namespace dsf
