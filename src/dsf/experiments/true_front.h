// The true front of an outer-loop run, where it is known (docs/design.md
// §8): Deep Sea Treasure's ten-point front (DeepSeaTreasureFront), or, for
// any other tabular environment when the learner is `exact`, its exact CCS,
// found before the run by OLS over value-iteration optima (every value
// vector exact, so the loop ends with the whole CCS). The run's IGD and
// maximum utility loss are measured against it, and it is written to the
// run directory as true_front.json for `dsf plot --kind front`.
#ifndef DSF_EXPERIMENTS_TRUE_FRONT_H_
#define DSF_EXPERIMENTS_TRUE_FRONT_H_

#include <optional>
#include <string>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/experiments/config/run_config.h"

namespace dsf {

struct TrueFront {
  std::vector<std::vector<double>> vectors;  // [points][D]
  std::string source;  // "deep_sea_treasure_front" | "exact_ccs"
};

// Most value-iteration solves the exact CCS may take; a tabular model whose
// OLS has not emptied its queue by then gets no true front (an error).
inline constexpr int kMaxExactCcsSolves = 500;

// The true front of the run `resolved` (its γ, learner kind, OLS
// tolerances) on `env`, or nullopt where none is known (environments
// without a model, learners other than `exact` outside Deep Sea Treasure).
// Errors: the exact CCS did not converge within kMaxExactCcsSolves solves,
// or a corner-weight / LP failure.
StatusOr<std::optional<TrueFront>> KnownTrueFront(const RunConfig& resolved,
                                                  const Environment& env);

// true_front.json: {"source": "...", "vectors": [[...], ...]}.
std::string TrueFrontJson(const TrueFront& front);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_TRUE_FRONT_H_
