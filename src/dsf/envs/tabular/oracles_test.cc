#include "dsf/envs/tabular/oracles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/random_mdp.h"

namespace dsf {
namespace {

// s0 --a0--> s1 with φ = (1, 0); s0 --a1--> end with φ = (0, 3);
// s1 --any--> end with φ = (0, 2). Start at s0 with prob 1.
TabularModel Chain() {
  TabularModel m;
  m.num_states = 2;
  m.num_actions = 2;
  m.feature_dim = 2;
  m.initial = {1.0, 0.0};
  m.begin = {0, 1, 2, 3, 4};
  m.prob = {1.0, 1.0, 1.0, 1.0};
  m.next = {1, 0, 1, 1};
  m.terminal = {0, 1, 1, 1};
  m.phi = {1.0, 0.0, 0.0, 3.0, 0.0, 2.0, 0.0, 2.0};
  return m;
}

TEST(PolicyPsi, MatchesTheHandSolvedChain) {
  // π = a0 everywhere: ψ(s0, a0) = (1, 0) + 0.9·(0, 2) = (1, 1.8);
  // ψ(s0, a1) = (0, 3); ψ(s1, ·) = (0, 2)
  const TabularModel m = Chain();
  const std::vector<int> actions = {0, 0};
  const auto psi = PolicyPsi(m, TabularPolicy::Deterministic(actions, 2), 0.9);
  const std::vector<double> expected = {1.0, 1.8, 0.0, 3.0, 0.0, 2.0, 0.0, 2.0};
  ASSERT_EQ(psi.size(), expected.size());
  for (size_t i = 0; i < psi.size(); ++i)
    EXPECT_NEAR(psi[i], expected[i], 1e-12);
}

TEST(PolicyPsi, SolvesAStochasticSelfLoop) {
  // one state, stay with prob 0.5 (φ = 1) or end (φ = 1): ψ = 1 + 0.9·0.5·ψ,
  // ψ = 1/0.55 = 1.8181...
  TabularModel m;
  m.num_states = 1;
  m.num_actions = 1;
  m.feature_dim = 1;
  m.initial = {1.0};
  m.begin = {0, 2};
  m.prob = {0.5, 0.5};
  m.next = {0, 0};
  m.terminal = {0, 1};
  m.phi = {1.0, 1.0};
  const auto psi = PolicyPsi(m, TabularPolicy::Uniform(1, 1), 0.9);
  EXPECT_NEAR(psi[0], 1.0 / 0.55, 1e-9);
}

TEST(PolicyPsi, SatisfiesTheBellmanEquationOnARandomMdp) {
  const auto m = MakeRandomMdpModel(RandomMdpConfig());
  const TabularPolicy pi =
      TabularPolicy::Uniform(m->num_states, m->num_actions);
  const auto psi = PolicyPsi(*m, pi, 0.9);
  const int A = m->num_actions, D = m->feature_dim;
  for (int s = 0; s < m->num_states; ++s) {
    for (int a = 0; a < A; ++a) {
      for (int d = 0; d < D; ++d) {
        double target = 0.0;
        for (int o = m->Begin(s, a); o < m->End(s, a); ++o) {
          double next = 0.0;
          for (int b = 0; b < A; ++b) {
            next += psi[(m->next[o] * A + b) * D + d] / A;
          }
          target += m->prob[o] *
                    (m->phi[o * D + d] + (m->terminal[o] ? 0.0 : 0.9 * next));
        }
        EXPECT_NEAR(psi[(s * A + a) * D + d], target, 1e-9);
      }
    }
  }
}

TEST(PolicyQ, IsPsiDottedWithW) {
  // chain with π = a0, w = (2, 1): Q(s0, a0) = 2 + 1.8, Q(s0, a1) = 3
  const TabularModel m = Chain();
  const std::vector<int> actions = {0, 0};
  const std::vector<double> w = {2.0, 1.0};
  const auto q = PolicyQ(m, TabularPolicy::Deterministic(actions, 2), w, 0.9);
  EXPECT_NEAR(q[0], 3.8, 1e-12);
  EXPECT_NEAR(q[1], 3.0, 1e-12);
  EXPECT_NEAR(q[2], 2.0, 1e-12);
}

TEST(SolveOptimal, PicksTheBetterBranchForEachTask) {
  // w = (1, 0): a0 gives 1, a1 gives 0 → a0. w = (0, 1): a0 gives 1.8,
  // a1 gives 3 → a1.
  const TabularModel m = Chain();
  const std::vector<double> w1 = {1.0, 0.0};
  const auto s1 = SolveOptimal(m, w1, 0.9);
  EXPECT_EQ(s1.policy[0], 0);
  EXPECT_NEAR(s1.q[0], 1.0, 1e-12);
  EXPECT_NEAR(s1.q[1], 0.0, 1e-12);
  const std::vector<double> w2 = {0.0, 1.0};
  const auto s2 = SolveOptimal(m, w2, 0.9);
  EXPECT_EQ(s2.policy[0], 1);
  EXPECT_NEAR(s2.q[0], 1.8, 1e-12);
  EXPECT_NEAR(s2.q[1], 3.0, 1e-12);
  // s1's actions tie: the lowest index
  EXPECT_EQ(s2.policy[1], 0);
  EXPECT_NEAR(s2.psi[1 * 2 + 1], 3.0, 1e-12);
}

TEST(SolveOptimal, DominatesTheUniformPolicyOnARandomMdp) {
  const auto m = MakeRandomMdpModel(RandomMdpConfig());
  const std::vector<double> w = {0.3, 0.7};
  const auto sol = SolveOptimal(*m, w, 0.9);
  const auto q_uniform = PolicyQ(
      *m, TabularPolicy::Uniform(m->num_states, m->num_actions), w, 0.9);
  const int A = m->num_actions;
  for (int s = 0; s < m->num_states; ++s) {
    // Bellman optimality: Q*(s, a) = Σ_o p (r + γ max_b Q*(s', b))
    for (int a = 0; a < A; ++a) {
      EXPECT_GE(sol.q[s * A + a], q_uniform[s * A + a] - 1e-9);
      double target = 0.0;
      for (int o = m->Begin(s, a); o < m->End(s, a); ++o) {
        const int n = m->next[o];
        double best = sol.q[n * A];
        for (int b = 1; b < A; ++b) best = std::max(best, sol.q[n * A + b]);
        const double r = m->phi[o * 2] * w[0] + m->phi[o * 2 + 1] * w[1];
        target += m->prob[o] * (r + (m->terminal[o] ? 0.0 : 0.9 * best));
      }
      EXPECT_NEAR(sol.q[s * A + a], target, 1e-9);
      // ψ of the greedy policy reproduces Q*
      const double* psi = &sol.psi[(s * A + a) * 2];
      EXPECT_NEAR(psi[0] * w[0] + psi[1] * w[1], sol.q[s * A + a], 1e-8);
    }
  }
}

TEST(ModelSolveOrder, ListsEachComponentAfterTheComponentsItLeadsTo) {
  // the chain: s0 --a0--> s1, every other outcome terminal: {s1}, {s0}
  const SolveOrder chain = ModelSolveOrder(Chain());
  EXPECT_EQ(chain.states, (std::vector<int>{1, 0}));
  EXPECT_EQ(chain.begin, (std::vector<int>{0, 1, 2}));
  // s0 → s1 ⇄ s2 → end: the cycle {s2, s1} (decreasing index), then {s0}
  TabularModel m;
  m.num_states = 3;
  m.num_actions = 1;
  m.feature_dim = 1;
  m.initial = {1.0, 0.0, 0.0};
  m.begin = {0, 1, 2, 4};
  m.prob = {1.0, 1.0, 0.5, 0.5};
  m.next = {1, 2, 1, 2};
  m.terminal = {0, 0, 0, 1};
  m.phi = {0.0, 0.0, 0.0, 1.0};
  ASSERT_TRUE(m.Validate().ok());
  const SolveOrder cycle = ModelSolveOrder(m);
  EXPECT_EQ(cycle.states, (std::vector<int>{2, 1, 0}));
  EXPECT_EQ(cycle.begin, (std::vector<int>{0, 2, 3}));
  // v(s2) = 0.5 (1 + 0.9 v(s1)), v(s1) = 0.9 v(s2): v(s2) = 0.5 / (1 −
  // 0.405) = 0.840336..., v(s0) = 0.81 v(s2) = 0.680672...
  const std::vector<double> w = {1.0};
  const OptimalSolution sol = SolveOptimal(m, w, 0.9);
  EXPECT_NEAR(sol.q[2], 0.5 / 0.595, 1e-9);
  EXPECT_NEAR(sol.q[0], 0.81 * 0.5 / 0.595, 1e-9);
}

// Value iteration as Gauss-Seidel sweeps of every state in reverse order
// until the max-norm change is below 1e-10: the plain form of
// SolveOptimal's value iteration, whose V* gives Q* by one backup.
std::vector<double> FullSweepQ(const TabularModel& m,
                               const std::vector<double>& w, double gamma) {
  const int S = m.num_states, A = m.num_actions, D = m.feature_dim;
  const auto q = [&](const std::vector<double>& v, int s, int a) {
    double out = 0.0;
    for (int o = m.Begin(s, a); o < m.End(s, a); ++o) {
      double r = 0.0;
      for (int d = 0; d < D; ++d) r += m.phi[o * D + d] * w[d];
      out += m.prob[o] * (r + (m.terminal[o] ? 0.0 : gamma) * v[m.next[o]]);
    }
    return out;
  };
  std::vector<double> v(S, 0.0);
  double change = std::numeric_limits<double>::infinity();
  while (change >= 1e-10) {
    change = 0.0;
    for (int s = S - 1; s >= 0; --s) {
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) best = std::max(best, q(v, s, a));
      change = std::max(change, std::abs(best - v[s]));
      v[s] = best;
    }
  }
  std::vector<double> out(static_cast<size_t>(S) * A);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) out[s * A + a] = q(v, s, a);
  }
  return out;
}

TEST(SolveOptimal, ComponentSweepsGiveTheValuesOfFullSweeps) {
  // bit for bit on a random MDP (one component: every state reaches every
  // other) and on Deep Sea Treasure (values that converge exactly); within
  // the tolerance on a deterministic random MDP of several components
  RandomMdpConfig several;
  several.branches = 1;
  several.terminal = 0.3;
  several.seed = 5;
  const auto random = MakeRandomMdpModel(RandomMdpConfig());
  const auto dst = MakeDeepSeaTreasureModel();
  const auto split = MakeRandomMdpModel(several);
  ASSERT_EQ(ModelSolveOrder(*random).begin.size(), 2u);
  ASSERT_GT(ModelSolveOrder(*split).begin.size(), 2u);
  for (const std::vector<double>& w :
       std::vector<std::vector<double>>{{0.3, 0.7}, {1.0, 0.0}, {0.9, 0.1}}) {
    EXPECT_EQ(SolveOptimal(*random, w, 0.9).q, FullSweepQ(*random, w, 0.9));
    EXPECT_EQ(SolveOptimal(*dst, w, 0.99).q, FullSweepQ(*dst, w, 0.99));
    const std::vector<double> q = SolveOptimal(*split, w, 0.9).q;
    const std::vector<double> want = FullSweepQ(*split, w, 0.9);
    for (size_t i = 0; i < q.size(); ++i) EXPECT_NEAR(q[i], want[i], 1e-9);
    // a given order is the one it would compute
    const SolveOrder order = ModelSolveOrder(*split);
    EXPECT_EQ(SolveOptimal(*split, w, 0.9, 1e-10, &order).q, q);
  }
}

TEST(OptimalInitialPsi, IsInitialPsiOfTheOptimalSolution) {
  // exactly on Deep Sea Treasure, within the tolerance on a random MDP
  const auto dst = MakeDeepSeaTreasureModel();
  const auto random = MakeRandomMdpModel(RandomMdpConfig());
  for (const std::vector<double>& w :
       std::vector<std::vector<double>>{{0.3, 0.7}, {1.0, 0.0}, {0.9, 0.1}}) {
    for (const auto& [m, gamma] :
         {std::pair{dst.get(), 0.99}, std::pair{random.get(), 0.9}}) {
      const OptimalSolution sol = SolveOptimal(*m, w, gamma);
      const std::vector<double> want = InitialPsi(
          *m, TabularPolicy::Deterministic(sol.policy, m->num_actions),
          sol.psi);
      const std::vector<double> got = OptimalInitialPsi(*m, w, gamma);
      ASSERT_EQ(got.size(), want.size());
      for (size_t d = 0; d < got.size(); ++d) {
        if (m == dst.get()) {
          EXPECT_EQ(got[d], want[d]) << w[0];
        } else {
          EXPECT_NEAR(got[d], want[d], 1e-9) << w[0];
        }
      }
    }
  }
}

TEST(InitialPsi, WeightsByStartDistributionAndPolicy) {
  // start (0.25, 0.75), π(s0) = (0.5, 0.5): 0.25·0.5·((1,1.8) + (0,3)) +
  // 0.75·(0, 2) = (0.125, 2.1)
  TabularModel m = Chain();
  m.initial = {0.25, 0.75};
  const std::vector<double> psi = {1.0, 1.8, 0.0, 3.0, 0.0, 2.0, 0.0, 2.0};
  const auto v = InitialPsi(m, TabularPolicy::Uniform(2, 2), psi);
  EXPECT_NEAR(v[0], 0.125, 1e-12);
  EXPECT_NEAR(v[1], 2.1, 1e-12);
}

TEST(GreedyPolicy, TakesTheLowestIndexAmongTies) {
  // s0: q = (1·1 + 1.8·1, 0 + 3) = (2.8, 3) → 1; s1: (2, 2) → 0
  const TabularModel m = Chain();
  const std::vector<double> psi = {1.0, 1.8, 0.0, 3.0, 0.0, 2.0, 0.0, 2.0};
  const std::vector<double> w = {1.0, 1.0};
  EXPECT_EQ(GreedyPolicy(m, psi, w), (std::vector<int>{1, 0}));
}

TEST(MonteCarloReturns, IsExactOnADeterministicChain) {
  // every episode from (s0, a0) under a0: (1, 0.9·2)
  const TabularModel m = Chain();
  const std::vector<int> actions = {0, 0};
  Rng rng(6);
  const auto r = MonteCarloReturns(m, TabularPolicy::Deterministic(actions, 2),
                                   0, 0, 0.9, 3, 10, rng);
  ASSERT_EQ(r.size(), 6u);
  for (int e = 0; e < 3; ++e) {
    EXPECT_NEAR(r[e * 2], 1.0, 1e-12);
    EXPECT_NEAR(r[e * 2 + 1], 1.8, 1e-12);
  }
}

TEST(MonteCarloReturns, AgreesWithPolicyPsiOnARandomMdp) {
  // uniform policy on the default random MDP; horizon 250: 0.9^250 ≈ 4e-12.
  // The sample mean of each feature must be within 4 standard errors of ψ.
  const auto m = MakeRandomMdpModel(RandomMdpConfig());
  const TabularPolicy pi =
      TabularPolicy::Uniform(m->num_states, m->num_actions);
  const auto psi = PolicyPsi(*m, pi, 0.9);
  const int episodes = 20000;
  Rng rng(11);
  for (const auto& [s, a] : {std::pair{0, 0}, std::pair{13, 2}}) {
    const auto r = MonteCarloReturns(*m, pi, s, a, 0.9, episodes, 250, rng);
    for (int d = 0; d < 2; ++d) {
      double mean = 0.0, sq = 0.0;
      for (int e = 0; e < episodes; ++e) mean += r[e * 2 + d];
      mean /= episodes;
      for (int e = 0; e < episodes; ++e) {
        sq += (r[e * 2 + d] - mean) * (r[e * 2 + d] - mean);
      }
      const double se = std::sqrt(sq / (episodes - 1) / episodes);
      const double exact = psi[(s * 3 + a) * 2 + d];
      EXPECT_NEAR(mean, exact, 4.0 * se)
          << "s=" << s << " a=" << a << " d=" << d << " se=" << se;
      EXPECT_LT(se, 0.02);
    }
  }
}

}  // namespace
}  // namespace dsf
