// The tabular DSF learner's config (agents/tabular_dsf.h), without the
// learner: the registry (agents/learners.h) and the run config include it.
#ifndef DSF_AGENTS_TABULAR_DSF_CONFIG_H_
#define DSF_AGENTS_TABULAR_DSF_CONFIG_H_

#include <string>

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
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_DSF_CONFIG_H_
