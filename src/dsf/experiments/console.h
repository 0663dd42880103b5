// The console of a run: lines mirrored into log.txt, progress lines, and
// text for people (durations, weights, the progress line). Shared by the
// single run (run.cc) and the outer loops (outer_run.cc); internal to
// experiments/.
#ifndef DSF_EXPERIMENTS_CONSOLE_H_
#define DSF_EXPERIMENTS_CONSOLE_H_

#include <ostream>
#include <span>
#include <string>
#include <string_view>

#include "dsf/algorithms/train_task.h"
#include "dsf/core/status.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run_options.h"

namespace dsf {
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

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_CONSOLE_H_
