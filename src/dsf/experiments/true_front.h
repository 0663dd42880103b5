// The true front of an outer-loop run, where it is known (docs/design.md
// §8): Deep Sea Treasure's ten-point front (DeepSeaTreasureFront), or, for
// any other tabular environment when the learner is `exact`, its exact CCS,
// found before the run by OLS over value-iteration optima (every value
// vector exact, so the loop ends with the whole CCS; on FourRoom about 100
// solves). The run's IGD and maximum utility loss are measured against it,
// and it is written to the run directory as true_front.json, which
// `dsf plot --kind front` draws and a resumed run reads back instead of
// solving again.
#ifndef DSF_EXPERIMENTS_TRUE_FRONT_H_
#define DSF_EXPERIMENTS_TRUE_FRONT_H_

#include <functional>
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
  std::string env;     // the environment's normalized spec
  double gamma = 0;    // the discount it was found for
};

// Most value-iteration solves the exact CCS may take; a tabular model whose
// OLS has not emptied its queue by then gets no true front (an error).
inline constexpr int kMaxExactCcsSolves = 500;

// Called after each value-iteration solve of an exact CCS with the solves
// so far and the vectors of the CCS so far.
using ExactCcsProgress = std::function<void(int solves, int vectors)>;

// The true front of the run `resolved` (its γ, learner kind, OLS
// tolerances) on `env`, or nullopt where none is known (environments
// without a model, learners other than `exact` outside Deep Sea Treasure).
// `previous`, when given, is a front this run found before (true_front.json
// on resume): an exact CCS found for the same environment and γ is
// returned as it is instead of being solved again.
// Errors: the exact CCS did not converge within kMaxExactCcsSolves solves,
// or a corner-weight / LP failure.
StatusOr<std::optional<TrueFront>> KnownTrueFront(
    const RunConfig& resolved, const Environment& env,
    const TrueFront* previous = nullptr,
    const ExactCcsProgress& on_solve = nullptr);

// true_front.json: {"source": "...", "env": "...", "gamma": γ,
// "vectors": [[...], ...]}.
std::string TrueFrontJson(const TrueFront& front);
// The front of a true_front.json text. Errors: not JSON of that form.
StatusOr<TrueFront> ParseTrueFrontJson(const std::string& text);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_TRUE_FRONT_H_
