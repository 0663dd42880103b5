// Files of a run directory (docs/design.md §9), written so that a killed run
// loses nothing it had written: whole files are replaced atomically (temp
// file + rename) and logs grow by whole lines, each written by one append
// and flushed to the OS before the call returns.
//
//   <run dir>/config.toml   resolved config (WriteFileAtomic)
//   <run dir>/metrics.csv   iteration,step,key,value (MetricsWriter)
//   <run dir>/eval.csv      one row per evaluation (LineAppender)
//   <run dir>/log.txt       progress and summary lines (LineAppender)
//   <run dir>/summary.json  final results (WriteFileAtomic)
#ifndef DSF_EXPERIMENTS_OUTPUTS_H_
#define DSF_EXPERIMENTS_OUTPUTS_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "dsf/core/status.h"

namespace dsf {

// Replaces `path` with `contents`: writes a temp file beside it, syncs it,
// renames it over `path`. Readers see the old file or the new one, never a
// part. Errors name the path and the system's reason.
Status WriteFileAtomic(const std::string& path, std::string_view contents);

// Whether `path` can be written as a file: not empty, not a directory, in
// a folder that exists. InvalidArgument naming the path otherwise (checked
// before long work whose result goes to the file, and by WriteFileAtomic).
Status CheckWritablePath(const std::string& path);

// The whole file as text. NotFound when it cannot be opened.
StatusOr<std::string> ReadFile(const std::string& path);

// An append-only text file of whole lines.
class LineAppender {
 public:
  // Opens (creating) `path` for appending; writes `header` as the first line
  // when the file is empty (an empty header writes nothing).
  static StatusOr<LineAppender> Open(const std::string& path,
                                     std::string_view header = "");

  LineAppender(LineAppender&& other) noexcept;
  LineAppender& operator=(LineAppender&& other) noexcept;
  LineAppender(const LineAppender&) = delete;
  LineAppender& operator=(const LineAppender&) = delete;
  ~LineAppender();

  // Appends `line` and a newline with one write.
  Status Append(std::string_view line);

  const std::string& path() const { return path_; }

 private:
  LineAppender(int fd, std::string path) : fd_(fd), path_(std::move(path)) {}
  int fd_ = -1;
  std::string path_;
};

// metrics.csv in long format: one "iteration,step,key,value" row per value.
class MetricsWriter {
 public:
  static constexpr std::string_view kHeader = "iteration,step,key,value";

  static StatusOr<MetricsWriter> Open(const std::string& path);

  // Keys are "group/name", e.g. "eval/return"; REQUIRES: no ',' or newline.
  Status Write(int64_t iteration, int64_t step, std::string_view key,
               double value);

 private:
  explicit MetricsWriter(LineAppender file) : file_(std::move(file)) {}
  LineAppender file_;
};

// Shortest decimal text that reads back to the same double ("nan", "inf"
// for those).
std::string FormatCsvNumber(double value);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_OUTPUTS_H_
