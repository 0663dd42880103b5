// Exact oracles on a TabularModel (docs/design.md §4.1): ψ^π and Q^π by dynamic
// programming, the optimal policy for any w by value iteration, and Monte
// Carlo samples of the discounted feature sum for the return distribution.
//
// All oracles compute infinite-horizon discounted quantities: an episode's
// step limit is a truncation that learners bootstrap through, so the
// quantity a learner estimates is the untruncated one.
#ifndef DSF_ENVS_TABULAR_ORACLES_H_
#define DSF_ENVS_TABULAR_ORACLES_H_

#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

// A stochastic tabular policy: probs[s*A + a] = π(a | s).
struct TabularPolicy {
  std::vector<double> probs;  // [S*A]

  // π(s) = actions[s] with probability 1.
  static TabularPolicy Deterministic(std::span<const int> actions,
                                     int num_actions);
  // Uniform over actions in every state.
  static TabularPolicy Uniform(int num_states, int num_actions);
};

// ψ^π(s, a) = E[Σ_t γ^t φ_t | s, a, π], solved by iterating the Bellman
// operator to max-norm change < tol, one component of the policy's own
// graph (the outcomes of actions with π(a|s) > 0) at a time (SolveOrder;
// a deterministic policy's components are mostly single states, each
// solved by one backup). Returns [S*A*D].
std::vector<double> PolicyPsi(const TabularModel& model,
                              const TabularPolicy& policy, double gamma,
                              double tol = 1e-10);

// Q^π_w(s, a) = ψ^π(s, a)ᵀw. Returns [S*A].
std::vector<double> PolicyQ(const TabularModel& model,
                            const TabularPolicy& policy,
                            std::span<const double> w, double gamma,
                            double tol = 1e-10);

// The order in which the solvers visit states: the strongly connected
// components of a transition graph (an edge s → next[o] for each
// non-terminal outcome o of s), each listed after every component it
// leads to, its states in decreasing index. Sweeping one component at a
// time until it converges, from successors that have already converged,
// gives the values of sweeping every state each time (bit for bit where
// the graph is one component, as a random MDP's model is, and where the
// values converge exactly, as on FourRoom and DeepSeaTreasure; within the
// tolerance otherwise) at the cost of a few sweeps of each component:
// FourRoom's 598,016 states fall into 8,192 components of at most 151
// states (a collected set's cells, and its goal cell), and its value
// iteration backs each state up 9-10 times instead of in 25-32 sweeps of
// every state (2-4 times faster: the first sweep of a component, whose
// states lie scattered in memory, costs most).
struct SolveOrder {
  std::vector<int> states;  // [S] grouped by component
  std::vector<int> begin;   // [components + 1] offsets into `states`
};

// The order of the model's graph over every action (SolveOptimal's).
// Computing it costs about two sweeps; repeated solves on one model (the
// exact learner, an exact CCS) compute it once.
SolveOrder ModelSolveOrder(const TabularModel& model);

// The optimal deterministic policy for task w and its exact SFs.
struct OptimalSolution {
  std::vector<int> policy;  // [S] greedy action (lowest index among ties)
  std::vector<double> q;    // [S*A] Q*_w
  std::vector<double> psi;  // [S*A*D] ψ of `policy`
};

// Value iteration to max-norm change < tol, then ψ of the greedy policy.
// Sweeps are Gauss-Seidel, one component of `order` (ModelSolveOrder of
// `model`; computed here when null) at a time; on deterministic models
// whose optimal paths end (FourRoom, DeepSeaTreasure) they reach the exact
// values in a few sweeps of each component.
OptimalSolution SolveOptimal(const TabularModel& model,
                             std::span<const double> w, double gamma,
                             double tol = 1e-10,
                             const SolveOrder* order = nullptr);

// Σ_s μ(s) Σ_a π(a|s) ψ(s, a): the expected SF vector at the start.
// psi is [S*A*D]; returns [D].
std::vector<double> InitialPsi(const TabularModel& model,
                               const TabularPolicy& policy,
                               std::span<const double> psi);

// InitialPsi of SolveOptimal's policy and ψ for w, without their tables:
// value iteration as SolveOptimal, then the greedy policy's ψ on the states
// it reaches from the start only (on FourRoom, one path). The same vector
// as InitialPsi(SolveOptimal(...)) where the values converge exactly (as on
// deterministic models whose optimal paths end), else within the tolerance.
// What an exact CCS (OLS over optimal value vectors) needs of each solve.
std::vector<double> OptimalInitialPsi(const TabularModel& model,
                                      std::span<const double> w, double gamma,
                                      double tol = 1e-10,
                                      const SolveOrder* order = nullptr);

// Greedy action per state for task w from any ψ table [S*A*D] (lowest index
// among ties within 1e-12, relative to the best value where it exceeds 1).
std::vector<int> GreedyPolicy(const TabularModel& model,
                              std::span<const double> psi,
                              std::span<const double> w);

// Monte Carlo samples of the discounted feature sum Σ_t γ^t φ_t starting
// from (s, a) and following π, each episode cut at `horizon` steps (choose
// horizon so γ^horizon is negligible). Returns [episodes*D].
std::vector<double> MonteCarloReturns(const TabularModel& model,
                                      const TabularPolicy& policy, int s, int a,
                                      double gamma, int episodes, int horizon,
                                      Rng& rng);

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_ORACLES_H_
