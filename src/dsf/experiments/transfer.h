// A trained library loaded back from a run directory, and the two things a
// user does with it (docs/design.md §7-8):
//
//   Transfer          zero-shot transfer to a new task w: greedy (D)GPI
//                     episodes of the library on w (`dsf transfer`)
//   EvaluateSavedRun  the run's own evaluation protocol (its test tasks,
//                     episodes and seed) on the library (`dsf eval`)
//
// The library is that of the run's last checkpoint (checkpoint/state.json):
// policy files are read back, members of the exact learner are solved again
// from the model (RestoreLibrary, checkpoint.h). A finished run and a killed
// one load alike; the latter gives the library after its last completed
// iteration.
#ifndef DSF_EXPERIMENTS_TRANSFER_H_
#define DSF_EXPERIMENTS_TRANSFER_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dsf/agents/learner.h"
#include "dsf/algorithms/evaluate.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outer_eval.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

struct SavedRun {
  std::string run_dir;
  RunConfig config;   // the run's resolved config.toml (γ filled in)
  int iteration = 0;  // outer-loop iterations the library holds
  std::unique_ptr<Environment> env;  // made from config.env under config.gamma
  std::unique_ptr<RiskOperator> risk;  // config.risk
  std::unique_ptr<Learner> learner;    // solved the exact members
  Library library;                     // non-empty
};

// Loads the library of the outer-loop run in run_dir. Errors (all
// NotFound or InvalidArgument, each saying what to pass instead): run_dir
// is not a directory, holds no config.toml (not a run directory), is a
// single-task run, holds no checkpoint, or its checkpoint has no policy yet
// (killed in the first iteration); a policy file that cannot be read.
StatusOr<SavedRun> LoadSavedRun(const std::string& run_dir);

struct TransferOptions {
  std::vector<double> w;  // the new task [D]: non-negative, on the simplex
  std::string risk;       // risk operator spec; "" = the run's
  int episodes = 0;       // greedy episodes; 0 = the run's eval.episodes
  std::optional<int64_t> seed;  // of the episodes' resets; none = run's seed
};

struct TransferResult {
  std::vector<double> w;  // [D]
  std::string risk;       // the spec acted under
  int64_t seed = 0;
  TaskEvaluation eval;  // predicted v̂(s0), realised return, bias
  // For tabular environments: V*_w(s0) by value iteration on the model.
  std::optional<double> optimal_return;
};

// Acts with (D)GPI of run.library on w under the risk operator for
// options.episodes episodes, from Rng(seed). Errors (InvalidArgument): w of
// the wrong dimension, negative, not on the simplex within
// kSimplexTolerance (ValidateWeights); a bad risk spec; a risk other than
// neutral on a library of SF policies (they have no distribution); episodes
// < 0.
StatusOr<TransferResult> Transfer(SavedRun& run,
                                  const TransferOptions& options);

// The evaluation protocol after the library's last iteration (outer_run.h):
// for each test task j, EvaluateTask from StreamRng(seed, kEvaluation, j).
struct SavedRunEvaluation {
  int iteration = 0;
  int episodes = 0;
  std::vector<std::vector<double>> tasks;  // [test_tasks][D]
  std::vector<TaskEvaluation> evals;       // one per task
  double expected_return = 0;              // mean of wᵀĜ_γ over the tasks
  double undiscounted_return = 0;          // mean of wᵀĜ
  double predicted = 0;                    // mean of v̂(s0)
  SampleSummary bias;                      // over the tasks
};

// With episodes = 0 the run's eval.episodes, so the rows equal the last
// iteration's rows of the run's eval.csv. Errors: episodes < 0.
StatusOr<SavedRunEvaluation> EvaluateSavedRun(SavedRun& run, int episodes = 0);

// The rows in eval.csv's format (header, then "iteration,task,w_*,return,
// undiscounted_return,predicted,bias,episodes"), numbers written as the
// run writes them, so equal evaluations give equal text.
std::string EvaluationCsv(const SavedRunEvaluation& e);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_TRANSFER_H_
