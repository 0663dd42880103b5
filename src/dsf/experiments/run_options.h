// How a run is asked to run (RunOptions) and what it returns (RunResult),
// for the single run (run.h) and the outer loops (outer_run.h) alike.
#ifndef DSF_EXPERIMENTS_RUN_OPTIONS_H_
#define DSF_EXPERIMENTS_RUN_OPTIONS_H_

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "dsf/algorithms/evaluate.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/experiments/config/run_config.h"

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

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_OPTIONS_H_
