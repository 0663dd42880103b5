// Chain: a deterministic corridor of S states with an exit at each end
// (docs/design.md §4.1), small enough that ψ, Q* and the convex coverage
// set are computed by hand; the known answer of tabular learner tests.
//
// States 0 .. S−1 in a row, S = `states` >= 2; every episode starts at the
// left end, state 0. Actions: 0 left, 1 right. Left from state 0 leaves the
// chain at its left end and right from state S−1 leaves it at its right
// end; either exit terminates, and its final observation shows the end state
// it left from (0 or S−1). Every other move goes to the neighbouring state.
//
// Features (d = 2): φ = (1, 0) on the left exit, (0, 1) on the right exit,
// (0, 0) on every other step. γ = 0.9; the step limit is 10·S (30 for the
// default S = 3), so the right exit (S steps from the start) is always
// reachable and only a policy that never exits is truncated.
//
// Exact answers for w = (w0, w1) >= 0 (the oracles reproduce them): the
// best exits from state s are the left one after s + 1 steps and the right
// one after S − s steps, so
//   V*(s) = max(γ^s·w0, γ^(S−1−s)·w1),
// and from the start the two deterministic policies "always left" and
// "always right" have ψ = (1, 0) and (0, γ^(S−1)): the convex coverage set
// of the start, with its corner at w0 / w1 = γ^(S−1). With S = 3:
// ψ(0, ·) of "always right" is (1, 0) for left and (0, 0.81) for right;
// V*(0) = 0.567 for w = (0.3, 0.7) (go right), 0.7 for w = (0.7, 0.3) (go
// left).
//
// Observation: the one-hot of the state (obs_dim = S).
#ifndef DSF_ENVS_TABULAR_CHAIN_H_
#define DSF_ENVS_TABULAR_CHAIN_H_

#include <memory>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

inline constexpr int kChainStepsPerState = 10;  // the step limit is 10·S
inline constexpr double kChainGamma = 0.9;
// Most states a chain may have (its one-hot observation is S floats).
inline constexpr int kChainMaxStates = 100000;

enum ChainAction { kChainLeft = 0, kChainRight = 1 };

struct ChainConfig {
  int states = 3;  // S, in [2, kChainMaxStates]

  // OK when states is in its range; otherwise names it, its value and the
  // allowed range.
  Status Validate() const;
};

// The exact model (S states, 2 actions, 2 features, start state 0).
// REQUIRES: config.Validate() is OK.
std::shared_ptr<const TabularModel> MakeChainModel(const ChainConfig& config);

// The environment; `name` becomes Spec().name. Fails on an invalid config.
StatusOr<std::unique_ptr<Environment>> MakeChain(const ChainConfig& config,
                                                 std::string name = "chain");

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_CHAIN_H_
