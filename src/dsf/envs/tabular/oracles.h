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
// operator to max-norm change < tol. Returns [S*A*D].
std::vector<double> PolicyPsi(const TabularModel& model,
                              const TabularPolicy& policy, double gamma,
                              double tol = 1e-10);

// Q^π_w(s, a) = ψ^π(s, a)ᵀw. Returns [S*A].
std::vector<double> PolicyQ(const TabularModel& model,
                            const TabularPolicy& policy,
                            std::span<const double> w, double gamma,
                            double tol = 1e-10);

// The optimal deterministic policy for task w and its exact SFs.
struct OptimalSolution {
  std::vector<int> policy;  // [S] greedy action (lowest index among ties)
  std::vector<double> q;    // [S*A] Q*_w
  std::vector<double> psi;  // [S*A*D] ψ of `policy`
};

// Value iteration to max-norm change < tol, then ψ of the greedy policy.
// Sweeps are Gauss-Seidel in reverse state order; on deterministic models
// whose optimal paths end (FourRoom, DeepSeaTreasure) they reach the exact
// values in a few sweeps.
OptimalSolution SolveOptimal(const TabularModel& model,
                             std::span<const double> w, double gamma,
                             double tol = 1e-10);

// Σ_s μ(s) Σ_a π(a|s) ψ(s, a): the expected SF vector at the start.
// psi is [S*A*D]; returns [D].
std::vector<double> InitialPsi(const TabularModel& model,
                               const TabularPolicy& policy,
                               std::span<const double> psi);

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
