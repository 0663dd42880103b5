// RunConfig: everything one run needs (docs/design.md §9): one learner trained
// on one task w (algorithm = "single"), or an outer loop (OLS, WCPI) that
// chooses its tasks and builds a library (docs/design.md §7). A TOML file,
// `--set key=value` overrides and the resolved `config.toml` of a run
// directory are all this struct through its Fields().
//
//   env = "four_room"            # registry spec (`dsf envs`)
//   algorithm = "sfols"          # single | sfols | rdsfols | wcpi | dgpi_wcpi
//   w = [0.6, 0.3, 0.1]          # the task (algorithm = "single" only)
//   risk = "neutral"             # risk operator (`dsf risks`)
//   value_source = "auto"        # value vector of a new policy (outer loops)
//   [learner]                    # LearnerConfig: kind + one section per kind
//   [train]                      # TrainTaskConfig: steps, epsilon, log_every
//   [ols]                        # OlsConfig (sfols, rdsfols)
//   [wcpi]                       # WcpiConfig (wcpi, dgpi_wcpi)
//   [eval]                       # episodes, eval_every, test_tasks, test_seed
//   [threads]                    # intra_op, openblas (deep learners)
#ifndef DSF_EXPERIMENTS_CONFIG_RUN_CONFIG_H_
#define DSF_EXPERIMENTS_CONFIG_RUN_CONFIG_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/algorithms/ols.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/algorithms/wcpi.h"
#include "dsf/core/fields.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/nn/threads.h"

namespace dsf {

// The evaluation protocol (docs/design.md §8): of the one task of a single run,
// or of a fixed set of test tasks after every outer-loop iteration.
struct EvalConfig {
  int episodes = 5;        // greedy (D)GPI episodes per evaluation (paper: 5)
  int64_t eval_every = 0;  // single: training steps between evaluations;
                           // 0 = at the end only
  int test_tasks = 60;     // outer loops: Dirichlet(1) test weights (paper: 60)
  int64_t test_seed = 0;   // seed of the test weights alone, so that every
                           // algorithm of an experiment sees the same ones
  // outer loops: reference point of the hypervolume (morl/hypervolume), one
  // value per feature; empty = the lower corner of the OLS feature box
  std::vector<double> hv_reference;
  void Fields(FieldVisitor& v);
};

// The algorithm names (docs/design.md §7), "single" first.
inline constexpr const char* kAlgorithmSingle = "single";
std::vector<std::string> AlgorithmNames();
// True for sfols and rdsfols (the OLS loop), false for the WCPI ones.
bool IsOlsAlgorithm(std::string_view algorithm);
// The value source that value_source = "auto" stands for: "monte_carlo"
// for sfols and wcpi, "predicted" for rdsfols and dgpi_wcpi.
std::string ResolvedValueSource(const std::string& algorithm,
                                const std::string& value_source);

// The learner kind that learner.kind = "auto" stands for (docs/design.md §7):
// "sfdqn" for sfols and wcpi (SF + GPI), "dsfdqn" for rdsfols and dgpi_wcpi
// (DSF + DGPI); any other kind is returned unchanged. REQUIRES: with
// "auto", an outer-loop algorithm (ValidateRunConfig checks it).
std::string ResolvedLearnerKind(const std::string& algorithm,
                                const std::string& kind);

// γ = kEnvGamma keeps the environment's own discount.
inline constexpr double kEnvGamma = -1.0;

struct RunConfig {
  std::string name;              // run directory name; "" = derived (RunName)
  int64_t seed = 0;              // seeds every random stream of the run
  std::string out_dir = "runs";  // parent folder of the run directory
  std::string env;               // environment spec, e.g. "four_room"; required
  std::string algorithm = kAlgorithmSingle;  // see AlgorithmNames()
  std::vector<double> w;         // task weights [D]; required for "single" only
  double gamma = kEnvGamma;      // discount; kEnvGamma = the environment's
  std::string risk = "neutral";  // risk operator spec, e.g. "cvar(0.25)"
  // How a new policy's value vector is obtained in the outer loops:
  // "monte_carlo" | "monte_carlo_best" | "predicted" | "auto"
  // (ResolvedValueSource).
  std::string value_source = "auto";
  // What the learner may allocate (EstimateLearnerFootprint), checked
  // before it is made; `dsf config` checks it without allocating.
  double memory_limit_gib = 8.0;
  LearnerConfig learner;
  TrainTaskConfig train;
  OlsConfig ols;
  WcpiConfig wcpi;
  EvalConfig eval;
  // libtorch's intra-op pool and OpenBLAS's pool (nn/threads.h): keep one
  // of them at 1, or they multiply and oversubscribe the cores.
  TorchThreadsConfig threads;
  void Fields(FieldVisitor& v);
};

// Checks what needs no environment: required keys present, every field in
// its range, γ in [0, 1) unless it is kEnvGamma, a usable name and out_dir;
// w given exactly for "single"; risk "neutral" for sfols and wcpi (SF
// values have no distribution to take a risk of).
Status ValidateRunConfig(const RunConfig& config);

// Checks w against the environment (algorithm "single"): one weight per
// feature, on the simplex; and eval.hv_reference, when given: one finite
// value per feature.
Status ValidateTask(const RunConfig& config, const EnvSpec& spec);

// Reads a config file, applies `--set` overrides in order and validates the
// result with ValidateRunConfig.
StatusOr<RunConfig> LoadRunConfig(const std::string& path,
                                  std::span<const std::string> overrides);

// `name` when given, else "<env>__<learner kind>__<risk>__seed<k>" for
// "single" and "<env>__<algorithm>__<learner kind>_<risk>__seed<k>" for the
// outer loops, every part sanitized (SanitizeName).
std::string RunName(const RunConfig& config);

// Replaces each run of characters outside [A-Za-z0-9._-] by one '_' and
// trims '_' from both ends: "cvar(0.25)" → "cvar_0.25".
std::string SanitizeName(std::string_view text);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_CONFIG_RUN_CONFIG_H_
