// DsfdqnLearner::ActingPolicy and DsfNetPolicy::ResampleFractions: IQN acts
// with fresh fractions, everything else stays at the K midpoints
// (docs/design.md §5.2, §7).
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/test_util.h"
#include "dsf/distributional/fractions.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr int kObs = 3;
constexpr int kA = 4;
constexpr int kD = 2;
constexpr int kK = 8;

class DsfdqnActingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SetTorchThreads(1, 1);
    risk_ = std::move(MakeRiskOperator("neutral").value());
  }

  // A small learner; learning_starts so high that Observe never updates.
  std::unique_ptr<DsfdqnLearner> Learner(const std::string& fractions) {
    DsfdqnConfig config;
    // the libtorch engine's DsfNetPolicy and modules (the native engine's
    // acting: dsfdqn_test.cc NativeSampledActingView..., NativeProposed...)
    config.engine = "torch";
    config.network.hidden = 16;
    config.network.num_cosines = 8;
    config.train.batch_size = 4;
    config.train.replay.capacity = 64;
    config.train.learning_starts = 1 << 30;
    config.fractions = fractions;
    config.num_quantiles = kK;
    config.target_quantiles = kK;
    config.eval_quantiles = kK;
    config.proposal.num_fractions = kK;
    config.proposal.hidden = 8;
    EnvSpec spec = testing::TinySpec(2, kA, kD, 0.9);
    spec.obs_dim = kObs;
    auto learner = std::make_unique<DsfdqnLearner>(config, spec, *risk_);
    learner->BeginTask(std::vector<double>{0.4, 0.6});
    return learner;
  }

  std::unique_ptr<RiskOperator> risk_;
};

Observation Obs() {
  Observation obs;
  obs.x = {0.3f, -1.2f, 0.7f};
  return obs;
}

// The network's quantiles at fractions tau_hat [K], as Policy::Quantiles
// lays them out: [A*K*D], each feature sorted along K.
std::vector<double> NetworkQuantiles(DsfNetwork& net, const Observation& s,
                                     const std::vector<double>& tau_hat) {
  torch::NoGradGuard no_grad;
  const torch::Tensor tau =
      torch::tensor(tau_hat, torch::kFloat64)
          .to(torch::kFloat32)
          .view({1, static_cast<int64_t>(tau_hat.size())});    // [1, K]
  const torch::Tensor x = torch::tensor(s.x).view({1, kObs});  // [1, O]
  const torch::Tensor q =
      std::get<0>(net->forward(x, tau)[0].permute({1, 0, 2}).sort(1))
          .contiguous();  // [A, K, D]
  const float* p = q.data_ptr<float>();
  return std::vector<double>(p, p + q.numel());
}

std::vector<double> PolicyQuantiles(const Policy& policy,
                                    const Observation& s) {
  std::vector<double> out(static_cast<size_t>(kA) * kK * kD);
  policy.Quantiles(s, out);
  return out;
}

// The acting view evaluates the online network at exactly the τ that
// SampledFractions(K, ·) draws from a copy of the same stream, and it
// draws nothing else from it.
TEST_F(DsfdqnActingTest, SampledActingPolicyIsTheNetworkAtFreshSortedDraws) {
  auto learner = Learner("sampled");
  const Observation s = Obs();
  Rng rng(17);
  Rng copy = rng;
  const Policy& acting = learner->ActingPolicy(rng);
  const Fractions want = SampledFractions(kK, copy);
  EXPECT_EQ(rng.NextU64(), copy.NextU64());  // the same number of draws

  EXPECT_NE(&acting, &learner->Current());
  EXPECT_EQ(acting.EvalFractions().tau_hat, want.tau_hat);
  EXPECT_EQ(acting.EvalFractions().tau, want.tau);  // edges k/K
  const std::vector<double> got = PolicyQuantiles(acting, s);
  const std::vector<double> net =
      NetworkQuantiles(learner->online(), s, want.tau_hat);
  ASSERT_EQ(got.size(), net.size());
  for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], net[i], 1e-6);
}

// Every call draws new fractions ("fresh each action"); Current() keeps
// the K midpoints (2k+1)/2K throughout.
TEST_F(DsfdqnActingTest, EachCallDrawsNewFractionsAndCurrentStaysAtMidpoints) {
  auto learner = Learner("sampled");
  const Observation s = Obs();
  const Fractions midpoints = FixedFractions(kK);
  Rng rng(5);
  const std::vector<double> first =
      learner->ActingPolicy(rng).EvalFractions().tau_hat;
  const std::vector<double> second =
      learner->ActingPolicy(rng).EvalFractions().tau_hat;
  EXPECT_NE(first, second);
  for (size_t k = 1; k < second.size(); ++k) {
    EXPECT_LE(second[k - 1], second[k]);  // sorted
  }

  const Policy& current = learner->Current();
  EXPECT_EQ(current.EvalFractions().tau_hat, midpoints.tau_hat);
  const std::vector<double> got = PolicyQuantiles(current, s);
  const std::vector<double> net =
      NetworkQuantiles(learner->online(), s, midpoints.tau_hat);
  for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], net[i], 1e-6);
  EXPECT_TRUE(static_cast<const DsfNetPolicy&>(current).at_midpoints());
}

// Fixed (QR-DQN) and proposed (FQF) learners act with Current() and leave
// the stream untouched, so their training runs are what they were.
TEST_F(DsfdqnActingTest, FixedAndProposedLearnersActWithCurrentAndDrawNothing) {
  for (const char* fractions : {"fixed", "proposed"}) {
    auto learner = Learner(fractions);
    Rng rng(3);
    const std::string before = rng.SaveState();
    EXPECT_EQ(&learner->ActingPolicy(rng), &learner->Current()) << fractions;
    EXPECT_EQ(rng.SaveState(), before) << fractions;
  }
}

// The view shares the online network: a change of its parameters shows in
// the acting quantiles, and the finished policy is the midpoint one.
TEST_F(DsfdqnActingTest, ActingViewSharesTheOnlineNetworkAndFinishIsMidpoint) {
  auto learner = Learner("sampled");
  const Observation s = Obs();
  Rng rng(11);
  {
    torch::NoGradGuard no_grad;
    auto params = learner->online()->named_parameters();
    params["head.weight"].fill_(0.0f);
    params["head.bias"].copy_(torch::arange(kA * kD, torch::kFloat32));
  }
  // D_τ(s, a)_i = 2a + i for every τ
  const std::vector<double> q = PolicyQuantiles(learner->ActingPolicy(rng), s);
  for (int a = 0; a < kA; ++a) {
    for (int k = 0; k < kK; ++k) {
      for (int i = 0; i < kD; ++i) {
        EXPECT_FLOAT_EQ(q[(a * kK + k) * kD + i], 2.0 * a + i);
      }
    }
  }
  const std::unique_ptr<Policy> finished = learner->FinishTask();
  EXPECT_TRUE(static_cast<const DsfNetPolicy&>(*finished).at_midpoints());
  EXPECT_EQ(finished->EvalFractions().tau_hat, FixedFractions(kK).tau_hat);
}

// ResampleFractions rewrites eval_tau() in place and bumps version().
TEST_F(DsfdqnActingTest, ResampleRewritesEvalTauInPlaceAndBumpsVersion) {
  DsfNetwork net(kObs, kA, kD, DsfNetworkConfig{.hidden = 8, .num_cosines = 4});
  DsfNetPolicy policy(net, {0.5, 0.5}, kK);
  const float* storage = policy.eval_tau().data_ptr<float>();
  const uint64_t version = policy.version();
  Rng rng(2);
  Rng copy = rng;
  policy.ResampleFractions(rng);
  const Fractions want = SampledFractions(kK, copy);
  EXPECT_EQ(policy.eval_tau().data_ptr<float>(), storage);
  EXPECT_GT(policy.version(), version);
  EXPECT_FALSE(policy.at_midpoints());
  for (int k = 0; k < kK; ++k) {
    EXPECT_FLOAT_EQ(policy.eval_tau()[0][k].item<float>(),
                    static_cast<float>(want.tau_hat[k]));
  }
}

}  // namespace
}  // namespace dsf
