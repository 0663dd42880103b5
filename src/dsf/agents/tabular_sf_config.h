// The tabular SF learner's config (agents/tabular_sf.h), without the
// learner: the registry (agents/learners.h) and the run config include it.
#ifndef DSF_AGENTS_TABULAR_SF_CONFIG_H_
#define DSF_AGENTS_TABULAR_SF_CONFIG_H_

#include <string>

#include "dsf/agents/tabular_replay.h"
#include "dsf/core/fields.h"

namespace dsf {

// Tabular SF (Barreto et al. 2017): ψ(s,a) ← ψ(s,a) + α_n [φ + γ(1−term)
// ψ(s', a') − ψ(s,a)], a' = argmax_b ψ(s', b)ᵀw.
struct TabularSfConfig {
  // α_n = lr · (1 + n)^(−lr_power), n = earlier updates of this (s, a).
  double lr = 0.3;        // base step size α (SFOLS reference uses 0.3)
  double lr_power = 0.0;  // 0: constant α; in (0.5, 1]: Robbins-Monro decay
  double init = 0.0;      // initial value of every ψ entry
  // a' of the TD target: "own" = argmax_b ψ(s', b)ᵀw of this policy;
  // "gpi" = the GPI action at s' over the library and this policy (the
  // SFOLS reference), bootstrapping from this policy's ψ(s', a').
  std::string target_action = "own";
  // Also update the library member that attained a step's GPI choice, with
  // the same transition under its own task (the SFOLS reference).
  bool update_library = false;
  // The new policy's ψ at BeginTask: "none" = `init` everywhere; "gpi" =
  // each state's rows ψ(s, ·) copied from the library member with the
  // highest max_b ψ_i(s, b)ᵀw, so the first greedy policy is the library's
  // GPI policy for w (the SFOLS reference copies one whole member, the
  // CCS vector best at w).
  std::string warm_start = "none";
  // Replayed updates from a buffer of past transitions (the SFOLS
  // reference: 5 per step, prioritized by max(|δᵀw|, 0.01)).
  TabularReplayConfig replay;
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_SF_CONFIG_H_
