#include "dsf/agents/dsfdqn.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dsf/agents/deep_test_util.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/learners.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/agents/policy_io.h"
#include "dsf/agents/test_util.h"
#include "dsf/distributional/distance.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

using testing::Risk;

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

// With fractions = "proposed" the proposal's last layer is zeroed, so it
// proposes the uniform edges k/K for every state and the target action is
// taken at the same fractions as "fixed".
int TargetActionUnder(const std::string& risk_spec,
                      const std::string& fractions = "fixed") {
  const auto risk = Risk(risk_spec);
  DsfdqnConfig config;
  config.engine = "torch";  // sets its module's parameters by hand
  config.network.hidden = 2;
  config.network.num_cosines = 1;
  config.train.batch_size = 1;
  config.train.replay.capacity = 16;
  config.fractions = fractions;
  EnvSpec spec = testing::TinySpec(2, 2, 1, 0.9);
  DsfdqnLearner learner(config, spec, *risk);
  const std::vector<double> w = {1.0};
  learner.BeginTask(w);
  MakeRiskyNet(learner);
  if (fractions == "proposed") {
    torch::NoGradGuard no_grad;
    auto params = learner.proposal()->named_parameters();
    params["mlp.4.weight"].fill_(0.0f);
    params["mlp.4.bias"].fill_(0.0f);
  }
  return static_cast<int>(
      learner.TargetActions(torch::zeros({1, 1})).item<int64_t>());
}

TEST_F(DsfdqnTest, NeutralTargetActionBootstrapsFromTheHigherMean) {
  EXPECT_EQ(TargetActionUnder("neutral"), 1);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.1)"), 1);
  EXPECT_EQ(TargetActionUnder("neutral", "proposed"), 1);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.1)", "proposed"), 1);
}

TEST_F(DsfdqnTest, CvarTargetActionBootstrapsFromTheSafeAction) {
  EXPECT_EQ(TargetActionUnder("cvar(0.25)"), 0);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.5)"), 0);
  EXPECT_EQ(TargetActionUnder("cvar(0.25)", "proposed"), 0);
  EXPECT_EQ(TargetActionUnder("mean_variance(0.5)", "proposed"), 0);
}

// RiskValuesAt on hand-computed rows, B 2, K 2, A 1, D 1, quantiles 1 and 3:
//   row 0, edges (0, 0.25, 1): neutral 0.25·1 + 0.75·3 = 2.5; CVaR(0.5)
//     g(u) = min(2u, 1), masses 0.5 and 0.5: 2.0; VaR(0.5) interpolates
//     between τ̂ = 0.125 and 0.625: 1 + 2·(0.375/0.5) = 2.5;
//   row 1, edges (0, 0.5, 1): neutral 2, CVaR(0.5) 1 (the lower bin), and
//     mean-variance(0.5) 2 − 0.5·1 = 1.5.
TEST_F(DsfdqnTest, RiskValuesAtEachRowsOwnFractions) {
  const torch::Tensor q = torch::tensor({1.0f, 3.0f, 3.0f, 1.0f})
                              .view({2, 2, 1, 1});  // row 1 unsorted
  const torch::Tensor tau =
      torch::tensor({0.0f, 0.25f, 1.0f, 0.0f, 0.5f, 1.0f}).view({2, 3});
  const torch::Tensor w = torch::tensor({1.0f});
  auto at = [&](const char* spec, int row) {
    return RiskValuesAt(q, tau, w, *Risk(spec))[row][0].item<double>();
  };
  EXPECT_NEAR(at("neutral", 0), 2.5, 1e-6);
  EXPECT_NEAR(at("cvar(0.5)", 0), 2.0, 1e-6);
  EXPECT_NEAR(at("var(0.5)", 0), 2.5, 1e-6);
  EXPECT_NEAR(at("neutral", 1), 2.0, 1e-6);
  EXPECT_NEAR(at("cvar(0.5)", 1), 1.0, 1e-6);
  EXPECT_NEAR(at("mean_variance(0.5)", 1), 1.5, 1e-6);
  // at the uniform edges it is RiskValues with the cached fixed weights
  DsfNetwork net(5, 4, 3, DsfNetworkConfig{.hidden = 16, .num_cosines = 8});
  const Fractions f = FixedFractions(8);
  const torch::Tensor e = net->Embed(torch::randn({6, 5}));
  const torch::Tensor mid =
      torch::tensor(f.tau_hat).to(torch::kFloat32).view({1, 8}).expand({6, 8});
  const torch::Tensor edges =
      torch::tensor(f.tau).to(torch::kFloat32).view({1, 9}).expand({6, 9});
  const torch::Tensor w3 = torch::tensor({0.2f, 0.3f, 0.5f});
  const torch::Tensor q8 = net->Quantiles(e, mid.contiguous());
  for (const char* spec : {"neutral", "cvar(0.25)", "mean_variance(0.1)"}) {
    const auto risk = Risk(spec);
    const BinWeightCache cache(*risk, f.tau, f.tau_hat);
    EXPECT_LE((RiskValuesAt(q8, edges.contiguous(), w3, *risk) -
               RiskValues(q8, w3, cache))
                  .abs()
                  .max()
                  .item<float>(),
              1e-5f)
        << spec;
  }
}

// An FQF policy is evaluated at its proposal's fractions for each state:
// QuantilesAt returns those fractions and the sorted quantiles there, Psi
// is Σ_k (τ_{k+1} − τ_k) D(τ̂_k), and two states get different fractions.
TEST_F(DsfdqnTest, ProposalPolicyIsEvaluatedAtItsProposalForEachState) {
  constexpr int kObs = 5, kA = 4, kD = 3, kK = 6;
  DsfNetwork net(kObs, kA, kD,
                 DsfNetworkConfig{.hidden = 16, .num_cosines = 8});
  FractionProposalNet proposal(
      16, FractionProposalConfig{.hidden = 8, .num_fractions = kK});
  {
    // logits that vary with the state, so the fractions are far from k/K
    torch::NoGradGuard no_grad;
    for (auto& p : proposal->parameters()) p.mul_(2.5f);
  }
  const DsfNetPolicy policy(net, {0.2, 0.3, 0.5}, proposal);
  EXPECT_TRUE(policy.FractionsDependOnState());
  EXPECT_TRUE(policy.FractionsVary());
  EXPECT_EQ(policy.NumQuantiles(), kK);
  std::vector<std::vector<double>> edges;
  for (int s = 0; s < 2; ++s) {
    Observation obs;
    for (int i = 0; i < kObs; ++i) obs.x.push_back(s == 0 ? 0.5f * i : -1.0f);
    std::vector<double> q(kA * kK * kD), psi(kA * kD);
    Fractions f;
    policy.QuantilesAt(obs, q, &f);
    policy.Psi(obs, psi);
    torch::NoGradGuard no_grad;
    const torch::Tensor e = net->Embed(ObservationTensor(obs));
    const ProposedFractions want = proposal->forward(e);
    ASSERT_EQ(f.tau.size(), static_cast<size_t>(kK + 1));
    ASSERT_EQ(f.tau_hat.size(), static_cast<size_t>(kK));
    for (int k = 0; k <= kK; ++k) {
      EXPECT_NEAR(f.tau[k], want.tau[0][k].item<double>(), 1e-7);
    }
    for (int k = 0; k < kK; ++k) {
      EXPECT_NEAR(f.tau_hat[k], want.tau_hat[0][k].item<double>(), 1e-7);
    }
    const torch::Tensor d = net->Quantiles(e, want.tau_hat)[0];  // [K, A, D]
    const torch::Tensor sorted = std::get<0>(d.sort(0));
    for (int a = 0; a < kA; ++a) {
      for (int i = 0; i < kD; ++i) {
        double mean = 0.0;
        for (int k = 0; k < kK; ++k) {
          EXPECT_NEAR(q[(a * kK + k) * kD + i], sorted[k][a][i].item<double>(),
                      1e-6);
          mean += f.Mass(k) * d[k][a][i].item<double>();
        }
        EXPECT_NEAR(psi[a * kD + i], mean, 1e-5);
      }
    }
    edges.push_back(f.tau);
  }
  double largest = 0.0;  // between the two states' edges
  for (int k = 0; k <= kK; ++k) {
    largest = std::max(largest, std::abs(edges[0][k] - edges[1][k]));
  }
  EXPECT_GT(largest, 0.05);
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
  auto made =
      MakeLearner(config, testing::TinySpec(2, 2, 1, 0.9), nullptr, *risk);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.status().message().find("proposal.num_fractions = 16"),
            std::string::npos)
      << made.status().message();
  config.dsfdqn.proposal.num_fractions = 32;
  EXPECT_TRUE(
      MakeLearner(config, testing::TinySpec(2, 2, 1, 0.9), nullptr, *risk)
          .ok());
  // an FQF policy is evaluated at its proposal's N fractions
  config.dsfdqn.eval_quantiles = 16;
  made = MakeLearner(config, testing::TinySpec(2, 2, 1, 0.9), nullptr, *risk);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.status().message().find("eval_quantiles = 16"),
            std::string::npos)
      << made.status().message();
}

// ---------------------------------------------------------------------------
// Learning on stochastic random MDPs (20 states, 3 actions, 2 features, 3
// successors, 5% termination) with γ = 0.6 and one-hot observations.

struct Mdp {
  std::unique_ptr<Environment> env;
  const TabularModel* model = nullptr;
  EnvSpec spec;
};

Mdp MakeMdp(int seed, int variants) {
  RandomMdpConfig mdp;
  mdp.states = 20;
  mdp.actions = 3;
  mdp.features = 2;
  mdp.branches = 3;
  mdp.variants = variants;
  mdp.terminal = 0.05;
  mdp.seed = seed;
  Mdp out;
  out.env = std::move(MakeRandomMdp(mdp).value());
  out.model = out.env->Model();
  out.spec = out.env->Spec();
  out.spec.gamma = 0.6;
  return out;
}

// The MDP of the tabular tests (seed 50, two feature vectors per (s, a, s')),
// for the transfer and checkpoint tests.
Mdp MakeMdp() { return MakeMdp(/*seed=*/50, /*variants=*/2); }

// Small, fast settings: H 64, batch 64, N = M = K = 16 (fixed fractions
// are evaluated where they were trained), Adam 1e-3 (annealed by the test),
// hard target copy every 50 updates. κ = 0, the pinball loss: the returns
// here spread over ~1, and with κ = 1 the quantile Huber loss is quadratic
// over that whole spread, so it learns expectiles, not quantiles (measured:
// W1 ≈ 11% of the range with κ = 1 against 6% with κ = 0).
DsfdqnConfig SmallConfig(const std::string& fractions,
                         const std::string& loss = "both") {
  DsfdqnConfig config;
  config.network.hidden = 64;
  config.network.num_cosines = 32;
  config.train.batch_size = 64;
  config.train.lr = 1e-3;
  config.train.target_every = 50;
  config.train.replay.capacity = 100000;
  config.train.learning_starts = 1 << 30;  // updates are driven by the test
  config.fractions = fractions;
  config.loss = loss;
  config.kappa = 0.0;
  config.num_quantiles = 16;
  config.target_quantiles = 16;
  config.eval_quantiles = 16;
  config.proposal.num_fractions = 16;
  config.proposal.hidden = 32;
  // FQF's 1e-5 is for runs of millions of steps; in 1500 updates it leaves
  // the proposal near its random initial fractions (measured: ψ error 42%
  // of the range with 1e-5 and 1e-4, 21% with 1e-3)
  config.proposal.lr = 1e-3;
  return config;
}

Observation OneHot(int s, int num_states) {
  Observation obs;
  obs.x.assign(num_states, 0.0f);
  obs.x[s] = 1.0f;
  obs.state = s;
  return obs;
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

struct Accuracy {
  double psi_error = 0.0;      // max |mean D − ψ_oracle| / ψ range
  double psi_mean = 0.0;       // the same, averaged over (s, a, feature)
  double psi_p95 = 0.0;        // the 95th percentile of the same entries
  int psi_worst = -1;          // (s·A + a)·D + i of the max
  double w1 = 0.0;             // max W1 / feature range, over (s, a, feature)
  double w1_mean = 0.0;        // the same, averaged
  double w1_p95 = 0.0;         // the 95th percentile of the same entries
  int w1_worst = -1;           // (s·A + a)·D + i of the max
  double w_prime_error = 0.0;  // max |ψᵀw' − ψ_oracleᵀw'| / ψ range
};

// The learned policy's ψ and quantiles against the oracle ψ and the Monte
// Carlo distributions of its own greedy policy (as the tabular DSF test).
Accuracy Measure(const Mdp& mdp, const Policy& policy,
                 std::span<const double> w, std::span<const double> w_prime) {
  const TabularModel& model = *mdp.model;
  const int S = mdp.spec.num_states, A = mdp.spec.num_actions;
  const int D = mdp.spec.feature_dim, K = policy.NumQuantiles();
  std::vector<double> psi(static_cast<size_t>(S) * A * D);
  std::vector<double> quantiles(static_cast<size_t>(S) * A * K * D);
  std::vector<Fractions> fractions(S);  // per state: an FQF policy's vary
  for (int s = 0; s < S; ++s) {
    const Observation obs = OneHot(s, S);
    policy.Psi(obs, std::span<double>(psi).subspan(s * A * D, A * D));
    policy.QuantilesAt(
        obs, std::span<double>(quantiles).subspan(s * A * K * D, A * K * D),
        &fractions[s]);
  }
  const std::vector<int> greedy = GreedyPolicy(model, psi, w);
  const TabularPolicy pi = TabularPolicy::Deterministic(greedy, A);
  const std::vector<double> oracle = PolicyPsi(model, pi, mdp.spec.gamma);
  const auto [lo, hi] = std::minmax_element(oracle.begin(), oracle.end());
  const double psi_range = *hi - *lo;
  Accuracy acc;
  std::vector<double> psi_errors(oracle.size()), w1s(oracle.size());
  for (size_t k = 0; k < oracle.size(); ++k) {
    const double error = std::abs(psi[k] - oracle[k]) / psi_range;
    psi_errors[k] = error;
    if (error > acc.psi_error) {
      acc.psi_error = error;
      acc.psi_worst = static_cast<int>(k);
    }
    acc.psi_mean += error / oracle.size();
  }
  for (size_t sa = 0; sa < oracle.size() / D; ++sa) {
    double err = 0.0;
    for (int i = 0; i < D; ++i)
      err += (psi[sa * D + i] - oracle[sa * D + i]) * w_prime[i];
    acc.w_prime_error = std::max(acc.w_prime_error, std::abs(err) / psi_range);
  }

  // Monte Carlo returns of every (s, a); γ^40 = 1e-9 makes horizon 40 exact.
  Rng mc_rng(17);
  const int episodes = 1000;
  std::vector<std::vector<double>> samples(static_cast<size_t>(S) * A * D);
  std::vector<double> feature_lo(D, INFINITY), feature_hi(D, -INFINITY);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      const std::vector<double> mc = MonteCarloReturns(
          model, pi, s, a, mdp.spec.gamma, episodes, /*horizon=*/40, mc_rng);
      for (int i = 0; i < D; ++i) {
        auto& column = samples[(s * A + a) * D + i];
        for (int e = 0; e < episodes; ++e) column.push_back(mc[e * D + i]);
        const auto [mlo, mhi] =
            std::minmax_element(column.begin(), column.end());
        feature_lo[i] = std::min(feature_lo[i], *mlo);
        feature_hi[i] = std::max(feature_hi[i], *mhi);
      }
    }
  }
  std::vector<double> z(K);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      for (int i = 0; i < D; ++i) {
        const int k_sai = (s * A + a) * D + i;
        for (int k = 0; k < K; ++k) {
          z[k] = quantiles[((static_cast<size_t>(s) * A + a) * K + k) * D + i];
        }
        const double w1 =
            Wasserstein1ToSamples(z, fractions[s].tau, samples[k_sai]) /
            (feature_hi[i] - feature_lo[i]);
        w1s[k_sai] = w1;
        if (w1 > acc.w1) {
          acc.w1 = w1;
          acc.w1_worst = k_sai;
        }
        acc.w1_mean += w1 / oracle.size();
      }
    }
  }
  acc.psi_p95 = testing::NearestRankQuantile(psi_errors, 0.95);
  acc.w1_p95 = testing::NearestRankQuantile(w1s, 0.95);
  return acc;
}

// Transitions of uniform random behaviour, then `updates` updates at each
// learning rate in turn (a step-decay schedule).
struct Budget {
  int transitions = 0;
  std::vector<std::pair<int, double>> phases;  // (updates, lr)
};

Accuracy TrainAndMeasure(Mdp& mdp, const DsfdqnConfig& config,
                         const Budget& budget, std::span<const double> w,
                         std::span<const double> w_prime) {
  const auto risk = Risk("neutral");
  DsfdqnConfig seeded = config;
  seeded.train.seed += testing::TestSeedOffset();
  DsfdqnLearner learner(seeded, mdp.spec, *risk);
  learner.BeginTask(w);
  Rng rng(5 + seeded.train.seed);
  Collect(mdp, learner, budget.transitions, rng);
  for (const auto& [updates, lr] : budget.phases) {
    learner.set_learning_rate(lr);
    for (int u = 0; u < updates; ++u) learner.Update(rng);
  }
  return Measure(mdp, learner.Current(), w, w_prime);
}

// Acceptance (issue 4, made portable in issue 12): the learner's final
// greedy policy (Current()) against the DP oracle's ψ and the Monte Carlo
// distributions of that policy, over every (s, a) and feature (120
// entries). Asserted: the 95th percentile of the per-entry errors (the 6th
// largest of 120) within kPsiP95Tolerance of the ψ range for the mean and
// kW1P95Tolerance of the feature's range for W1, and no single entry past
// kMaxTolerance in either (see the tolerances below for the spreads).
//
// Seed 106 with one feature vector per (s, a, s') has the largest optimal
// action gap of seeds 0..199 for w = (0.3, 0.7) (0.042, ψ range 1.30; the
// SFDQN test's MDP), and ψ means that differ more between states than with
// two averaged variants (seed 50's ψ range is 0.80): at H 64 and 8000
// updates the max ψ error is 0.084 on seed 50 against 0.057 (fixed) and
// 0.047 (sampled) on seed 106. The buffer holds 400k transitions: ψ of the
// greedy policy solved on the empirical model of those transitions is within
// 0.9-1.4% of the oracle (seed 50 at 100k: 3.1%), the floor of any learner on
// them.
//
// Settings, from measurements (max ψ error, max W1 over the ranges, train
// seed 0 unless stated; the SmallConfig budget of 1500 updates at H 64 on
// seed 50 gave fixed 0.150, 0.064; sampled 0.188, 0.071; proposed 0.213,
// 0.098):
//   - H 128: at H 64 the error stops falling when the lr is annealed (fixed,
//     10000 updates: 0.055, 0.064), H 32 is worse (0.116, 0.076 after 6000),
//     H 128 reaches 0.03-0.04;
//   - 10000 updates, lr 1e-3 → 3e-4 → 1e-4 → 3e-5 in four equal steps: after
//     the 1e-3 step alone the max is 0.06-0.11, and it falls as lr steps down;
//   - B·N = 512 rows per update, as batch 16 × N = M = K = 32: batch 32 ×
//     16 gives the same for fixed (0.033-0.034, 0.031-0.042) and worse for
//     sampled (0.045, 0.048, 0.054 over three seeds) and proposed (0.138,
//     0.087 after 12000: the network is trained at the proposal's
//     fractions and evaluated at the midpoints, so fewer fractions
//     interpolate worse);
//   - no help: 64 cosines, κ = 0.02 or 0.05, no termination, an entropy
//     bonus on the proposal (0.01 to 2), proposal lr 3e-4 (0.075) or 3e-3
//     (0.055); loss "marginal" alone gives about the same maxima as "both";
//   - proposed: evaluated where it is trained, at its proposal's fractions
//     for each state (DsfNetPolicy, FQF's Σ Δτ D(τ̂)). At the K midpoints
//     instead, which the network never sees, the max ψ error is 0.061,
//     0.043 and 0.049 on seeds 0, 1, 2 (mean 1.7%).
// About 22 s, 22 s and 33 s of one idle core (fixed, sampled, proposed).
DsfdqnConfig AccuracyConfig(const std::string& fractions) {
  DsfdqnConfig config = SmallConfig(fractions);
  config.network.hidden = 128;
  config.train.batch_size = 16;
  config.train.replay.capacity = 400000;
  config.num_quantiles = 32;
  config.target_quantiles = 32;
  config.eval_quantiles = 32;
  config.proposal.num_fractions = 32;
  return config;
}

const Budget kAccuracyBudget = {
    .transitions = 400000,
    .phases = {{2500, 1e-3}, {2500, 3e-4}, {2500, 1e-4}, {2500, 3e-5}}};

// The tolerances, from the spread over train seeds 0, 1, 2
// (DSF_TEST_SEED_OFFSET) × OpenBLAS kernels Haswell (= Zen, bit for bit),
// Sandybridge and Nehalem (OPENBLAS_CORETYPE, on a Zen 3 machine), and seed
// 0 with ATen's default kernels (ATEN_CPU_CAPABILITY): another kernel sums
// in another order, so training follows another trajectory.
// Each is about 1.4× the worst value measured: on a SkylakeX CPU
// (AVX-512 kernels, which this machine cannot run) the max ψ error of
// proposed, seed 0, was 0.060, 1.28× the worst here. Measured, min-max
// over the 10 runs (the seed moves them most; the kernel by up to 0.007):
//             ψ p95          ψ max          W1 p95         W1 max
//   fixed     0.024-0.026    0.035-0.042    0.028-0.032    0.044-0.046
//   sampled   0.023-0.028    0.034-0.049    0.031-0.036    0.044-0.061
//   proposed  0.023-0.032    0.031-0.047    0.029-0.035    0.041-0.057
// (mean ψ error 1.0-1.2%, mean W1 2.0-2.2%). The max over 120 entries
// moves with the trajectory (proposed, seed 0: 0.047 here, 0.060 on
// SkylakeX); the 95th percentile moves far less. A learner that does not
// learn fails every bound: untrained (outputs ≈ 0) it scores ψ p95 1.25,
// W1 p95 0.69; after only the first 1000 updates at lr 1e-3 (a tenth of
// the budget, no annealing) ψ p95 0.10-0.11, W1 p95 0.066-0.073, ψ max
// 0.18-0.19 (fixed and proposed, seed 0).
constexpr double kPsiP95Tolerance = 0.045;  // 1.4 × 0.032
constexpr double kW1P95Tolerance = 0.05;    // 1.4 × 0.036
constexpr double kMaxTolerance = 0.085;     // 1.4 × 0.061 and 0.060

struct Tolerances {
  double psi_p95 = kPsiP95Tolerance;
  double w1_p95 = kW1P95Tolerance;
  double max = kMaxTolerance;
};

void ExpectLearnsTheDistributions(const std::string& fractions,
                                  const std::string& engine = "torch",
                                  const Tolerances& tol = {}) {
  const std::vector<double> w = {0.3, 0.7};
  const std::vector<double> w_prime = {0.7, -0.3};
  Mdp mdp = MakeMdp(/*seed=*/106, /*variants=*/1);
  DsfdqnConfig config = AccuracyConfig(fractions);
  config.engine = engine;
  const Accuracy acc =
      TrainAndMeasure(mdp, config, kAccuracyBudget, w, w_prime);
  std::printf(
      "%s %s: |ψ error|/range p95 %.4f max %.4f mean %.4f (worst entry %d), "
      "W1/range p95 %.4f max %.4f mean %.4f (worst entry %d)\n",
      engine.c_str(), fractions.c_str(), acc.psi_p95, acc.psi_error,
      acc.psi_mean, acc.psi_worst, acc.w1_p95, acc.w1, acc.w1_mean,
      acc.w1_worst);
  ::testing::Test::RecordProperty("p95_psi_error_over_range",
                                  std::to_string(acc.psi_p95));
  ::testing::Test::RecordProperty("max_psi_error_over_range",
                                  std::to_string(acc.psi_error));
  ::testing::Test::RecordProperty("p95_w1_over_range",
                                  std::to_string(acc.w1_p95));
  ::testing::Test::RecordProperty("max_w1_over_range", std::to_string(acc.w1));
  EXPECT_LE(acc.psi_p95, tol.psi_p95);
  EXPECT_LE(acc.w1_p95, tol.w1_p95);
  EXPECT_LE(acc.psi_error, tol.max);
  EXPECT_LE(acc.w1, tol.max);
}

TEST_F(DsfdqnTest, FixedFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("fixed");
}

TEST_F(DsfdqnTest, SampledFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("sampled");
}

TEST_F(DsfdqnTest, ProposedFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("proposed");
}

// Trained for w = (1, 0), the projected loss alone never constrains
// feature 1, so ψᵀw' for the orthogonal w' = (0, 1) is off; the marginal
// term of "both" learns it. The SmallConfig budget on the seed-50 MDP.
// Measured over train seeds 0, 1, 2 × OpenBLAS Haswell (= Zen),
// Sandybridge, Nehalem: w' error / ψ range 0.14-0.28 with "both",
// 2.03-2.39 with "projected", a ratio of 8.4-15.7 (seed 2 lowest), so the
// bound 4 leaves a factor 2. Were the marginal term of "both" to learn
// nothing of feature 1, both runs would be the "projected" run (ratio ≈ 1).
void ExpectProjectedLossAloneDoesNotTransfer(const std::string& engine,
                                             double min_ratio) {
  const std::vector<double> w = {1.0, 0.0};
  const std::vector<double> w_prime = {0.0, 1.0};
  const Budget budget = {.transitions = 100000,
                         .phases = {{1000, 1e-3}, {500, 2.5e-4}}};
  Mdp mdp_both = MakeMdp(), mdp_projected = MakeMdp();
  DsfdqnConfig both_config = SmallConfig("fixed", "both");
  DsfdqnConfig projected_config = SmallConfig("fixed", "projected");
  both_config.engine = projected_config.engine = engine;
  const Accuracy both =
      TrainAndMeasure(mdp_both, both_config, budget, w, w_prime);
  const Accuracy projected =
      TrainAndMeasure(mdp_projected, projected_config, budget, w, w_prime);
  std::printf("%s: w' error / ψ range: both %.4f, projected %.4f\n",
              engine.c_str(), both.w_prime_error, projected.w_prime_error);
  ::testing::Test::RecordProperty("both_w_prime_error",
                                  std::to_string(both.w_prime_error));
  ::testing::Test::RecordProperty("projected_w_prime_error",
                                  std::to_string(projected.w_prime_error));
  EXPECT_GE(projected.w_prime_error, min_ratio * both.w_prime_error);
}

TEST_F(DsfdqnTest, ProjectedLossAloneDoesNotTransferToAnOrthogonalTask) {
  ExpectProjectedLossAloneDoesNotTransfer("torch", 4.0);
}

// ---------------------------------------------------------------------------
// Checkpoints.

std::vector<torch::Tensor> Parameters(DsfdqnLearner& learner) {
  std::vector<torch::Tensor> out;
  if (learner.native()) {
    // online, target and Adam's moments of the native engine
    const native::DsfEngine& e = learner.native_engine();
    std::vector<std::span<const float>> parts = {
        e.online(), e.target(), std::span<const float>(e.adam().m),
        std::span<const float>(e.adam().v)};
    if (e.settings().proposed) {
      // and the online proposal with its Adam's moments
      const native::FractionProposal& p = e.proposal();
      parts.insert(parts.end(), {p.params(), std::span<const float>(p.adam().m),
                                 std::span<const float>(p.adam().v)});
    }
    for (std::span<const float> v : parts) {
      out.push_back(torch::from_blob(const_cast<float*>(v.data()),
                                     {static_cast<int64_t>(v.size())},
                                     torch::kFloat32)
                        .clone());
    }
    return out;
  }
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
// train.lr_decay_updates: lr falls linearly to lr_end, then stays there.
// With lr_end = 1e-12 after one update, the second update moves no
// parameter by more than ~1e-12 (Adam steps are about lr per parameter);
// with a constant lr it moves them by ~1e-3.
TEST_F(DsfdqnTest, LearningRateFallsLinearlyWithinATask) {
  DeepTrainConfig train;
  train.lr = 1e-3;
  train.lr_end = 1e-4;
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(train, 50), 1e-3);  // no decay
  train.lr_decay_updates = 100;
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(train, 0), 1e-3);
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(train, 50), 5.5e-4);
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(train, 100), 1e-4);
  EXPECT_DOUBLE_EQ(ScheduledLearningRate(train, 1000), 1e-4);

  auto second_update_change = [](int64_t decay_updates) {
    Mdp mdp = MakeMdp();
    const auto risk = Risk("neutral");
    DsfdqnConfig config = SmallConfig("fixed");
    config.engine = "torch";  // reads its module's parameters
    config.train.lr_decay_updates = decay_updates;
    config.train.lr_end = 1e-12;
    DsfdqnLearner learner(config, mdp.spec, *risk);
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    Rng rng(4);
    Collect(mdp, learner, 500, rng);
    learner.Update(rng);
    return testing::MaxParameterChange(*learner.online(),
                                       [&] { learner.Update(rng); });
  };
  EXPECT_LT(second_update_change(1), 1e-9);
  EXPECT_GT(second_update_change(0), 1e-4);
}

// With finished_task, a first task (w = (1, 0)) is learned and finished
// before, and the second bootstraps with the GPI action over both, so the
// finished network (and its proposal net) is part of the state.
void ExpectResumesBitForBit(const std::string& fractions,
                            bool finished_task = false,
                            const std::string& engine = "torch") {
  Mdp mdp = MakeMdp();
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig(fractions);
  config.engine = engine;
  config.network.hidden = 32;
  config.train.batch_size = 32;
  config.train.target_every = 30;  // a hard copy inside the continuation
  config.train.replay.capacity = 1000;
  config.train.learning_starts = 200;
  if (finished_task) config.train.target_action = "gpi";
  DsfdqnLearner learner(config, mdp.spec, *risk);
  Rng rng(9);
  if (finished_task) {
    learner.BeginTask(std::vector<double>{1.0, 0.0});
    Collect(mdp, learner, 230, rng);
    learner.FinishTask();
  }
  const std::vector<double> w = {0.3, 0.7};
  learner.BeginTask(w);
  Collect(mdp, learner, finished_task ? 20 : 250, rng);  // 51 updates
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
    if (s.next.terminated || s.next.truncated)
      mdp.env->Reset(env_rng, &current);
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
  EXPECT_EQ(restored.last_loss(), learner.last_loss());
  EXPECT_EQ(learner.updates(), finished_task ? 120 : 151);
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

TEST_F(DsfdqnTest, ProposedFractionsResumeBitForBitWithAFinishedTask) {
  ExpectResumesBitForBit("proposed", /*finished_task=*/true);
}

// ---------------------------------------------------------------------------
// The native engine (engine = "native", nn/native/dsf_engine.h): its update
// is checked against this learner's libtorch functions in
// dsf_nn_native_dsf_test; here the learner around it.

// The acceptance test of the torch engine, on the native engine, with the
// torch engine's bounds. Measured over train seeds 0, 1, 2
// (DSF_TEST_SEED_OFFSET) × OpenBLAS kernels Haswell, SkylakeX and Zen
// (OPENBLAS_CORETYPE; Haswell and Zen bit for bit) on a SkylakeX Xeon, whose
// native loops run their AVX-512 clone, min-max over the 9 runs:
//             ψ p95          ψ max          W1 p95         W1 max
//   fixed     0.022-0.027    0.037-0.062    0.030-0.034    0.047-0.066
//   sampled   0.026-0.031    0.039-0.048    0.032-0.036    0.049-0.057
// (mean ψ error 1.0-1.2%, mean W1 1.9-2.2%), as the torch engine's
// spread; the bounds are 1.45× (ψ p95), 1.39× (W1 p95) and 1.29× (max)
// the worst of them.
TEST_F(DsfdqnTest, NativeFixedFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("fixed", "native");
}

TEST_F(DsfdqnTest, NativeSampledFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("sampled", "native");
}

// FQF on the native engine (the native proposal, evaluated at its
// proposal for each state), with the torch engine's bounds. Measured over
// train seeds 0, 1, 2 × OPENBLAS_CORETYPE Haswell, Zen (bit for bit the
// same), Sandybridge and Nehalem on the 2-core AMD EPYC (AVX2, so the
// native loops ran their AVX2 clone; SkylakeX's kernels stop with SIGILL
// on it), min-max over the 9 distinct runs:
//             ψ p95          ψ max          W1 p95         W1 max
//   proposed  0.022-0.029    0.034-0.051    0.029-0.032    0.047-0.060
// (mean ψ error 1.0-1.2%, mean W1 2.0-2.1%; about 100 s each on the
// loaded machine), as the torch engine's proposed spread (0.023-0.032,
// 0.031-0.047, 0.029-0.035, 0.041-0.057); the bounds are 1.56× (ψ p95),
// 1.59× (W1 p95) and 1.41× (max) the worst of them.
TEST_F(DsfdqnTest,
       NativeProposedFractionsLearnOraclePsiAndMonteCarloQuantiles) {
  ExpectLearnsTheDistributions("proposed", "native");
}

// The transfer test on the native engine, with the torch engine's bound.
// Measured over train seeds 0, 1, 2 × OPENBLAS_CORETYPE Haswell, SkylakeX,
// Zen: w' error / ψ range 0.135-0.245 with "both", 2.12-2.55 with
// "projected", a ratio of 8.6-18.8, so the bound 4 leaves a factor 2.1.
TEST_F(DsfdqnTest, NativeProjectedLossAloneDoesNotTransferToAnOrthogonalTask) {
  ExpectProjectedLossAloneDoesNotTransfer("native", 4.0);
}

TEST_F(DsfdqnTest, NativeSampledFractionsResumeBitForBit) {
  ExpectResumesBitForBit("sampled", false, "native");
}

TEST_F(DsfdqnTest, NativeFixedFractionsResumeBitForBitWithAFinishedTask) {
  ExpectResumesBitForBit("fixed", /*finished_task=*/true, "native");
}

TEST_F(DsfdqnTest, NativeSampledFractionsResumeBitForBitWithAFinishedTask) {
  ExpectResumesBitForBit("sampled", /*finished_task=*/true, "native");
}

// FQF: the online proposal and its Adam are part of the state, and with a
// finished task its proposal too (the GPI target action evaluates the
// finished network at it).
TEST_F(DsfdqnTest, NativeProposedFractionsResumeBitForBit) {
  ExpectResumesBitForBit("proposed", false, "native");
}

TEST_F(DsfdqnTest, NativeProposedFractionsResumeBitForBitWithAFinishedTask) {
  ExpectResumesBitForBit("proposed", /*finished_task=*/true, "native");
}

// Both engines from the same initial parameters (the torch learner's
// networks, and FQF's proposal, overwritten with the native engine's
// draws), on the same minibatches and fraction draws (the same buffer
// contents and random stream), through two tasks with GPI target actions
// over the finished one (FQF: each at its own proposal), clipping, a
// step-size schedule and hard target copies: the parameters agree to float
// rounding after every task (measured on the AMD EPYC, the largest
// difference after 151 updates: 4.5e-8 fixed, 3.0e-8 sampled, 3.8e-7
// proposed and 5.7e-7 its proposal; the bound is 1e-5, and Adam moves a
// parameter by up to the step size, 1e-4 to 1e-3, per update). κ = 1: the
// quantile Huber loss's gradient is continuous in δ, so the engines'
// rounding differences stay that size (the pinball loss's jumps at δ = 0
// would let one flip move a parameter).
void ExpectNativeTrainsAsTheTorchEngine(const std::string& fractions) {
  SCOPED_TRACE(fractions);
  Mdp mdp = MakeMdp();
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig(fractions);
  config.engine = "native";
  config.kappa = 1.0;
  config.network.hidden = 16;
  config.network.num_cosines = 8;
  config.train.batch_size = 8;
  config.train.learning_starts = 10;
  config.train.replay.capacity = 500;
  config.train.target_every = 7;
  config.train.target_action = "gpi";
  config.train.grad_clip = 0.5;
  config.train.lr_decay_updates = 40;
  config.num_quantiles = config.target_quantiles = config.eval_quantiles = 4;
  config.proposal.num_fractions = 4;
  config.proposal.hidden = 8;
  DsfdqnLearner native(config, mdp.spec, *risk);
  config.engine = "torch";
  DsfdqnLearner torch_learner(config, mdp.spec, *risk);
  auto flat = [](const std::vector<torch::Tensor>& params) {
    std::vector<float> out;
    for (const torch::Tensor& p : params) {
      const torch::Tensor c = p.detach().contiguous();
      out.insert(out.end(), c.data_ptr<float>(),
                 c.data_ptr<float>() + c.numel());
    }
    return out;
  };
  auto max_diff = [](std::span<const float> a, std::span<const float> b) {
    EXPECT_EQ(a.size(), b.size());
    double m = 0.0;
    for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
      m = std::max(m, std::fabs(double(a[i]) - double(b[i])));
    }
    return m;
  };
  // the transitions of both tasks, fixed in advance
  struct Step {
    Observation obs;
    int action;
    TimeStep next;
  };
  Rng env_rng(21);
  std::vector<Step> steps;
  TimeStep current;
  mdp.env->Reset(env_rng, &current);
  for (int i = 0; i < 160; ++i) {
    Step s{current.obs, env_rng.UniformInt(mdp.spec.num_actions), {}};
    mdp.env->Step(s.action, &s.next);
    current = s.next;
    if (s.next.terminated || s.next.truncated) {
      mdp.env->Reset(env_rng, &current);
    }
    steps.push_back(std::move(s));
  }
  Rng rng_native(3), rng_torch(3);
  const std::vector<std::vector<double>> tasks = {{0.2, 0.8}, {0.9, 0.1}};
  for (int task = 0; task < 2; ++task) {
    native.BeginTask(tasks[task]);
    torch_learner.BeginTask(tasks[task]);
    const native::DsfEngine& engine = native.native_engine();
    {
      // the torch engine starts from the native engine's initial draws
      torch::NoGradGuard no_grad;
      const DsfNetwork from =
          DsfNetworkFromNative(engine.shape(), engine.online());
      HardUpdate(*torch_learner.online(), *from);
      HardUpdate(*torch_learner.target(), *from);
      if (fractions == "proposed") {
        const FractionProposalNet proposal = FractionProposalNetFromNative(
            engine.proposal().shape(), engine.proposal().params());
        HardUpdate(*torch_learner.proposal(), *proposal);
      }
    }
    for (int i = 80 * task; i < 80 * task + 80; ++i) {
      const Step& t = steps[i];
      const Transition transition{t.obs, t.action, t.next.phi, t.next.obs,
                                  t.next.terminated};
      native.Observe(transition, rng_native);
      torch_learner.Observe(transition, rng_torch);
    }
    EXPECT_EQ(native.updates(), torch_learner.updates());
    EXPECT_GT(native.updates(), 60);
    EXPECT_LT(
        max_diff(engine.online(), flat(torch_learner.online()->parameters())),
        1e-5)
        << "online, task " << task;
    EXPECT_LT(
        max_diff(engine.target(), flat(torch_learner.target()->parameters())),
        1e-5)
        << "target, task " << task;
    if (fractions == "proposed") {
      EXPECT_LT(max_diff(engine.proposal().params(),
                         flat(torch_learner.proposal()->parameters())),
                1e-5)
          << "proposal, task " << task;
    }
    EXPECT_NEAR(native.last_loss(), torch_learner.last_loss(),
                1e-4 * std::fabs(torch_learner.last_loss()))
        << "task " << task;
    native.FinishTask();
    torch_learner.FinishTask();
  }
}

TEST_F(DsfdqnTest, NativeFixedFractionsTrainAsTheTorchEngine) {
  ExpectNativeTrainsAsTheTorchEngine("fixed");
}

TEST_F(DsfdqnTest, NativeSampledFractionsTrainAsTheTorchEngine) {
  ExpectNativeTrainsAsTheTorchEngine("sampled");
}

TEST_F(DsfdqnTest, NativeProposedFractionsTrainAsTheTorchEngine) {
  ExpectNativeTrainsAsTheTorchEngine("proposed");
}

// Each engine's restore names the other's state.
TEST_F(DsfdqnTest, EachEngineRefusesTheOthersState) {
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig("sampled");
  config.network.hidden = 8;
  config.train.replay.capacity = 16;
  const EnvSpec spec = testing::TinySpec(2, 2, 1, 0.9);
  for (const char* engine : {"torch", "native"}) {
    SCOPED_TRACE(engine);
    DsfdqnConfig saved_config = config;
    saved_config.engine = engine;
    DsfdqnLearner saved(saved_config, spec, *risk);
    saved.BeginTask(std::vector<double>{1.0});
    std::stringstream state;
    ASSERT_TRUE(saved.SaveState(state).ok());
    const std::string other =
        std::string(engine) == "torch" ? "native" : "torch";
    DsfdqnConfig other_config = config;
    other_config.engine = other;
    DsfdqnLearner restoring(other_config, spec, *risk);
    const Status s = restoring.RestoreState(state);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(std::string("learner.dsfdqn.engine = \"") +
                               engine + "\""),
              std::string::npos)
        << s.message();
  }
}

TEST_F(DsfdqnTest, EitherEngineRunsEveryFractionKindAndNoOtherEngineIs) {
  for (const char* fractions : {"fixed", "sampled", "proposed"}) {
    for (const char* engine : {"torch", "native"}) {
      DsfdqnConfig config = SmallConfig(fractions);
      config.engine = engine;
      EXPECT_TRUE(ValidateDsfdqnConfig(config).ok())
          << fractions << ", " << engine;
    }
  }
  DsfdqnConfig config = SmallConfig("fixed");
  config.engine = "cuda";
  const Status s = ValidateDsfdqnConfig(config);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("\"cuda\" is not torch or native"),
            std::string::npos)
      << s.message();
}

// A native policy's file is the torch policy's of the same parameters but
// for its kind tag (7 instead of 4; FQF: 8 instead of 5, the proposal's
// archive included), and reads back as a native policy with the same
// parameters bit for bit; rewriting the tag makes it a torch policy with
// the same quantiles, fractions and ψ.
void ExpectNativePolicyFileIsTheTorchOnesWithItsOwnTag(
    const std::string& fractions) {
  SCOPED_TRACE(fractions);
  const bool proposed = fractions == "proposed";
  Mdp mdp = MakeMdp();
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig(fractions);
  config.engine = "native";
  config.network.hidden = 16;
  config.train.batch_size = 8;
  config.train.learning_starts = 20;
  DsfdqnLearner learner(config, mdp.spec, *risk);
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  Rng rng(4);
  Collect(mdp, learner, 60, rng);
  const std::unique_ptr<Policy> policy = learner.FinishTask();
  const auto& native_policy = dynamic_cast<const NativeDsfPolicy&>(*policy);
  EXPECT_EQ(native_policy.FractionsDependOnState(), proposed);

  std::stringstream native_file, torch_file;
  ASSERT_TRUE(WritePolicy(*policy, native_file).ok());
  const DsfNetwork net =
      DsfNetworkFromNative(native_policy.shape(), native_policy.params());
  const DsfNetPolicy torch_policy =
      proposed ? DsfNetPolicy(net, {0.3, 0.7},
                              FractionProposalNetFromNative(
                                  native_policy.proposal_shape(),
                                  native_policy.proposal_params()))
               : DsfNetPolicy(net, {0.3, 0.7}, config.eval_quantiles);
  ASSERT_TRUE(WritePolicy(torch_policy, torch_file).ok());
  // magic (8 bytes), version (4), then the kind tag (4, little-endian)
  std::string native_bytes = native_file.str();
  const std::string torch_bytes = torch_file.str();
  const uint32_t native_kind = proposed ? NativeDsfPolicy::kFileKindProposed
                                        : NativeDsfPolicy::kFileKind;
  const uint32_t torch_kind = proposed ? DsfNetPolicy::kFileKindProposed
                                       : DsfNetPolicy::kFileKindMidpoints;
  ASSERT_EQ(native_bytes.size(), torch_bytes.size());
  EXPECT_EQ(native_bytes[12], static_cast<char>(native_kind));
  EXPECT_EQ(torch_bytes[12], static_cast<char>(torch_kind));
  EXPECT_EQ(native_bytes.substr(16), torch_bytes.substr(16));

  auto read = ReadPolicy(native_file);
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* read_native = dynamic_cast<const NativeDsfPolicy*>(read->get());
  ASSERT_NE(read_native, nullptr);
  EXPECT_EQ(read_native->shape(), native_policy.shape());
  EXPECT_EQ(read_native->NumQuantiles(), config.eval_quantiles);
  EXPECT_EQ(read_native->FractionsDependOnState(), proposed);
  auto bitwise_equal = [](std::span<const float> a, std::span<const float> b) {
    return a.size() == b.size() &&
           std::memcmp(a.data(), b.data(), a.size_bytes()) == 0;
  };
  EXPECT_TRUE(bitwise_equal(read_native->params(), native_policy.params()));
  if (proposed) {
    EXPECT_EQ(read_native->proposal_shape(), native_policy.proposal_shape());
    EXPECT_TRUE(bitwise_equal(read_native->proposal_params(),
                              native_policy.proposal_params()));
  }

  native_bytes[12] = static_cast<char>(torch_kind);
  std::stringstream retagged(native_bytes);
  auto as_torch = ReadPolicy(retagged);
  ASSERT_TRUE(as_torch.ok()) << as_torch.status().message();
  EXPECT_EQ((*as_torch)->Kind(), PolicyKind::kDsfNet);
  EXPECT_EQ((*as_torch)->FractionsDependOnState(), proposed);
  const int n =
      mdp.spec.num_actions * config.eval_quantiles * mdp.spec.feature_dim;
  const int a_d = mdp.spec.num_actions * mdp.spec.feature_dim;
  for (int s = 0; s < 5; ++s) {
    const Observation obs = OneHot(s, mdp.spec.num_states);
    std::vector<double> want(n), got(n), psi_want(a_d), psi_got(a_d);
    Fractions f_want, f_got;
    policy->QuantilesAt(obs, want, &f_want);
    (*as_torch)->QuantilesAt(obs, got, &f_got);
    policy->Psi(obs, psi_want);
    (*as_torch)->Psi(obs, psi_got);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(got[i], want[i], 1e-5 * (1.0 + std::fabs(want[i])))
          << "state " << s << " quantile entry " << i;
    }
    for (int i = 0; i < a_d; ++i) {
      EXPECT_NEAR(psi_got[i], psi_want[i],
                  1e-5 * (1.0 + std::fabs(psi_want[i])))
          << "state " << s << " psi entry " << i;
    }
    ASSERT_EQ(f_got.tau.size(), f_want.tau.size());
    for (size_t k = 0; k < f_want.tau.size(); ++k) {
      EXPECT_NEAR(f_got.tau[k], f_want.tau[k], 1e-6) << "state " << s;
    }
  }
}

TEST_F(DsfdqnTest, NativePolicyFilesAreTheTorchEnginesFilesWithTheirOwnTag) {
  ExpectNativePolicyFileIsTheTorchOnesWithItsOwnTag("sampled");
}

TEST_F(DsfdqnTest,
       NativeProposedPolicyFilesAreTheTorchEnginesFilesWithTheirOwnTag) {
  ExpectNativePolicyFileIsTheTorchOnesWithItsOwnTag("proposed");
}

// A native FQF policy is evaluated at its proposal's fractions for each
// state, as the torch FQF policy of the same parameters
// (ProposalPolicyIsEvaluatedAtItsProposalForEachState checks that one
// against its definition): the same fractions, sorted quantiles and ψ =
// Σ_k (τ_{k+1} − τ_k) D(τ̂_k), different fractions for two states; it
// views the parameters it was given until Own hands it copies.
TEST_F(DsfdqnTest, NativeProposalPolicyIsEvaluatedAtItsProposalForEachState) {
  constexpr int kObs = 5, kA = 4, kD = 3, kK = 6;
  const native::DsfShape shape{
      .obs = kObs, .actions = kA, .features = kD, .hidden = 16, .cosines = 8};
  const native::ProposalShape pshape{
      .embedding = 16, .hidden = 8, .fractions = kK};
  Rng init(5);
  std::vector<float> params(shape.NumParams()), proposal(pshape.NumParams());
  native::InitDsfNet(shape, init, params);
  native::InitMlp(pshape.mlp(), init, proposal);
  // logits that vary with the state, so the fractions are far from k/K
  for (float& x : proposal) x *= 2.5f;
  NativeDsfPolicy policy(shape, params, {0.2, 0.3, 0.5}, pshape, proposal);
  const DsfNetPolicy want_policy(
      DsfNetworkFromNative(shape, params), {0.2, 0.3, 0.5},
      FractionProposalNetFromNative(pshape, proposal));
  EXPECT_TRUE(policy.FractionsDependOnState());
  EXPECT_TRUE(policy.FractionsVary());
  EXPECT_EQ(policy.NumQuantiles(), kK);
  EXPECT_EQ(policy.FileKind(), NativeDsfPolicy::kFileKindProposed);
  EXPECT_EQ(policy.Kind(), PolicyKind::kOther);
  std::vector<std::vector<double>> edges;
  std::vector<double> psi_before;
  Observation first;
  for (int s = 0; s < 2; ++s) {
    Observation obs;
    for (int i = 0; i < kObs; ++i) obs.x.push_back(s == 0 ? 0.5f * i : -1.0f);
    if (s == 0) first = obs;
    std::vector<double> q(kA * kK * kD), psi(kA * kD);
    std::vector<double> want_q(q.size()), want_psi(psi.size());
    Fractions f, want_f;
    policy.QuantilesAt(obs, q, &f);
    policy.Psi(obs, psi);
    want_policy.QuantilesAt(obs, want_q, &want_f);
    want_policy.Psi(obs, want_psi);
    ASSERT_EQ(f.tau.size(), static_cast<size_t>(kK + 1));
    ASSERT_EQ(f.tau_hat.size(), static_cast<size_t>(kK));
    for (int k = 0; k <= kK; ++k) EXPECT_NEAR(f.tau[k], want_f.tau[k], 1e-6);
    for (int k = 0; k < kK; ++k) {
      EXPECT_NEAR(f.tau_hat[k], want_f.tau_hat[k], 1e-6);
    }
    for (size_t i = 0; i < q.size(); ++i) {
      EXPECT_NEAR(q[i], want_q[i], 1e-5 * (1.0 + std::fabs(want_q[i])));
    }
    for (size_t i = 0; i < psi.size(); ++i) {
      EXPECT_NEAR(psi[i], want_psi[i], 1e-5 * (1.0 + std::fabs(want_psi[i])));
    }
    edges.push_back(f.tau);
    if (s == 0) psi_before = psi;
  }
  double largest = 0.0;  // between the two states' edges
  for (int k = 0; k <= kK; ++k) {
    largest = std::max(largest, std::abs(edges[0][k] - edges[1][k]));
  }
  EXPECT_GT(largest, 0.05);

  // a view until Own: a change of the proposal shows, then copies
  policy.Own(std::make_shared<const std::vector<float>>(params),
             std::make_shared<const std::vector<float>>(proposal));
  std::fill(proposal.begin(), proposal.end(), 0.0f);
  std::fill(params.begin(), params.end(), 0.0f);
  std::vector<double> psi_after(kA * kD);
  policy.Psi(first, psi_after);
  EXPECT_EQ(psi_after, psi_before);
}

// FQF on the native engine acts with Current() at the online proposal for
// each state, draws nothing from the stream, and hands over a frozen copy.
TEST_F(DsfdqnTest, NativeProposedLearnerActsWithCurrentAtItsProposal) {
  Mdp mdp = MakeMdp();
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig("proposed");
  config.engine = "native";
  config.network.hidden = 16;
  config.train.batch_size = 8;
  config.train.learning_starts = 20;
  DsfdqnLearner learner(config, mdp.spec, *risk);
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  Rng rng(3);
  const std::string before = rng.SaveState();
  const Policy& acting = learner.ActingPolicy(rng);
  EXPECT_EQ(&acting, &learner.Current());
  EXPECT_EQ(rng.SaveState(), before);
  EXPECT_TRUE(acting.FractionsDependOnState());
  const auto& current = dynamic_cast<const NativeDsfPolicy&>(acting);
  EXPECT_EQ(current.params().data(), learner.native_engine().online().data());
  EXPECT_EQ(current.proposal_params().data(),
            learner.native_engine().proposal().params().data());

  const Observation obs = OneHot(3, mdp.spec.num_states);
  const int n =
      mdp.spec.num_actions * config.eval_quantiles * mdp.spec.feature_dim;
  std::vector<double> q_before(n), q_after(n), q_frozen(n);
  current.Quantiles(obs, q_before);
  Collect(mdp, learner, 60, rng);  // 41 updates
  current.Quantiles(obs, q_after);
  EXPECT_NE(q_before, q_after);  // it follows the updates
  const std::unique_ptr<Policy> policy = learner.FinishTask();
  ASSERT_EQ(policy.get(), &current);
  EXPECT_NE(current.params().data(), learner.native_engine().online().data());
  EXPECT_NE(current.proposal_params().data(),
            learner.native_engine().proposal().params().data());
  learner.BeginTask(std::vector<double>{1.0, 0.0});
  Collect(mdp, learner, 40, rng);
  policy->Quantiles(obs, q_frozen);
  EXPECT_EQ(q_frozen, q_after);  // frozen
}

// IQN acting: the acting view draws K sorted fractions with edges k/K per
// greedy action, as SampledFractions draws them; Current() stays at the
// midpoints.
TEST_F(DsfdqnTest, NativeSampledActingViewResamplesAsSampledFractions) {
  const auto risk = Risk("neutral");
  DsfdqnConfig config = SmallConfig("sampled");
  config.engine = "native";
  config.network.hidden = 8;
  config.train.replay.capacity = 16;
  const EnvSpec spec = testing::TinySpec(2, 2, 1, 0.9);
  DsfdqnLearner learner(config, spec, *risk);
  learner.BeginTask(std::vector<double>{1.0});
  Rng rng(12), want_rng(12);
  const Policy& acting = learner.ActingPolicy(rng);
  const Fractions want = SampledFractions(config.eval_quantiles, want_rng);
  EXPECT_EQ(acting.EvalFractions().tau_hat, want.tau_hat);
  EXPECT_EQ(acting.EvalFractions().tau, want.tau);
  EXPECT_TRUE(acting.FractionsVary());
  EXPECT_EQ(learner.Current().EvalFractions().tau_hat,
            FixedFractions(config.eval_quantiles).tau_hat);
  EXPECT_FALSE(learner.Current().FractionsVary());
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

// ---------------------------------------------------------------------------
// Fraction strategies.

DsfdqnConfig StrategyConfig(const std::string& fractions) {
  DsfdqnConfig config;
  config.fractions = fractions;
  config.train.batch_size = 3;
  config.num_quantiles = 4;
  config.target_quantiles = fractions == "proposed" ? 4 : 5;
  config.eval_quantiles = fractions == "proposed" ? 4 : 6;
  config.proposal.num_fractions = 4;
  config.proposal.hidden = 8;
  return config;
}

// Fixed fractions are the midpoints (2k+1)/2N and (2j+1)/2M with masses 1/M,
// draw nothing, and add no loss, optimizer, module or acting view.
TEST_F(DsfdqnTest, FixedStrategyTrainsAndBootstrapsAtTheMidpoints) {
  const auto risk = Risk("neutral");
  const auto fractions = MakeFractionStrategy(StrategyConfig("fixed"), *risk);
  EXPECT_EQ(fractions->kind(), FractionKind::kFixed);
  Rng rng(5);
  const std::string before = rng.SaveState();
  const torch::Tensor e = torch::zeros({3, 16});
  const FractionStrategy::Training train = fractions->TrainingFractions(e, rng);
  const FractionStrategy::Target target =
      fractions->TargetFractions(fractions->EvalFractions(e), rng);
  EXPECT_EQ(rng.SaveState(), before);
  ASSERT_EQ(train.tau_hat.sizes(), (std::vector<int64_t>{3, 4}));
  ASSERT_EQ(target.tau.sizes(), (std::vector<int64_t>{3, 5}));
  for (int64_t b = 0; b < 3; ++b) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_FLOAT_EQ(train.tau_hat[b][k].item<float>(), (2 * k + 1) / 8.0f);
    }
    for (int j = 0; j < 5; ++j) {
      EXPECT_FLOAT_EQ(target.tau[b][j].item<float>(), (2 * j + 1) / 10.0f);
      EXPECT_FLOAT_EQ(target.mass[b][j].item<float>(), 0.2f);
    }
  }
  EXPECT_FALSE(train.proposed.tau.defined());
  const torch::Tensor loss = torch::tensor(1.5f);
  EXPECT_TRUE(fractions
                  ->Objective(loss, train, DsfNetParams{}, e, torch::Tensor(),
                              torch::Tensor(), torch::Tensor())
                  .is_same(loss));
  EXPECT_EQ(fractions->optimizer(), nullptr);
  EXPECT_TRUE(fractions->proposal().is_empty());
  DsfNetwork net(2, 2, 1, DsfNetworkConfig{.hidden = 16, .num_cosines = 4});
  EXPECT_EQ(fractions->MakeActingPolicy(net, {1.0}), nullptr);
  EXPECT_EQ(fractions->MakePolicy(net, {1.0})->NumQuantiles(), 6);
}

// Sampled fractions are B·N, then B·M, U(0,1) draws of the update's Rng in
// that order, with masses 1/M; the acting view is a separate policy.
TEST_F(DsfdqnTest, SampledStrategyDrawsTrainingThenTargetFractions) {
  const auto risk = Risk("neutral");
  const auto fractions = MakeFractionStrategy(StrategyConfig("sampled"), *risk);
  EXPECT_EQ(fractions->kind(), FractionKind::kSampled);
  Rng rng(5), want(5);
  const torch::Tensor e = torch::zeros({3, 16});
  const FractionStrategy::Training train = fractions->TrainingFractions(e, rng);
  const FractionStrategy::Target target =
      fractions->TargetFractions(fractions->EvalFractions(e), rng);
  for (int64_t b = 0; b < 3; ++b) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(train.tau_hat[b][k].item<float>(),
                static_cast<float>(want.Uniform()));
    }
  }
  for (int64_t b = 0; b < 3; ++b) {
    for (int j = 0; j < 5; ++j) {
      EXPECT_EQ(target.tau[b][j].item<float>(),
                static_cast<float>(want.Uniform()));
      EXPECT_FLOAT_EQ(target.mass[b][j].item<float>(), 0.2f);
    }
  }
  EXPECT_EQ(rng.SaveState(), want.SaveState());
  DsfNetwork net(2, 2, 1, DsfNetworkConfig{.hidden = 16, .num_cosines = 4});
  const auto current = fractions->MakePolicy(net, {1.0});
  const auto acting = fractions->MakeActingPolicy(net, {1.0});
  ASSERT_NE(acting, nullptr);
  EXPECT_NE(acting.get(), current.get());
  EXPECT_EQ(acting->NumQuantiles(), 6);
  EXPECT_EQ(fractions->optimizer(), nullptr);
}

// Proposed fractions: training at the proposal for s, bootstrapping at the
// proposal for s' with masses τ_{j+1} − τ_j; the fraction loss joins the
// objective, the proposal has its own optimizer and is kept per finished
// network, and its modules round-trip through SaveTask / ReadTask.
TEST_F(DsfdqnTest, ProposedStrategyTrainsAndBootstrapsAtTheProposal) {
  const auto risk = Risk("neutral");
  const DsfdqnConfig config = StrategyConfig("proposed");
  const auto fractions = MakeFractionStrategy(config, *risk);
  EXPECT_EQ(fractions->kind(), FractionKind::kProposed);
  DsfNetwork net(2, 2, 1, DsfNetworkConfig{.hidden = 16, .num_cosines = 4});
  fractions->BeginTask(net);
  ASSERT_FALSE(fractions->proposal().is_empty());
  ASSERT_NE(fractions->optimizer(), nullptr);
  Rng rng(5);
  const std::string before = rng.SaveState();
  const torch::Tensor obs = torch::randn({3, 2});
  const torch::Tensor e = net->Embed(obs);
  const FractionStrategy::Training train = fractions->TrainingFractions(e, rng);
  const ProposedFractions next = fractions->EvalFractions(e);
  const FractionStrategy::Target target = fractions->TargetFractions(next, rng);
  EXPECT_EQ(rng.SaveState(), before);
  const ProposedFractions want = fractions->proposal()->forward(e);
  EXPECT_TRUE(torch::equal(train.tau_hat, want.tau_hat));
  EXPECT_FALSE(train.tau_hat.requires_grad());
  EXPECT_TRUE(train.proposed.tau.requires_grad());
  EXPECT_TRUE(torch::equal(target.tau, want.tau_hat));
  EXPECT_TRUE(torch::equal(target.mass, want.tau.diff(1, 1)));
  EXPECT_NEAR(target.mass.sum(1)[0].item<float>(), 1.0f, 1e-6f);

  const torch::Tensor action = torch::tensor({0, 1, 0}, torch::kInt64);
  const torch::Tensor w = torch::tensor({1.0f});
  const DsfNetParams params = ParamsOf(*net);
  const torch::Tensor pred =
      TakenActionQuantiles(params, e, train.tau_hat, action);
  const torch::Tensor loss = torch::tensor(0.0f);
  const torch::Tensor objective =
      fractions->Objective(loss, train, params, e, action, pred, w);
  EXPECT_FALSE(objective.is_same(loss));
  objective.backward();
  double grad = 0.0;
  for (const auto& p : fractions->proposal()->parameters()) {
    grad += p.grad().abs().sum().item<double>();
  }
  EXPECT_GT(grad, 0.0);

  std::stringstream task;
  ASSERT_TRUE(fractions->SaveTask(task).ok());
  fractions->FinishTask();
  std::stringstream finished;
  ASSERT_TRUE(fractions->SaveFinished(0, finished).ok());
  const auto restored = MakeFractionStrategy(config, *risk);
  ASSERT_TRUE(restored->ReadFinished(finished, 0, net).ok());
  restored->BeginTask(net);
  ASSERT_TRUE(restored->ReadTask(task).ok());
  EXPECT_TRUE(
      torch::equal(restored->FinishedEvalFractions(0, e).tau, want.tau));
  EXPECT_TRUE(torch::equal(restored->EvalFractions(e).tau, want.tau));
}

}  // namespace
}  // namespace dsf
