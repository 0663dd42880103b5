// The outer loops (docs/design.md §7-9): SFOLS / RDSFOLS (OLS, Algorithm 2) and
// WCPI / DGPI-WCPI (Algorithm 5) over one learner, with the evaluation
// protocol and the bias report after every iteration.
//
// Iteration k (1-based) reads top to bottom (RunIteration):
//   w = loop.NextWeight()                 (stop on none)
//   TrainTask for w with (D)GPI over the library; policy = FinishTask()
//   value vector: monte_carlo = EvaluateTask(library ∪ {policy}, w)
//                 .discounted_return; predicted = PredictedValueVector
//   loop.AddPolicy(w, value); the policy joins the library when it joined
//   the CCS (OLS, Algorithm 2 line 12); under WCPI every policy joins
//   for every test task: EvaluateTask of the library -> eval.csv, and the
//   per-iteration summary -> metrics.csv
//   ccs.json, the new policy file, checkpoint/state.json (last)
//
// The OLS box of Algorithm 4 is FeatureBoxFromModel for tabular
// environments; otherwise it comes from the range of φ seen in training so
// far (FeatureRangeEnv), starting at [0, 0] before any step.
//
// Resume: a run directory continues from checkpoint/state.json; the
// appended files are cut back to their sizes at that checkpoint, so rows of
// a partial iteration disappear, and every random stream is derived per
// iteration (StreamRng), so ccs.json, eval.csv and every metric but the
// timing ones (train/steps_per_second, train/seconds, time/wall_seconds)
// equal those of an uninterrupted run.
//
// Test hook: with the environment variable DSF_TEST_KILL_IN_ITERATION=k the
// process sends itself SIGKILL in iteration k, after half of its eval.csv
// rows and before its checkpoint (used by the resume test).
#ifndef DSF_EXPERIMENTS_OUTER_RUN_H_
#define DSF_EXPERIMENTS_OUTER_RUN_H_

#include <string>

#include "dsf/core/status.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/run_options.h"

namespace dsf {

// Runs an outer-loop config from the start. REQUIRES: config.algorithm is
// not "single". Errors as RunOne.
StatusOr<RunResult> RunOuter(const RunConfig& config,
                             const RunOptions& options = {});

// Continues the run in run_dir (its config.toml and checkpoint/). Errors: no
// config.toml or no checkpoint in run_dir, a malformed checkpoint, a
// missing policy file.
StatusOr<RunResult> ResumeRun(const std::string& run_dir,
                              const RunOptions& options = {});

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_OUTER_RUN_H_
