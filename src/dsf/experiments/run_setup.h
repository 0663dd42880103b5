// What a run is made of, made from its config: the environment, the risk
// operator and the learner (Components), and the run directory with its
// lock. Shared by the single run (run.cc) and the outer loops
// (outer_run.cc); internal to experiments/.
#ifndef DSF_EXPERIMENTS_RUN_SETUP_H_
#define DSF_EXPERIMENTS_RUN_SETUP_H_

#include <memory>
#include <string>

#include "dsf/agents/learner.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/run_lock.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {


// The environment of config.env, under config.gamma unless that is
// kEnvGamma. Errors name the env spec.
StatusOr<std::unique_ptr<Environment>> MakeEnv(const RunConfig& config);

// The parts of one run, made and checked from its config. Outer loops
// always get eval_env (evaluation episodes never share the training
// environment).
struct Components {
  RunConfig resolved;
  std::unique_ptr<Environment> env;  // training episodes
  // Periodic evaluations during training need their own environment, so as
  // not to break into a training episode; after training, env serves.
  std::unique_ptr<Environment> eval_env;
  std::unique_ptr<RiskOperator> risk;
  std::unique_ptr<Learner> learner;
};

// Validates the config and makes its parts; the resolved config has γ and
// (outer loops) value_source filled in. Without make_learner the learner is
// validated (ValidateLearner, its footprint against memory_limit_gib) but
// not made, so nothing large is allocated (`dsf config`, sweep plans).
StatusOr<Components> MakeComponents(const RunConfig& config,
                                    bool make_learner = true);

// Creates the run directory and takes its lock (run_lock.h; held until the
// returned lock is destroyed); without overwrite, refuses one that already
// holds a run (metrics.csv). Removes the outputs of an earlier run,
// checkpoint/ included.
StatusOr<RunLock> PrepareRunDir(const std::string& dir, bool overwrite);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_SETUP_H_
