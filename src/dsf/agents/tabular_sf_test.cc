#include "dsf/agents/tabular_sf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/agents/test_util.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

using testing::TinySpec;
using testing::State;

TEST(StepSize, FollowsThePowerLawOfTheUpdateCount) {
  // α_n = lr·(1+n)^(−p): 0.5·1 = 0.5 at n = 0, 0.5·4^(−1) = 0.125 at n = 3.
  EXPECT_DOUBLE_EQ(StepSize(0.5, 1.0, 0), 0.5);
  EXPECT_DOUBLE_EQ(StepSize(0.5, 1.0, 3), 0.125);
  EXPECT_DOUBLE_EQ(StepSize(0.5, 0.5, 3), 0.25);
  EXPECT_DOUBLE_EQ(StepSize(0.3, 0.0, 1000), 0.3);
}

TEST(TabularSfLearner, TerminalUpdateMovesTowardPhiOnly) {
  TabularSfConfig config;
  config.lr = 0.5;
  TabularSfLearner learner(config, TinySpec(2, 2, 2, 0.9));
  const std::vector<double> w = {0.5, 0.5};
  learner.BeginTask(w);
  const Observation s0 = State(0), s1 = State(1);
  const std::vector<double> phi = {1.0, 2.0};
  Rng rng(1);
  learner.Observe({s0, 1, phi, s1, /*terminated=*/true}, rng);
  // ψ(0,1) = 0 + 0.5·(φ − 0) = (0.5, 1.0); every other entry stays 0.
  const auto table = learner.current_policy().psi_table();
  const std::vector<double> expected = {0, 0, 0.5, 1.0, 0, 0, 0, 0};
  EXPECT_EQ(std::vector<double>(table.begin(), table.end()), expected);
  EXPECT_EQ(learner.update_counts()[1], 1);
}

TEST(TabularSfLearner, BootstrapsFromTheGreedyNextActionForW) {
  TabularSfConfig config;
  config.lr = 1.0;
  TabularSfLearner learner(config, TinySpec(2, 2, 2, 0.5));
  const std::vector<double> w = {1.0, 0.0};
  learner.BeginTask(w);
  const Observation s0 = State(0), s1 = State(1);
  Rng rng(1);
  // With α = 1 a terminal update writes φ: ψ(1,0) = (1, 9), ψ(1,1) = (3, 0).
  const std::vector<double> phi_a = {1.0, 9.0}, phi_b = {3.0, 0.0};
  learner.Observe({s1, 0, phi_a, s0, true}, rng);
  learner.Observe({s1, 1, phi_b, s0, true}, rng);
  // Q_w(1,·) = (1, 3): a' = 1, so ψ(0,0) = φ + 0.5·(3, 0) = (2, 1) for φ = (0.5, 1).
  const std::vector<double> phi = {0.5, 1.0};
  learner.Observe({s0, 0, phi, s1, false}, rng);
  const auto psi = learner.current_policy().StateRow(0);
  EXPECT_DOUBLE_EQ(psi[0], 2.0);
  EXPECT_DOUBLE_EQ(psi[1], 1.0);
}

TEST(TabularSfLearner, TiesInTheTargetGoToTheLowestAction) {
  TabularSfConfig config;
  config.lr = 1.0;
  TabularSfLearner learner(config, TinySpec(2, 2, 2, 1.0));
  const std::vector<double> w = {1.0, 0.0};
  learner.BeginTask(w);
  const Observation s0 = State(0), s1 = State(1);
  Rng rng(1);
  // Q_w(1,·) = (1, 1) but ψ_1 differs: ψ(1,0) = (1, 4), ψ(1,1) = (1, 7).
  const std::vector<double> phi_a = {1.0, 4.0}, phi_b = {1.0, 7.0};
  learner.Observe({s1, 0, phi_a, s0, true}, rng);
  learner.Observe({s1, 1, phi_b, s0, true}, rng);
  const std::vector<double> zero = {0.0, 0.0};
  learner.Observe({s0, 1, zero, s1, false}, rng);
  // a' = 0 (lowest among ties): ψ(0,1) = (1, 4).
  const auto psi = learner.current_policy().StateRow(0);
  EXPECT_DOUBLE_EQ(psi[2], 1.0);
  EXPECT_DOUBLE_EQ(psi[3], 4.0);
}

TEST(TabularSfLearner, FinishTaskHandsOverTheLearnedTable) {
  TabularSfConfig config;
  config.init = 0.25;
  TabularSfLearner learner(config, TinySpec(3, 2, 1, 0.9));
  const std::vector<double> w = {1.0};
  learner.BeginTask(w);
  std::unique_ptr<Policy> policy = learner.FinishTask();
  ASSERT_NE(policy, nullptr);
  EXPECT_EQ(policy->NumQuantiles(), 0);
  EXPECT_EQ(policy->Task()[0], 1.0);
  std::vector<double> psi(2);
  policy->Psi(State(2), psi);
  EXPECT_EQ(psi, (std::vector<double>{0.25, 0.25}));
}

// Q-learning on ψ from uniform random behaviour (ε = 1) on a stochastic
// random MDP converges to the DP oracle's ψ of its own greedy policy. The
// learner and the oracle use γ = 0.6 (the MDP's own 0.9 needs far more
// steps for 2%); seed 50's optimal action gaps are ≥ 0.03, so the greedy
// policy settles. Measured over train seeds 0, 1, 2 (DSF_TEST_SEED_OFFSET):
// max error 1.29%, 1.51%, 1.39% of the range. No BLAS or ATen kernel is on
// this path: the same digits under OPENBLAS_CORETYPE=Nehalem,
// ATEN_CPU_CAPABILITY=default and glibc's non-FMA libm
// (GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX).
TEST(TabularSfLearner, ConvergesToTheOraclePsiOfItsGreedyPolicy) {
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

  TabularSfConfig config;
  config.lr = 1.0;
  config.lr_power = 0.8;
  TabularSfLearner learner(config, spec);
  learner.BeginTask(w);
  Rng rng(5 + testing::TestSeedOffset());
  TimeStep current, next;
  env->Reset(rng, &current);
  for (int step = 0; step < 3000000; ++step) {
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

  // Oracle: ψ of the learned greedy policy, by dynamic programming.
  const auto learned = learner.current_policy().psi_table();
  const std::vector<int> greedy = GreedyPolicy(model, learned, w);
  const std::vector<double> oracle = PolicyPsi(
      model, TabularPolicy::Deterministic(greedy, spec.num_actions),
      spec.gamma);
  const auto [lo, hi] = std::minmax_element(oracle.begin(), oracle.end());
  const double range = *hi - *lo;
  double max_error = 0.0;
  for (size_t k = 0; k < oracle.size(); ++k) {
    max_error = std::max(max_error, std::abs(learned[k] - oracle[k]));
  }
  // Tolerance: 2% of the oracle ψ range over all (s, a) and features.
  EXPECT_GT(range, 0.1);
  EXPECT_LE(max_error, 0.02 * range)
      << "max |ψ − ψ_oracle| = " << max_error << ", range " << range;
  RecordProperty("max_error_over_range", std::to_string(max_error / range));
  std::printf("max |ψ error|/range = %.4f\n", max_error / range);
}

// The GPI target on the 3-state chain (envs/tabular/chain.h: actions 0 left,
// 1 right, γ 0.9), one update of ψ(0, right) → s' = 1 with φ = (0, 0), by
// hand. w = (0.3, 0.7). This policy's ψ(1, ·): left (0.5, 0), right (0, 0.2),
// so q(1, ·) = (0.15, 0.14) and its own a' is left. A library member has
// ψ(1, ·) = left (0, 0.729), right (0, 0.9): q = (0.5103, 0.63), so the GPI
// action over both is right. With α = 0.5 from ψ(0, right) = (0, 0):
//   own: 0.5 · 0.9 · (0.5, 0) = (0.225, 0)
//   gpi: 0.5 · 0.9 · (0, 0.2) = (0, 0.09)   (this policy's ψ(1, right))
TEST(TabularSfLearner, GpiTargetTakesTheLibrarysActionAndThisPolicysPsi) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  std::vector<double> member_psi(3 * 2 * 2, 0.0);
  member_psi[(1 * 2 + 0) * 2 + 1] = 0.729;
  member_psi[(1 * 2 + 1) * 2 + 1] = 0.9;
  TabularSfPolicy member(3, 2, 2, {0.0, 1.0}, member_psi);
  const std::vector<Policy*> library = {&member};
  const std::vector<double> w = {0.3, 0.7};
  const std::vector<double> phi = {0.0, 0.0};
  for (const std::string target : {"own", "gpi"}) {
    TabularSfConfig config;
    config.lr = 0.5;
    config.target_action = target;
    TabularSfLearner learner(config, spec);
    learner.UseLibrary(library);
    learner.BeginTask(w);
    std::span<double> psi = learner.mutable_current_policy().mutable_psi_table();
    psi[(1 * 2 + 0) * 2 + 0] = 0.5;
    psi[(1 * 2 + 1) * 2 + 1] = 0.2;
    Rng rng(0);
    learner.Observe({State(0), 1, phi, State(1), false}, rng);
    const auto row = learner.current_policy().StateRow(0);
    SCOPED_TRACE(target);
    EXPECT_DOUBLE_EQ(row[2], target == "own" ? 0.225 : 0.0);
    EXPECT_DOUBLE_EQ(row[3], target == "own" ? 0.0 : 0.5 * 0.9 * 0.2);
  }
}

TEST(TabularSfLearner, GpiTargetWithAnEmptyLibraryIsTheOwnTarget) {
  // the first task of an outer loop: no library, so gpi = own
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  std::vector<double> rows[2];
  for (const std::string target : {"own", "gpi"}) {
    TabularSfConfig config;
    config.target_action = target;
    TabularSfLearner learner(config, spec);
    learner.UseLibrary({});
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    Rng rng(3);
    const std::vector<double> right = {0.0, 1.0}, none = {0.0, 0.0};
    learner.Observe({State(2), 1, right, State(2), true}, rng);
    learner.Observe({State(1), 1, none, State(2), false}, rng);
    learner.Observe({State(0), 1, none, State(1), false}, rng);
    const auto t = learner.current_policy().psi_table();
    rows[target == "gpi"].assign(t.begin(), t.end());
  }
  EXPECT_EQ(rows[0], rows[1]);
}

// update_library on the 3-state chain: the step 0 --right--> 1 (φ = 0) had
// its GPI action from library member 0, whose task is w_0 = (0, 1) and
// whose ψ_0(1, ·) is left (0, 0.729), right (0, 0.9). Its own target takes
// a' = right (0.9 > 0.729 under w_0): 0.9 · (0, 0.9) = (0, 0.81), so at
// α = 0.5 its ψ_0(0, right) goes from 0 to (0, 0.405), and it is reported
// changed. Without the option, or when this policy attained the choice
// (gpi_policy = -1), the member stays as it was.
TEST(TabularSfLearner, UpdatesTheLibraryMemberThatAttainedTheGpiChoice) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  const std::vector<double> phi = {0.0, 0.0};
  for (const bool update : {true, false}) {
    for (const int chosen : {0, -1}) {
      std::vector<double> member_psi(3 * 2 * 2, 0.0);
      member_psi[(1 * 2 + 0) * 2 + 1] = 0.729;
      member_psi[(1 * 2 + 1) * 2 + 1] = 0.9;
      TabularSfPolicy member(3, 2, 2, {0.0, 1.0}, member_psi);
      TabularSfConfig config;
      config.lr = 0.5;
      config.update_library = update;
      TabularSfLearner learner(config, spec);
      learner.UseLibrary(std::vector<Policy*>{&member});
      learner.BeginTask(std::vector<double>{0.3, 0.7});
      Rng rng(0);
      Transition t{State(0), 1, phi, State(1), false};
      t.gpi_policy = chosen;
      learner.Observe(t, rng);
      const auto row = member.StateRow(0);
      SCOPED_TRACE(::testing::Message() << update << " " << chosen);
      const bool changed = update && chosen == 0;
      EXPECT_DOUBLE_EQ(row[2], 0.0);
      EXPECT_DOUBLE_EQ(row[3], changed ? 0.405 : 0.0);
      EXPECT_EQ(learner.ChangedLibraryMembers(),
                changed ? std::vector<int>{0} : std::vector<int>{});
    }
  }
}

// warm_start = "gpi" on the 3-state chain with w = (0.3, 0.7), two members:
//   A: ψ_A(0, ·) = left (1, 0), right (0, 0)  → max q(0) = 0.3
//      ψ_A(1, ·) = left (0, 0), right (0, 0.5) → max q(1) = 0.35
//   B: ψ_B(0, ·) = left (0, 0), right (0, 0.2) → max q(0) = 0.14
//      ψ_B(1, ·) = left (2, 0), right (0, 0)   → max q(1) = 0.6
// and every ψ(2, ·) = 0 (a tie: the first member, A). So the new policy
// starts with A's rows at states 0 and 2 and B's at state 1; with "none"
// every entry is init = 0.25.
TEST(TabularSfLearner, WarmStartCopiesEachStatesRowsFromTheBestMember) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  std::vector<double> a(12, 0.0), b(12, 0.0);
  a[(0 * 2 + 0) * 2 + 0] = 1.0;
  a[(1 * 2 + 1) * 2 + 1] = 0.5;
  b[(0 * 2 + 1) * 2 + 1] = 0.2;
  b[(1 * 2 + 0) * 2 + 0] = 2.0;
  TabularSfPolicy member_a(3, 2, 2, {1.0, 0.0}, a);
  TabularSfPolicy member_b(3, 2, 2, {0.0, 1.0}, b);
  for (const std::string warm : {"gpi", "none"}) {
    TabularSfConfig config;
    config.init = 0.25;
    config.warm_start = warm;
    TabularSfLearner learner(config, spec);
    learner.UseLibrary(std::vector<Policy*>{&member_a, &member_b});
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    const auto t = learner.current_policy().psi_table();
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
  // an empty library (the first task): init everywhere
  TabularSfConfig config;
  config.init = 0.25;
  config.warm_start = "gpi";
  TabularSfLearner learner(config, spec);
  learner.UseLibrary({});
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  const auto t = learner.current_policy().psi_table();
  EXPECT_EQ(std::vector<double>(t.begin(), t.end()),
            std::vector<double>(12, 0.25));
}

}  // namespace
}  // namespace dsf
