#include "dsf/agents/tabular_dsf.h"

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
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

using testing::TinySpec;
using testing::State;

using testing::Risk;

TEST(SortQuantileColumns, SortsEachFeatureIndependently) {
  // [N=3, D=2]: column 0 = (3, 1, 2) → (1, 2, 3); column 1 = (0, 5, -1) →
  // (-1, 0, 5).
  std::vector<double> q = {3, 0, 1, 5, 2, -1};
  SortQuantileColumns(q, 3, 2);
  EXPECT_EQ(q, (std::vector<double>{1, -1, 2, 0, 3, 5}));
}

TEST(TabularDsfPolicy, QuantilesAreSortedAndPsiIsTheirMean) {
  // One state, one action, N = 2, D = 2; raw quantiles cross in feature 1.
  const std::vector<double> table = {1.0, 4.0, 3.0, 2.0};
  TabularDsfPolicy policy(1, 1, 2, 2, {0.5, 0.5}, table);
  std::vector<double> q(4), psi(2);
  policy.Quantiles(State(0), q);
  EXPECT_EQ(q, (std::vector<double>{1.0, 2.0, 3.0, 4.0}));
  policy.Psi(State(0), psi);
  // Masses 1/2 each: ψ = ((1+3)/2, (4+2)/2) = (2, 3).
  EXPECT_EQ(psi, (std::vector<double>{2.0, 3.0}));
  EXPECT_EQ(policy.EvalFractions().tau_hat, (std::vector<double>{0.25, 0.75}));
}

// A safe action (point mass at 1) and a risky one (atoms −2 and 5, mean 1.5)
// at s' = 1. One pinball step from D(0,0) = 0 with α = 1, γ = 0.5, φ = 0:
//   ∂J/∂p_k = −Σ_j ½ (τ̂_k − 1{t_j < p_k}), τ̂ = (0.25, 0.75).
// Neutral bootstraps from the risky action, targets (−1, 2.5):
//   p_0 = −α·½((−0.75) + 0.25)·(−1) = −0.25, p_1 = +0.25.
// CVaR(0.5) bootstraps from the safe action, targets (0.5, 0.5):
//   p_0 = 0.25, p_1 = 0.75.
void ExpectTargetActionUnderRisk(const std::string& risk_spec, double p0,
                                 double p1) {
  const auto risk = Risk(risk_spec);
  TabularDsfConfig config;
  config.num_quantiles = 2;
  config.lr = 1.0;
  config.loss = "marginal";
  TabularDsfLearner learner(config, TinySpec(2, 2, 1, 0.5), *risk);
  const std::vector<double> w = {1.0};
  learner.BeginTask(w);
  Rng rng(1);
  auto raw = learner.mutable_current_policy().mutable_quantile_table();
  // [S=2, A=2, N=2, D=1]: state 1, action 0 = (1, 1); action 1 = (−2, 5).
  raw[4] = 1.0;
  raw[5] = 1.0;
  raw[6] = -2.0;
  raw[7] = 5.0;
  const std::vector<double> phi = {0.0};
  learner.Observe({State(0), 0, phi, State(1), false}, rng);
  const auto block = learner.current_policy().Block(0, 0);
  EXPECT_DOUBLE_EQ(block[0], p0) << risk_spec;
  EXPECT_DOUBLE_EQ(block[1], p1) << risk_spec;
}

TEST(TabularDsfLearner, NeutralTargetActionBootstrapsFromTheHigherMean) {
  ExpectTargetActionUnderRisk("neutral", -0.25, 0.25);
}

TEST(TabularDsfLearner, CvarTargetActionBootstrapsFromTheSafeAction) {
  ExpectTargetActionUnderRisk("cvar(0.5)", 0.25, 0.75);
}

TEST(TabularDsfLearner, TerminalTargetIsThePointMassAtPhi) {
  const auto risk = Risk("neutral");
  TabularDsfConfig config;
  config.num_quantiles = 2;
  config.lr = 0.5;
  TabularDsfLearner learner(config, TinySpec(1, 1, 2, 0.9), *risk);
  const std::vector<double> w = {0.5, 0.5};
  learner.BeginTask(w);
  Rng rng(1);
  const std::vector<double> phi = {1.0, -1.0};
  learner.Observe({State(0), 0, phi, State(0), true}, rng);
  // Feature 0 targets 1 > 0: p_k += α·τ̂_k = 0.5·(0.25, 0.75).
  // Feature 1 targets −1 < 0: p_k −= α·(1 − τ̂_k) = −0.5·(0.75, 0.25).
  const auto block = learner.current_policy().Block(0, 0);
  EXPECT_DOUBLE_EQ(block[0], 0.125);
  EXPECT_DOUBLE_EQ(block[2], 0.375);
  EXPECT_DOUBLE_EQ(block[1], -0.375);
  EXPECT_DOUBLE_EQ(block[3], -0.125);
}

TEST(TabularDsfLearner, BothLossAddsTheProjectedGradient) {
  const auto risk = Risk("neutral");
  TabularDsfConfig config;
  config.num_quantiles = 1;
  config.lr = 0.5;
  config.loss = "both";
  TabularDsfLearner learner(config, TinySpec(1, 1, 2, 0.9), *risk);
  const std::vector<double> w = {0.25, 0.75};
  learner.BeginTask(w);
  Rng rng(1);
  const std::vector<double> phi = {1.0, 2.0};
  learner.Observe({State(0), 0, phi, State(0), true}, rng);
  // N = 1, τ̂ = 0.5, targets above 0: marginal gradient −0.5 per feature;
  // projected: Dᵀw target 1.75 > 0, gradient −0.5·w_i. Step α = 0.5:
  // p_i = 0.5·(0.5 + 0.5·w_i) = (0.3125, 0.4375).
  const auto block = learner.current_policy().Block(0, 0);
  EXPECT_DOUBLE_EQ(block[0], 0.3125);
  EXPECT_DOUBLE_EQ(block[1], 0.4375);
}

// Per-feature quantile regression from uniform random behaviour on the
// stochastic random MDP of the SF test (seed 50, γ = 0.6): the quantile mean
// converges to the oracle ψ of the learned greedy policy within 2% of the ψ
// range, and each feature's quantiles to the Monte Carlo distribution of
// that feature's discounted sum under that policy within W1 ≤ 5% of the
// feature's range (the tolerances). Measured with N = 32 and 6M
// steps over train seeds 0, 1, 2 (DSF_TEST_SEED_OFFSET): max ψ error 1.69%,
// 1.82%, 1.66% of the ψ range (the closest of the learning tests to its
// bound), max W1 1.80%, 1.55%, 1.60% of the range. No BLAS or ATen kernel
// is on this path: the same digits under OPENBLAS_CORETYPE=Nehalem,
// ATEN_CPU_CAPABILITY=default and glibc's non-FMA libm. With
// N = 16 the mean error stalls at 2.3–2.7% however long it trains: the
// midpoint quantiles miss part of the right tail that random termination
// gives the discounted sums, a bias of the representation, not noise.
TEST(TabularDsfLearner, ConvergesToOraclePsiAndMonteCarloDistributions) {
  RandomMdpConfig mdp;
  mdp.states = 20;
  mdp.actions = 3;
  mdp.features = 2;
  mdp.branches = 3;
  mdp.variants = 2;
  mdp.terminal = 0.05;
  mdp.seed = 50;
  auto env = MakeRandomMdp(mdp).value();
  const TabularModel& model = *env->Model();
  EnvSpec spec = env->Spec();
  spec.gamma = 0.6;
  const std::vector<double> w = {0.3, 0.7};
  const auto risk = Risk("neutral");

  TabularDsfConfig config;
  config.num_quantiles = 32;
  config.lr = 0.5;
  config.lr_power = 0.6;
  config.loss = "marginal";
  TabularDsfLearner learner(config, spec, *risk);
  learner.BeginTask(w);
  Rng rng(5 + testing::TestSeedOffset());
  TimeStep current, next;
  env->Reset(rng, &current);
  for (int step = 0; step < 6000000; ++step) {
    const int action = rng.UniformInt(spec.num_actions);
    env->Step(action, &next);
    learner.Observe({current.obs, action, next.phi, next.obs, next.terminated},
                    rng);
    if (next.terminated || next.truncated) {
      env->Reset(rng, &current);
    } else {
      std::swap(current, next);
    }
  }

  // Oracle ψ of the learned greedy policy (from the quantile means).
  const TabularDsfPolicy& policy = learner.current_policy();
  const int S = spec.num_states, A = spec.num_actions, D = spec.feature_dim;
  const int N = config.num_quantiles;
  std::vector<double> learned_psi(static_cast<size_t>(S) * A * D);
  std::vector<double> quantiles(static_cast<size_t>(S) * A * N * D);
  for (int s = 0; s < S; ++s) {
    Observation obs;
    obs.state = s;
    policy.Psi(obs, std::span<double>(learned_psi).subspan(s * A * D, A * D));
    policy.Quantiles(
        obs, std::span<double>(quantiles).subspan(s * A * N * D, A * N * D));
  }
  const std::vector<int> greedy = GreedyPolicy(model, learned_psi, w);
  const TabularPolicy pi = TabularPolicy::Deterministic(greedy, A);
  const std::vector<double> oracle = PolicyPsi(model, pi, spec.gamma);
  const auto [lo, hi] = std::minmax_element(oracle.begin(), oracle.end());
  const double psi_range = *hi - *lo;
  double max_psi_error = 0.0;
  for (size_t k = 0; k < oracle.size(); ++k) {
    max_psi_error =
        std::max(max_psi_error, std::abs(learned_psi[k] - oracle[k]));
  }
  // Tolerance: 2% of the oracle ψ range (see above).
  EXPECT_LE(max_psi_error, 0.02 * psi_range)
      << "max |mean D − ψ_oracle| = " << max_psi_error << ", range "
      << psi_range;

  // Monte Carlo returns of every (s, a) under the learned greedy policy.
  Rng mc_rng(17);
  const int episodes = 2000;
  std::vector<std::vector<double>> samples(static_cast<size_t>(S) * A * D);
  std::vector<double> feature_lo(D, INFINITY), feature_hi(D, -INFINITY);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      const std::vector<double> mc = MonteCarloReturns(
          model, pi, s, a, spec.gamma, episodes, /*horizon=*/200, mc_rng);
      for (int i = 0; i < D; ++i) {
        auto& column = samples[(s * A + a) * D + i];
        for (int e = 0; e < episodes; ++e) column.push_back(mc[e * D + i]);
        const auto [mlo, mhi] = std::minmax_element(column.begin(), column.end());
        feature_lo[i] = std::min(feature_lo[i], *mlo);
        feature_hi[i] = std::max(feature_hi[i], *mhi);
      }
    }
  }
  // Tolerance: W1 ≤ 5% of the feature's range of discounted sums (over all
  // Monte Carlo samples of all (s, a)), for every (s, a) and feature.
  const Fractions& fractions = policy.EvalFractions();
  double worst = 0.0;
  std::vector<double> z(N);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      for (int i = 0; i < D; ++i) {
        for (int k = 0; k < N; ++k) {
          z[k] = quantiles[((static_cast<size_t>(s) * A + a) * N + k) * D + i];
        }
        const double w1 = Wasserstein1ToSamples(
            z, fractions.tau, samples[(s * A + a) * D + i]);
        const double relative = w1 / (feature_hi[i] - feature_lo[i]);
        worst = std::max(worst, relative);
        EXPECT_LE(relative, 0.05) << "s=" << s << " a=" << a << " i=" << i
                                  << " W1=" << w1;
      }
    }
  }
  RecordProperty("max_psi_error_over_range",
                 std::to_string(max_psi_error / psi_range));
  RecordProperty("max_w1_over_range", std::to_string(worst));
  std::printf("max |ψ error|/range = %.4f, max W1/range = %.4f\n",
              max_psi_error / psi_range, worst);
}

// The DGPI target on the 3-state chain, as the tabular SF test of the same
// name but with one quantile per feature (τ̂ = 0.5, pinball loss): w =
// (0.3, 0.7); this policy's D(1, ·) = left (0.5, 0), right (0, 0.2) (own
// a' = left, values 0.15 > 0.14); a library member's D(1, ·) = left
// (0, 0.729), right (0, 0.9) (DGPI a' = right). From D(0, right) = (0.3,
// 0.1), lr α = 0.1, each feature moves by ±α/2 toward its target:
//   own: target 0.9·(0.5, 0) = (0.45, 0)  → (0.35, 0.05)
//   gpi: target 0.9·(0, 0.2) = (0, 0.18)  → (0.25, 0.15)
TEST(TabularDsfLearner, GpiTargetTakesTheLibrarysActionAndThisPolicysD) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  std::vector<double> member_table(3 * 2 * 1 * 2, 0.0);
  member_table[(1 * 2 + 0) * 2 + 1] = 0.729;
  member_table[(1 * 2 + 1) * 2 + 1] = 0.9;
  TabularDsfPolicy member(3, 2, 2, 1, {0.0, 1.0}, member_table);
  const std::vector<Policy*> library = {&member};
  const std::vector<double> w = {0.3, 0.7};
  const std::vector<double> phi = {0.0, 0.0};
  for (const std::string target : {"own", "gpi"}) {
    TabularDsfConfig config;
    config.num_quantiles = 1;
    config.lr = 0.1;
    config.kappa = 0.0;
    config.target_action = target;
    TabularDsfLearner learner(config, spec, **neutral);
    learner.UseLibrary(library);
    learner.BeginTask(w);
    std::span<double> t =
        learner.mutable_current_policy().mutable_quantile_table();
    t[(1 * 2 + 0) * 2 + 0] = 0.5;
    t[(1 * 2 + 1) * 2 + 1] = 0.2;
    t[(0 * 2 + 1) * 2 + 0] = 0.3;
    t[(0 * 2 + 1) * 2 + 1] = 0.1;
    Rng rng(0);
    learner.Observe({State(0), 1, phi, State(1), false}, rng);
    const auto q = learner.current_policy().quantile_table();
    SCOPED_TRACE(target);
    EXPECT_NEAR(q[(0 * 2 + 1) * 2 + 0], target == "own" ? 0.35 : 0.25, 1e-15);
    EXPECT_NEAR(q[(0 * 2 + 1) * 2 + 1], target == "own" ? 0.05 : 0.15, 1e-15);
  }
}

// update_library with one quantile per feature (pinball loss: each
// feature moves by ±α/2 toward its target): the step 0 --right--> 1 with
// φ = (0, 0) had its DGPI action from member 0, whose task is w_0 = (0, 1)
// and whose D_0(1, ·) is left (0, 0.729), right (0, 0.9). Its own target
// takes a' = right (0.9 > 0.729 under w_0): 0.9 · (0, 0.9) = (0, 0.81)
// (a' = left would give (0, 0.6561)). From D_0(0, right) = (0.3, 0.7) at
// α = 0.1: (0.3 − 0.05, 0.7 + 0.05) = (0.25, 0.75), and the member is
// reported changed. Without the option, or when this policy attained the
// choice (gpi_policy = -1), the member stays (0.3, 0.7).
TEST(TabularDsfLearner, UpdatesTheLibraryMemberThatAttainedTheDgpiChoice) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  const std::vector<double> phi = {0.0, 0.0};
  for (const bool update : {true, false}) {
    for (const int chosen : {0, -1}) {
      std::vector<double> table(3 * 2 * 1 * 2, 0.0);
      table[(1 * 2 + 0) * 2 + 1] = 0.729;
      table[(1 * 2 + 1) * 2 + 1] = 0.9;
      table[(0 * 2 + 1) * 2 + 0] = 0.3;
      table[(0 * 2 + 1) * 2 + 1] = 0.7;
      TabularDsfPolicy member(3, 2, 2, 1, {0.0, 1.0}, table);
      TabularDsfConfig config;
      config.num_quantiles = 1;
      config.lr = 0.1;
      config.kappa = 0.0;
      config.update_library = update;
      TabularDsfLearner learner(config, spec, **neutral);
      learner.UseLibrary(std::vector<Policy*>{&member});
      learner.BeginTask(std::vector<double>{0.3, 0.7});
      Rng rng(0);
      Transition t{State(0), 1, phi, State(1), false};
      t.gpi_policy = chosen;
      learner.Observe(t, rng);
      const auto block = member.Block(0, 1);
      SCOPED_TRACE(::testing::Message() << update << " " << chosen);
      const bool changed = update && chosen == 0;
      EXPECT_NEAR(block[0], changed ? 0.25 : 0.3, 1e-15);
      EXPECT_NEAR(block[1], changed ? 0.75 : 0.7, 1e-15);
      EXPECT_EQ(learner.ChangedLibraryMembers(),
                changed ? std::vector<int>{0} : std::vector<int>{});
    }
  }
}

// warm_start = "gpi" with one quantile per feature, w = (0.3, 0.7) and two
// members (neutral: the value of a block is its mean, here the block):
//   A: D_A(0, ·) = left (1, 0), right (0, 0)  → max value at 0: 0.3
//      D_A(1, ·) = left (0, 0), right (0, 0.5) → 0.35
//   B: D_B(0, ·) = left (0, 0), right (0, 0.2) → 0.14
//      D_B(1, ·) = left (2, 0), right (0, 0)   → 0.6
// and D(2, ·) = 0 for both (a tie: A). The new policy starts with A's
// blocks at states 0 and 2 and B's at state 1; "none" leaves init = 0.25.
TEST(TabularDsfLearner, WarmStartCopiesEachStatesBlocksFromTheBestMember) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  std::vector<double> a(12, 0.0), b(12, 0.0);
  a[(0 * 2 + 0) * 2 + 0] = 1.0;
  a[(1 * 2 + 1) * 2 + 1] = 0.5;
  b[(0 * 2 + 1) * 2 + 1] = 0.2;
  b[(1 * 2 + 0) * 2 + 0] = 2.0;
  TabularDsfPolicy member_a(3, 2, 2, 1, {1.0, 0.0}, a);
  TabularDsfPolicy member_b(3, 2, 2, 1, {0.0, 1.0}, b);
  for (const std::string warm : {"gpi", "none"}) {
    TabularDsfConfig config;
    config.num_quantiles = 1;
    config.init = 0.25;
    config.warm_start = warm;
    TabularDsfLearner learner(config, spec, **neutral);
    learner.UseLibrary(std::vector<Policy*>{&member_a, &member_b});
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    const auto t = learner.current_policy().quantile_table();
    const std::vector<double> got(t.begin(), t.end());
    SCOPED_TRACE(warm);
    if (warm == "none") {
      EXPECT_EQ(got, std::vector<double>(12, 0.25));
    } else {
      std::vector<double> want(a);
      std::copy(b.begin() + 4, b.begin() + 8, want.begin() + 4);
      EXPECT_EQ(got, want);
    }
  }
}

// One step with one replay, by hand (one quantile, pinball loss, α = 0.5,
// w = (0.6, 0.4)): a terminal transition with φ = (1, 0) from D = 0. The
// live step moves feature 0 by α/2 toward 1 (0.25) and leaves feature 1 at
// its target 0 (a tie has no gradient); its δᵀw = 1 · 0.6 = 0.6. The
// buffer holds only that transition, so the replay steps it again: (0.5,
// 0), and its priority becomes |δᵀw| = 0.75 · 0.6 = 0.45.
TEST(TabularDsfLearner, ReplaysAStoredTransitionAfterEachStep) {
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  TabularDsfConfig config;
  config.num_quantiles = 1;
  config.lr = 0.5;
  config.kappa = 0.0;
  config.replay.per_step = 1;
  config.replay.capacity = 4;
  TabularDsfLearner learner(config, TinySpec(2, 2, 2, 0.9), **neutral);
  learner.BeginTask(std::vector<double>{0.6, 0.4});
  Rng rng(0);
  const std::vector<double> phi = {1.0, 0.0};
  learner.Observe({State(0), 1, phi, State(1), true}, rng);
  const auto block = learner.current_policy().Block(0, 1);
  EXPECT_DOUBLE_EQ(block[0], 0.5);
  EXPECT_DOUBLE_EQ(block[1], 0.0);
  ASSERT_NE(learner.replay(), nullptr);
  EXPECT_EQ(learner.replay()->size(), 1);
  EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.45);
}

// replay.reprioritize by hand (one quantile, pinball loss, lr 0.5, γ = 0.9,
// per_step 1) on the 3-state chain. Task 1, w1 = (1, 0): the step T =
// 0 --right--> 1 with φ = (1, 0) moves D(0, right) from 0 to (0.25, 0) and
// its replay (δᵀw1 = 0.75) to (0.5, 0), leaving priority 0.75. Task 2, w2 =
// (0.3, 0.7), GPI target, warm start, library {task 1's policy M, B} with
// D_B(1, left) = (0, 0.5) (w = (0, 1)): the new policy starts with M's
// blocks at state 0 (mean value 0.15 > 0) and B's at state 1 (0.35 > 0), so
// T's target takes a' = left at s' = 1: (1, 0) + 0.9·(0, 0.5) = (1, 0.45),
// δ = (0.5, 0.45), δᵀw2 = 0.465. Without the option T keeps 0.75.
TEST(TabularDsfLearner, ReprioritizesTheBufferForEachNewTask) {
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  for (const bool reprioritize : {true, false}) {
    TabularDsfConfig config;
    config.num_quantiles = 1;
    config.lr = 0.5;
    config.kappa = 0.0;
    config.target_action = "gpi";
    config.warm_start = "gpi";
    config.replay.per_step = 1;
    config.replay.capacity = 4;
    config.replay.reprioritize = reprioritize;
    TabularDsfLearner learner(config, spec, **neutral);
    learner.UseLibrary({});
    learner.BeginTask(std::vector<double>{1.0, 0.0});
    Rng rng(0);
    const std::vector<double> phi = {1.0, 0.0};
    learner.Observe({State(0), 1, phi, State(1), false}, rng);
    EXPECT_DOUBLE_EQ(learner.current_policy().Block(0, 1)[0], 0.5);
    EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.75);
    const std::unique_ptr<Policy> m = learner.FinishTask();
    std::vector<double> b(12, 0.0);
    b[(1 * 2 + 0) * 2 + 1] = 0.5;
    TabularDsfPolicy member_b(3, 2, 2, 1, {0.0, 1.0}, b);
    learner.UseLibrary(std::vector<Policy*>{m.get(), &member_b});
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    SCOPED_TRACE(reprioritize);
    EXPECT_DOUBLE_EQ(learner.current_policy().Block(1, 0)[1], 0.5);
    EXPECT_NEAR(learner.replay()->priority(0), reprioritize ? 0.465 : 0.75,
                1e-15);
  }
}

// replay.sweeps = 1 by hand (one quantile, pinball loss: each step moves a
// quantile by α·τ̂ = 0.25 toward its target, α = 0.5, γ = 0.9) on the
// 3-state chain: task 1 stores T1 = 0 --right--> 1 (φ = 0) and T2 =
// 1 --right--> end (φ = (1, 0)). Task 2 (w2 = (0.3, 0.7)) starts from D = 0
// and sweeps newest first: T2 moves D(1, right) to (0.25, 0), then T1's
// target (a' = right) is 0.9·(0.25, 0) = (0.225, 0) > 0, so D(0, right)
// moves to (0.25, 0). Oldest first, T1 would have had the target 0 (a tie,
// no move).
TEST(TabularDsfLearner, SweepsTheBufferNewestFirstAtTheStartOfATask) {
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  TabularDsfConfig config;
  config.num_quantiles = 1;
  config.lr = 0.5;
  config.kappa = 0.0;
  config.replay.per_step = 1;
  config.replay.capacity = 4;
  config.replay.sweeps = 1;
  TabularDsfLearner learner(config, TinySpec(3, 2, 2, 0.9), **neutral);
  learner.BeginTask(std::vector<double>{1.0, 0.0});
  Rng rng(0);
  const std::vector<double> none = {0.0, 0.0}, right = {1.0, 0.0};
  learner.Observe({State(0), 1, none, State(1), false}, rng);
  learner.Observe({State(1), 1, right, State(2), true}, rng);
  learner.FinishTask();
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  EXPECT_DOUBLE_EQ(learner.current_policy().Block(1, 1)[0], 0.25);
  EXPECT_DOUBLE_EQ(learner.current_policy().Block(0, 1)[0], 0.25);
  EXPECT_DOUBLE_EQ(learner.current_policy().Block(0, 1)[1], 0.0);
  EXPECT_DOUBLE_EQ(learner.current_policy().Block(0, 0)[0], 0.0);
}

// Two tasks on a 4-state MDP of random transitions with replay, the GPI
// target, update_library and the warm start: the second task from a
// learner restored after the first (its library the first task's policy,
// copied) equals the uninterrupted one, quantiles and library member alike.
TEST(TabularDsfLearner, ReplayStateResumesBitForBit) {
  const auto neutral = MakeRiskOperator("neutral");
  ASSERT_TRUE(neutral.ok());
  TabularDsfConfig config;
  config.num_quantiles = 4;
  config.target_action = "gpi";
  config.update_library = true;
  config.warm_start = "gpi";
  config.replay.per_step = 3;
  config.replay.capacity = 64;
  config.replay.reprioritize = true;
  config.replay.sweeps = 1;
  const EnvSpec spec = TinySpec(4, 2, 2, 0.9);
  const auto table_of = [](const Policy& p) {
    const auto t = static_cast<const TabularDsfPolicy&>(p).quantile_table();
    return std::vector<double>(t.begin(), t.end());
  };
  const auto run_task = [&](TabularDsfLearner& learner, Rng& rng,
                            std::vector<double> w) {
    learner.BeginTask(w);
    for (int k = 0; k < 200; ++k) {
      const int s = rng.UniformInt(4), a = rng.UniformInt(2);
      const int s2 = rng.UniformInt(4);
      const std::vector<double> phi = {rng.Uniform(), rng.Uniform()};
      Transition t{State(s), a, phi, State(s2), k % 17 == 16};
      t.gpi_policy = k % 3 == 0 ? 0 : -1;
      learner.Observe(t, rng);
    }
    return learner.FinishTask();
  };
  TabularDsfLearner first(config, spec, **neutral);
  Rng rng(11);
  first.UseLibrary({});
  const std::unique_ptr<Policy> policy = run_task(first, rng, {1.0, 0.0});
  std::stringstream state;
  ASSERT_TRUE(first.SaveState(state).ok());
  TabularDsfLearner restored(config, spec, **neutral);
  ASSERT_TRUE(restored.RestoreState(state).ok());
  TabularDsfPolicy member_a(4, 2, 2, 4, {1.0, 0.0}, table_of(*policy));
  TabularDsfPolicy member_b(4, 2, 2, 4, {1.0, 0.0}, table_of(*policy));
  first.UseLibrary(std::vector<Policy*>{&member_a});
  restored.UseLibrary(std::vector<Policy*>{&member_b});
  Rng rng_copy = rng;
  EXPECT_EQ(table_of(*run_task(first, rng, {0.3, 0.7})),
            table_of(*run_task(restored, rng_copy, {0.3, 0.7})));
  EXPECT_EQ(table_of(member_a), table_of(member_b));
  EXPECT_NE(table_of(member_a), table_of(*policy));  // it was updated
  EXPECT_EQ(first.ChangedLibraryMembers(), std::vector<int>{0});
}

}  // namespace
}  // namespace dsf
