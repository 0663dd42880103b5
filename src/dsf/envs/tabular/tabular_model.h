// TabularModel: the explicit finite MDP behind a tabular environment.
//
// Every tabular environment is built from one of these, so the environment
// that learners interact with and the oracles that compute exact answers use
// the same transitions by construction.
#ifndef DSF_ENVS_TABULAR_TABULAR_MODEL_H_
#define DSF_ENVS_TABULAR_TABULAR_MODEL_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

// Outcomes of (s, a) are the index range [begin[s*A + a], begin[s*A + a + 1]).
// Each outcome o has a probability, a next state, a terminal flag and its own
// feature vector φ_o, so features may be stochastic given (s, a, s').
struct TabularModel {
  int num_states = 0;             // S
  int num_actions = 0;            // A
  int feature_dim = 0;            // D
  std::vector<double> initial;    // [S] start-state distribution
  std::vector<int> begin;         // [S*A + 1] outcome ranges
  std::vector<double> prob;       // [O] outcome probabilities
  std::vector<int> next;          // [O] next state; for a terminal outcome
                                  // the state whose observation ends the
                                  // episode (never bootstrapped from)
  std::vector<uint8_t> terminal;  // [O] 1 if the outcome ends the episode
  std::vector<double> phi;        // [O*D] features of each outcome

  int NumOutcomes() const { return static_cast<int>(prob.size()); }
  int Begin(int s, int a) const { return begin[s * num_actions + a]; }
  int End(int s, int a) const { return begin[s * num_actions + a + 1]; }
  std::span<const double> Phi(int o) const {
    return std::span<const double>(phi).subspan(o * feature_dim, feature_dim);
  }

  // OK when sizes agree, every (s, a) has at least one outcome,
  // probabilities are non-negative and sum to 1 (within 1e-9) per (s, a) and
  // over `initial`, features are finite and next states are in range.
  Status Validate() const;
};

// Draws one outcome index of (s, a) with probability prob[o]. Draws no random
// number when (s, a) has a single outcome (deterministic models stay cheap).
int SampleOutcome(const TabularModel& model, int s, int a, Rng& rng);

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_TABULAR_MODEL_H_
