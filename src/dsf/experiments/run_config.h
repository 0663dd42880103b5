// RunConfig: everything one run needs, one learner trained on one task w
// (DESIGN.md §9). A TOML file, `--set key=value` overrides and the resolved
// `config.toml` of a run directory are all this struct through its Fields().
//
//   env = "four_room"            # registry spec (`dsf envs`)
//   w = [0.6, 0.3, 0.1]          # the task, on the simplex
//   risk = "neutral"             # risk operator (`dsf risks`)
//   [learner]                    # LearnerConfig: kind + one section per kind
//   [train]                      # TrainTaskConfig: steps, epsilon, log_every
//   [eval]                       # episodes, eval_every
#ifndef DSF_EXPERIMENTS_RUN_CONFIG_H_
#define DSF_EXPERIMENTS_RUN_CONFIG_H_

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/core/fields.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"

namespace dsf {

// The evaluation protocol of a single run (DESIGN.md §8, one task).
struct EvalConfig {
  int episodes = 5;        // greedy (D)GPI episodes per evaluation (paper: 5)
  int64_t eval_every = 0;  // training steps between evaluations; 0 = at end only
  void Fields(FieldVisitor& v);
};

// γ = kEnvGamma keeps the environment's own discount.
inline constexpr double kEnvGamma = -1.0;

struct RunConfig {
  std::string name;              // run directory name; "" = derived (RunName)
  int64_t seed = 0;              // seeds every random stream of the run
  std::string out_dir = "runs";  // parent folder of the run directory
  std::string env;               // environment spec, e.g. "four_room"; required
  std::vector<double> w;         // task weights [D] on the simplex; required
  double gamma = kEnvGamma;      // discount; kEnvGamma = the environment's
  std::string risk = "neutral";  // risk operator spec, e.g. "cvar(0.25)"
  LearnerConfig learner;
  TrainTaskConfig train;
  EvalConfig eval;
  void Fields(FieldVisitor& v);
};

// Checks what needs no environment: required keys present, every field in
// its range, γ in [0, 1) unless it is kEnvGamma, a usable name and out_dir.
Status ValidateRunConfig(const RunConfig& config);

// Checks w against the environment: one weight per feature, on the simplex.
Status ValidateTask(const RunConfig& config, const EnvSpec& spec);

// Reads a config file, applies `--set` overrides in order and validates the
// result with ValidateRunConfig.
StatusOr<RunConfig> LoadRunConfig(const std::string& path,
                                  std::span<const std::string> overrides);

// `name` when given, else "<env>__<learner kind>__<risk>__seed<k>" with
// every part sanitized (SanitizeName).
std::string RunName(const RunConfig& config);

// Replaces each run of characters outside [A-Za-z0-9._-] by one '_' and
// trims '_' from both ends: "cvar(0.25)" → "cvar_0.25".
std::string SanitizeName(std::string_view text);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_CONFIG_H_
