// The exclusive lock of a run directory (or a sweep directory): one process
// at a time trains, resumes or overwrites a run (docs/design.md §9).
//
//   DSF_ASSIGN_OR_RETURN(RunLock lock, RunLock::Acquire(run_dir, "run directory"));
//   ... write the run ...        // released when `lock` is destroyed
//
// The lock is flock(2) on the empty file <dir>/lock; a refusal names the
// holder's PID, read from /proc/locks, so the file is never written. The
// kernel releases a flock when its process ends in any way (kill -9
// included), so a lock left by a killed process never blocks; the file
// itself stays (removing it would race with a process that just opened it).
#ifndef DSF_EXPERIMENTS_RUN_LOCK_H_
#define DSF_EXPERIMENTS_RUN_LOCK_H_

#include <string>
#include <string_view>

#include "dsf/core/status.h"

namespace dsf {

class RunLock {
 public:
  // The lock file's name inside a locked directory.
  static constexpr const char* kFileName = "lock";

  // Takes the lock of `dir` (which must exist) without waiting. Errors:
  // FailedPrecondition when another process holds it (the message names
  // `what` ("run directory", "sweep directory"), the directory and the
  // holder's PID), IoError when the lock file cannot be opened.
  static StatusOr<RunLock> Acquire(const std::string& dir,
                                   std::string_view what);

  RunLock(RunLock&& other) noexcept;
  RunLock& operator=(RunLock&& other) noexcept;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  ~RunLock();

 private:
  explicit RunLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_LOCK_H_
