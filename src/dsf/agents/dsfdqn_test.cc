#include "dsf/agents/dsfdqn.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/agents/test_util.h"
#include "dsf/distributional/distance.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

std::unique_ptr<RiskOperator> Risk(const std::string& spec) {
  return std::move(MakeRiskOperator(spec).value());
}

class DsfdqnTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SetTorchThreads(1, 1);
    torch::manual_seed(3);
  }
};

// The gathered head equals the full network output at the taken actions.
TEST_F(DsfdqnTest, TakenActionQuantilesEqualTheFullForwardAtTheAction) {
  DsfNetwork net(5, 4, 3, DsfNetworkConfig{.hidden = 16, .num_cosines = 8});
  const torch::Tensor obs = torch::randn({6, 5});
  const torch::Tensor tau = torch::rand({6, 7});
  const torch::Tensor action = torch::tensor({0, 3, 1, 1, 2, 0}, torch::kInt64);
  const torch::Tensor e = net->Embed(obs);
  const torch::Tensor full = net->Quantiles(e, tau);  // [B, N, A, D]
  const torch::Tensor want =
      full.gather(2, action.view({6, 1, 1, 1}).expand({6, 7, 1, 3}))
          .squeeze(2);  // [B, N, D]
  const torch::Tensor got =
      TakenActionQuantiles(ParamsOf(*net), e, tau, action);
  EXPECT_LE((got - want).abs().max().item<float>(), 1e-5f);
}

// RiskValues sorts, scalarizes and weights; ActionRiskValues's shortcut for
// equal bin weights (neutral) gives the same values as the general path.
TEST_F(DsfdqnTest, ScalarizedHeadShortcutEqualsTheGeneralPath) {
  DsfNetwork net(5, 4, 3, DsfNetworkConfig{.hidden = 16, .num_cosines = 8});
  const DsfNetParams p = ParamsOf(*net);
  const auto neutral = Risk("neutral");
  const Fractions f = FixedFractions(8);
  const BinWeightCache cache(*neutral, f.tau, f.tau_hat);
  const torch::Tensor e = net->Embed(torch::randn({6, 5}));
  const torch::Tensor tau =
      torch::tensor(std::vector<double>(f.tau_hat.begin(), f.tau_hat.end()))
          .to(torch::kFloat32)
          .view({1, 8})
          .expand({6, 8})
          .contiguous();
  const torch::Tensor w = torch::tensor({0.2f, 0.3f, 0.5f});
  const torch::Tensor general = RiskValues(net->Quantiles(e, tau), w, cache);
  const torch::Tensor shortcut = ActionRiskValues(p, e, tau, w, cache);
  EXPECT_LE((general - shortcut).abs().max().item<float>(), 1e-5f);
}

// A hand-made net with obs 1, A 2, D 1, H 2, one cosine: e = (1, 1),
// c = (ReLU(cos πτ), ReLU(−cos πτ)), h = c, and the head gives
//   action 0: D_τ = 1                              (safe, a point mass)
//   action 1: D_τ = −4 ReLU(cos πτ) + 10 ReLU(−cos πτ)   (risky)
// Action 1 has mean (10 − 4)/π ≈ 1.91 > 1 but its lower quarter is below
// −3.5, CVaR(0.25) ≈ −3.6 < 1; its std is √(29 − 1.91²) ≈ 5.03, so
// mean-variance(0.1) ≈ 1.41 prefers it and mean-variance(0.5) ≈ −0.6 does
// not. (Values at the K = 32 midpoints are within 1% of these integrals.)
void MakeRiskyNet(DsfdqnLearner& learner) {
  torch::NoGradGuard no_grad;
  auto params = learner.online()->named_parameters();
  params["torso.weight"].fill_(0.0f);
  params["torso.bias"].fill_(1.0f);
  params["tau_embedding.weight"].copy_(torch::tensor({{1.0f}, {-1.0f}}));
  params["tau_embedding.bias"].fill_(0.0f);
  params["hidden.weight"].copy_(torch::eye(2));
  params["hidden.bias"].fill_(0.0f);
  params["head.weight"].copy_(torch::tensor({{0.0f, 0.0f}, {-4.0f, 10.0f}}));
  params["head.bias"].copy_(torch::tensor({1.0f, 0.0f}));
}

int TargetActionUnder(const std::string& risk_spec) {
  const auto risk = Risk(risk_spec);
  DsfdqnConfig config;
  config.network.hidden = 2;
  config.network.num_cosines = 1;
  config.train.batch_size = 1;
  config.train.replay.capacity = 16;
  config.fractions = "fixed";
  EnvSpec spec = testing::TinySpec(2, 2, 1, 0.9);
  DsfdqnLearner learner(config, spec, *risk);
  const std::vector<double> w = {1.0};
  learner.BeginTask(w);
  MakeRiskyNet(learner);
  return static_cast<int>(
      learner.TargetActions(torch::zeros({1, 1})).item<int64_t>());
}

TEST_F(DsfdqnTest, NeutralTargetActionBootstrapsFromTheHigherMean) {
  EXPECT_EQ(TargetActionUnder("neutral"), 1);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.1)"), 1);
}

TEST_F(DsfdqnTest, CvarTargetActionBootstrapsFromTheSafeAction) {
  EXPECT_EQ(TargetActionUnder("cvar(0.25)"), 0);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.5)"), 0);
}

TEST_F(DsfdqnTest, MakeLearnerRefusesAProposalOfAnotherSize) {
  LearnerConfig config;
  config.kind = "dsfdqn";
  config.dsfdqn.fractions = "proposed";
  config.dsfdqn.num_quantiles = 32;
  config.dsfdqn.target_quantiles = 32;
  config.dsfdqn.proposal.num_fractions = 16;
  config.dsfdqn.train.replay.capacity = 16;
  const auto risk = Risk("neutral");
  auto made = MakeLearner(config, testing::TinySpec(2, 2, 1, 0.9), nullptr,
                          *risk);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.status().message().find("proposal.num_fractions = 16"),
            std::string::npos)
      << made.status().message();
  config.dsfdqn.proposal.num_fractions = 32;
  EXPECT_TRUE(
      MakeLearner(config, testing::TinySpec(2, 2, 1, 0.9), nullptr, *risk)
          .ok());
}

// ---------------------------------------------------------------------------
// Learning on the stochastic random MDP of the tabular tests (20 states, 3
// actions, 2 features, 3 successors, 2 feature variants, 5% termination,
// seed 50) with γ = 0.6 and one-hot observations.

struct Mdp {
  std::unique_ptr<Environment> env;
  const TabularModel* model = nullptr;
  EnvSpec spec;
};

Mdp MakeMdp() {
  RandomMdpConfig mdp;
  mdp.states = 20;
  mdp.actions = 3;
  mdp.features = 2;
  mdp.branches = 3;
  mdp.variants = 2;
  mdp.terminal = 0.05;
  mdp.seed = 50;
  Mdp out;
  out.env = std::move(MakeRandomMdp(mdp).value());
  out.model = out.env->Model();
  out.spec = out.env->Spec();
  out.spec.gamma = 0.6;
  return out;
}

// Small, fast settings: H 64, batch 64, N = M = 16 training fractions,
// K = 32 evaluation midpoints, Adam 1e-3, hard target copy every 100.
DsfdqnConfig SmallConfig(const std::string& fractions,
                         const std::string& loss = "both") {
  DsfdqnConfig config;
  config.network.hidden = 64;
  config.network.num_cosines = 32;
  config.train.batch_size = 64;
  config.train.lr = 1e-3;
  config.train.target_every = 100;
  config.train.replay.capacity = 50000;
  config.train.learning_starts = 1 << 30;  // updates are driven by the test
  config.fractions = fractions;
  config.loss = loss;
  config.num_quantiles = 16;
  config.target_quantiles = 16;
  config.eval_quantiles = 32;
  config.proposal.num_fractions = 16;
  config.proposal.hidden = 32;
  config.proposal.lr = 1e-4;
  return config;
}

// `steps` transitions of uniform random behaviour into the learner.
void Collect(Mdp& mdp, Learner& learner, int steps, Rng& rng) {
  TimeStep current, next;
  mdp.env->Reset(rng, &current);
  for (int step = 0; step < steps; ++step) {
    const int action = rng.UniformInt(mdp.spec.num_actions);
    mdp.env->Step(action, &next);
    learner.Observe({current.obs, action, next.phi, next.obs, next.terminated},
                    rng);
    if (next.terminated || next.truncated) {
      mdp.env->Reset(rng, &current);
    } else {
      std::swap(current, next);
    }
  }
}

// ---------------------------------------------------------------------------
// Checkpoints.

std::vector<torch::Tensor> Parameters(DsfdqnLearner& learner) {
  std::vector<torch::Tensor> out;
  for (const auto& p : learner.online()->parameters()) out.push_back(p.clone());
  for (const auto& p : learner.target()->parameters()) out.push_back(p.clone());
  if (learner.proposal()) {
    for (const auto& p : learner.proposal()->parameters()) {
      out.push_back(p.clone());
    }
  }
  return out;
}

// Save after 50 updates, then 100 more Observe calls (each one update) on
// the original and on a fresh learner restored from the save, fed the same
// transitions and the same random stream: every parameter bit-identical.
void ExpectResumesBitForBit(const std::string& fractions) {
  Mdp mdp = MakeMdp();
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig(fractions);
  config.network.hidden = 32;
  config.train.batch_size = 32;
  config.train.target_every = 30;  // a hard copy inside the continuation
  config.train.replay.capacity = 1000;
  config.train.learning_starts = 200;
  DsfdqnLearner learner(config, mdp.spec, *risk);
  const std::vector<double> w = {0.3, 0.7};
  learner.BeginTask(w);
  Rng rng(9);
  Collect(mdp, learner, 250, rng);  // 51 updates
  std::stringstream state;
  ASSERT_TRUE(learner.SaveState(state).ok());
  const std::string rng_state = rng.SaveState();

  // the transitions of the continuation, fixed in advance
  Rng env_rng(21);
  struct Step {
    Observation obs;
    int action;
    TimeStep next;
  };
  std::vector<Step> steps;
  TimeStep current;
  mdp.env->Reset(env_rng, &current);
  for (int i = 0; i < 100; ++i) {
    Step s{current.obs, env_rng.UniformInt(mdp.spec.num_actions), {}};
    mdp.env->Step(s.action, &s.next);
    current = s.next;
    if (s.next.terminated || s.next.truncated) mdp.env->Reset(env_rng, &current);
    steps.push_back(std::move(s));
  }
  auto run = [&](DsfdqnLearner& l, Rng& r) {
    for (const Step& s : steps) {
      l.Observe({s.obs, s.action, s.next.phi, s.next.obs, s.next.terminated},
                r);
    }
  };

  run(learner, rng);
  DsfdqnLearner restored(config, mdp.spec, *risk);
  ASSERT_TRUE(restored.RestoreState(state).ok());
  Rng restored_rng(0);
  ASSERT_TRUE(restored_rng.LoadState(rng_state));
  run(restored, restored_rng);

  EXPECT_EQ(restored.updates(), learner.updates());
  EXPECT_EQ(learner.updates(), 151);
  const std::vector<torch::Tensor> a = Parameters(learner);
  const std::vector<torch::Tensor> b = Parameters(restored);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(torch::equal(a[i], b[i])) << "parameter tensor " << i;
  }
}

TEST_F(DsfdqnTest, SampledFractionsResumeBitForBit) {
  ExpectResumesBitForBit("sampled");
}

TEST_F(DsfdqnTest, ProposedFractionsResumeBitForBit) {
  ExpectResumesBitForBit("proposed");
}

TEST_F(DsfdqnTest, RestoreRefusesAStateOfAnotherShape) {
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig("sampled");
  config.network.hidden = 8;
  config.train.replay.capacity = 16;
  const EnvSpec spec = testing::TinySpec(2, 2, 1, 0.9);
  DsfdqnLearner learner(config, spec, *risk);
  const std::vector<double> w = {1.0};
  learner.BeginTask(w);
  std::stringstream state;
  ASSERT_TRUE(learner.SaveState(state).ok());
  config.network.hidden = 16;
  DsfdqnLearner other(config, spec, *risk);
  const Status s = other.RestoreState(state);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("network.hidden = 8"), std::string::npos)
      << s.message();
  std::stringstream garbage("not a state");
  EXPECT_FALSE(other.RestoreState(garbage).ok());
}

}  // namespace
}  // namespace dsf
