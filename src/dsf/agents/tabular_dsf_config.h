// The tabular DSF learner's config (agents/tabular_dsf.h), without the
// learner: the registry (agents/learners.h) and the run config include it.
#ifndef DSF_AGENTS_TABULAR_DSF_CONFIG_H_
#define DSF_AGENTS_TABULAR_DSF_CONFIG_H_

#include <string>

#include "dsf/agents/tabular_replay.h"
#include "dsf/core/fields.h"

namespace dsf {

// Tabular DSF: per (s, a) N quantiles × D features, trained by quantile
// regression on the distributional Bellman target φ + γ D(s', a').
struct TabularDsfConfig {
  int num_quantiles = 32;         // N (= M, target quantiles)
  double lr = 0.3;                // base step size α
  double lr_power = 0.0;          // α_n = lr · (1 + n)^(−lr_power)
  double kappa = 0.0;             // Huber threshold κ; 0 = exact quantile loss
  std::string loss = "marginal";  // "marginal" | "projected" | "both"
  double init = 0.0;              // initial value of every quantile
  // a' of the target: "own" = argmax_b φ[D(s', b)ᵀw] of this policy;
  // "gpi" = the DGPI action at s' over the library and this policy,
  // bootstrapping from this policy's D(s', a').
  std::string target_action = "own";
  // Also update the library member that attained a step's DGPI choice,
  // with the same transition under its own task (as tabular_sf's).
  bool update_library = false;
  // The new policy's quantiles at BeginTask: "none" = `init` everywhere;
  // "gpi" = each state's blocks D(s, ·) copied from the library member
  // with the highest max_b φ[D_i(s, b)ᵀw] (as tabular_sf's).
  std::string warm_start = "none";
  // Replayed updates from a buffer of past transitions, prioritized by
  // max(|δᵀw|, floor) with δ the mean TD error (as tabular_sf's).
  TabularReplayConfig replay;
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_DSF_CONFIG_H_
