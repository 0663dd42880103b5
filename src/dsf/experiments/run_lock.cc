#include "dsf/experiments/run_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <utility>

namespace dsf {
namespace {

// The PID holding a flock on the file open as `fd`, from /proc/locks
// ("1: FLOCK  ADVISORY  WRITE 4242 fd:01:1234 0 EOF"), or "" if not found.
// Read from the kernel's table, so the lock file itself is never written.
std::string LockHolder(int fd) {
  struct stat info;
  if (::fstat(fd, &info) != 0) return "";
  std::ifstream locks("/proc/locks");
  for (std::string line; std::getline(locks, line);) {
    std::istringstream fields(line);
    std::string id, kind, mode, access, pid, device;
    if (!(fields >> id >> kind)) continue;
    if (kind == "->") fields >> kind;  // a waiter, shown as "1: -> FLOCK"
    if (!(fields >> mode >> access >> pid >> device) || kind != "FLOCK") {
      continue;
    }
    const size_t colon = device.rfind(':');
    if (colon == std::string::npos) continue;
    const std::string inode = device.substr(colon + 1);
    if (inode == std::to_string(info.st_ino)) return pid;
  }
  return "";
}

}  // namespace

StatusOr<RunLock> RunLock::Acquire(const std::string& dir,
                                   std::string_view what) {
  const std::string path = dir + "/" + kFileName;
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::IoError("cannot open the lock file '" + path +
                           "': " + std::strerror(errno));
  }
  RunLock lock(fd);
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    if (error != EWOULDBLOCK) {
      return Status::IoError("cannot lock '" + path +
                             "': " + std::strerror(error));
    }
    const std::string holder = LockHolder(fd);
    return Status::FailedPrecondition(
        std::string(what) + " '" + dir + "' is in use by " +
        (holder.empty() ? std::string("another process") : "process " + holder) +
        " (it holds the lock on " + path +
        "); wait for that process to finish or stop it, then run this "
        "again (the lock of a process that was killed is released with it)");
  }
  return lock;
}

RunLock::RunLock(RunLock&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)) {}

RunLock& RunLock::operator=(RunLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases flock
}

}  // namespace dsf
