#include "dsf/experiments/console.h"

#include <unistd.h>

#include <cstdio>
#include <iostream>

namespace dsf {

ProgressStyle ResolveStyle(const RunOptions& options) {
  if (options.progress != ProgressStyle::kAuto) return options.progress;
  return options.console == nullptr && ::isatty(STDOUT_FILENO)
             ? ProgressStyle::kTty
             : ProgressStyle::kPlain;
}

void Console::Line(const std::string& line) {
  EndProgress();
  out_ << line << "\n" << std::flush;
  Log(line);
}

void Console::Progress(const std::string& line) {
  Log(line);
  if (style_ == ProgressStyle::kTty) {
    out_ << "\r" << line << "\x1b[K" << std::flush;
    progress_open_ = true;
  } else if (style_ == ProgressStyle::kPlain) {
    out_ << line << "\n" << std::flush;
  }
}

void Console::EndProgress() {
  if (progress_open_) out_ << "\n" << std::flush;
  progress_open_ = false;
}

void Console::Log(const std::string& line) {
  if (log_ != nullptr && status_.ok()) status_ = log_->Append(line);
}

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e8) return "?";
  const int64_t s = static_cast<int64_t>(seconds + 0.5);
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld:%02lld",
                  static_cast<long long>(s / 3600),
                  static_cast<long long>(s / 60 % 60),
                  static_cast<long long>(s % 60));
  } else {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld",
                  static_cast<long long>(s / 60),
                  static_cast<long long>(s % 60));
  }
  return buf;
}

std::string EvalCsvHeader(std::string_view leading, int d) {
  std::string header(leading);
  for (int i = 0; i < d; ++i) header += ",w_" + std::to_string(i);
  return header + ",return,undiscounted_return,predicted,bias,episodes";
}

std::string ShortWeights(std::span<const double> w) {
  std::string out = "[";
  for (size_t i = 0; i < w.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%s%.6g", i > 0 ? ", " : "", w[i]);
    out += buf;
  }
  return out + "]";
}

std::string Printf(const char* format, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, a);
  return buf;
}

std::string ProgressLine(const TrainProgress& p) {
  const double fraction =
      p.total_steps > 0 ? static_cast<double>(p.step) / p.total_steps : 1.0;
  const double eta = p.steps_per_second > 0
                         ? (p.total_steps - p.step) / p.steps_per_second
                         : -1.0;
  std::string line = "train step " + std::to_string(p.step) + "/" +
                     std::to_string(p.total_steps) + " " +
                     Printf("%5.1f%%", 100.0 * fraction) + "  " +
                     Printf("%.0f", p.steps_per_second) + " steps/s  ETA " +
                     FormatDuration(eta) + "  episodes " +
                     std::to_string(p.episodes);
  if (p.episodes > 0) {
    line += "  last return " + Printf("%.4f", p.last_episode_return);
  }
  return line;
}

}  // namespace dsf
