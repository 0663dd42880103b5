// Pieces shared by the single run (run.cc) and the outer loops
// (outer_run.cc): making the environment, console lines mirrored into the
// log, the run directory, and text for people. Internal to experiments/.
#ifndef DSF_EXPERIMENTS_RUN_PARTS_H_
#define DSF_EXPERIMENTS_RUN_PARTS_H_

#include <cstdint>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <string_view>

#include "dsf/agents/learner.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"
#include "dsf/experiments/run_config.h"
#include "dsf/experiments/run_lock.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::run_parts {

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

// kAuto resolved: kTty when writing to stdout on a terminal, else kPlain.
ProgressStyle ResolveStyle(const RunOptions& options);

// Console lines, each also appended to log.txt. Progress lines rewrite one
// line in place on a terminal and are plain lines otherwise.
class Console {
 public:
  Console(std::ostream& out, ProgressStyle style, LineAppender* log)
      : out_(out), style_(style), log_(log) {}

  void Line(const std::string& line);
  void Progress(const std::string& line);
  void EndProgress();
  // The first log write error.
  const Status& status() const { return status_; }

 private:
  void Log(const std::string& line);

  std::ostream& out_;
  ProgressStyle style_;
  LineAppender* log_;
  bool progress_open_ = false;
  Status status_;
};

// Creates the run directory and takes its lock (run_lock.h; held until the
// returned lock is destroyed); without overwrite, refuses one that already
// holds a run (metrics.csv). Removes the outputs of an earlier run,
// checkpoint/ included.
StatusOr<RunLock> PrepareRunDir(const std::string& dir, bool overwrite);

// "1:02:03" or "2:03"; "?" for a negative or huge duration.
std::string FormatDuration(double seconds);
// The eval.csv header: the leading key columns ("iteration,step" or
// "iteration,task"), w_0..w_{d-1}, then the evaluation columns.
std::string EvalCsvHeader(std::string_view leading, int d);
// "[0.6, 0.3, 0.1]": short, for people (files keep every digit).
std::string ShortWeights(std::span<const double> w);
// snprintf of one number.
std::string Printf(const char* format, double a);
// "train step 2000/10000  20.0%  1500 steps/s  ETA 0:05 ...".
std::string ProgressLine(const TrainProgress& p);

}  // namespace dsf::run_parts

#endif  // DSF_EXPERIMENTS_RUN_PARTS_H_
