// One run: one learner trained on one task w, evaluated periodically and at
// the end, with its outputs in a run directory (docs/design.md §8-9). Configs
// with an outer-loop algorithm go to RunOuter (outer_run.h).
//
// The run reads top to bottom (RunOne): make the environment, the risk
// operator and the learner from the config; create the run directory and
// write the resolved config; train with Algorithm 1 (TrainTask), evaluating
// the greedy (D)GPI policy of the current learner every eval.eval_every
// steps; finish the task; evaluate once more; write the summary.
#ifndef DSF_EXPERIMENTS_RUN_H_
#define DSF_EXPERIMENTS_RUN_H_

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "dsf/algorithms/evaluate.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/core/status.h"
#include "dsf/experiments/run_config.h"

namespace dsf {

// How progress lines look on the console.
enum class ProgressStyle {
  kAuto,   // kTty when the console is a terminal, else kPlain
  kTty,    // one line rewritten in place (carriage return)
  kPlain,  // one line per report
  kNone,   // no progress lines (evaluations and the summary still print)
};

struct RunOptions {
  // Replace the outputs of an earlier run in the same directory; without it
  // a directory that already holds metrics.csv is an error.
  bool overwrite = false;
  ProgressStyle progress = ProgressStyle::kAuto;
  std::ostream* console = nullptr;  // progress and summary; nullptr = stdout
};

struct RunResult {
  std::string run_dir;         // out_dir/RunName(config)
  RunConfig resolved;          // the config as run (γ filled in)
  TrainTaskResult train;
  TaskEvaluation final_eval;   // of the library holding the finished policy
  double wall_seconds = 0;     // the whole run, setup included
  // For tabular environments: the exact optimal value of w at the start
  // (value iteration on the model), to compare the return against.
  std::optional<double> optimal_return;
  // Outer loops only (outer_run.h): iterations completed, and after the
  // last one the expected return over the test tasks (docs/design.md §8) and
  // the value vectors with their weights (ccs.json).
  int iterations = 0;
  double expected_return = 0;
  std::vector<std::vector<double>> ccs_vectors;
  std::vector<std::vector<double>> ccs_weights;
};

// Validates everything a run needs without running it (nothing large is
// allocated: the learner is validated, not made): the config's fields,
// the environment spec, w against the environment, the risk operator and
// the learner config. Returns the resolved config (γ = the value used).
StatusOr<RunConfig> ResolveRunConfig(const RunConfig& config);

// Runs the config. Errors: any invalid config value or name (as
// ResolveRunConfig), an existing run without options.overwrite, a file that
// cannot be written.
StatusOr<RunResult> RunOne(const RunConfig& config,
                           const RunOptions& options = {});

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_H_
