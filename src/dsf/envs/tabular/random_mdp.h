// Random finite MDPs from a seed, with stochastic transitions and stochastic
// features (docs/design.md §4.1), for learner tests against the exact oracles.
//
// Construction, all draws from Rng(seed) in the order (s, a):
//   - successors: `branches` distinct next states drawn uniformly without
//     replacement, with probabilities from Dirichlet(1, ..., 1);
//   - features: each successor s' has `variants` feature vectors, each entry
//     i.i.d. U[0, 1), chosen with equal probability, so φ is random given
//     (s, a, s');
//   - termination: every step ends the episode with probability `terminal`,
//     independently of s, a, s' and φ (each (s', variant) outcome is split
//     into a non-terminal and a terminal copy with the same φ), so Monte
//     Carlo episodes end after 1/terminal steps on average;
//   - start: uniform over all states, so learners see every state.
// Outcomes of (s, a) are ordered successor-major, then variant, then
// (non-terminal, terminal). Observation: one-hot of the state (obs_dim = S).
// γ = 0.9, 100-step limit.
#ifndef DSF_ENVS_TABULAR_RANDOM_MDP_H_
#define DSF_ENVS_TABULAR_RANDOM_MDP_H_

#include <memory>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

inline constexpr int kRandomMdpMaxSteps = 100;
inline constexpr double kRandomMdpGamma = 0.9;
// Most outcomes an explicit random MDP may have (~2 GB of model at D = 3).
inline constexpr double kMaxRandomMdpOutcomes = 1 << 26;

struct RandomMdpConfig {
  int states = 20;         // S, >= 2
  int actions = 3;         // A, >= 1
  int features = 2;        // D, >= 1
  int branches = 3;        // distinct next states per (s, a), 1 ..= S
  int variants = 2;        // feature vectors per (s, a, s'), >= 1
  double terminal = 0.05;  // per-step termination probability, in [0, 1)
  int seed = 0;            // the generator's seed (same seed, same MDP)

  // OK when every field is in its range; otherwise names the field, its
  // value and the allowed range.
  Status Validate() const;
};

// REQUIRES: config.Validate() is OK.
std::shared_ptr<const TabularModel> MakeRandomMdpModel(
    const RandomMdpConfig& config);

// The environment; `name` becomes Spec().name. Fails on an invalid config.
StatusOr<std::unique_ptr<Environment>> MakeRandomMdp(
    const RandomMdpConfig& config, std::string name = "random_mdp");

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_RANDOM_MDP_H_
