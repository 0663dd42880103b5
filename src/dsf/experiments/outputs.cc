#include "dsf/experiments/outputs.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {
namespace {

std::string SystemError(const std::string& what, const std::string& path) {
  return what + " '" + path + "': " + std::strerror(errno);
}

// Writes all of data to fd, retrying short writes and interrupts.
bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

}  // namespace

Status CheckWritablePath(const std::string& path) {
  std::error_code ec;
  if (path.empty()) {
    return Status::InvalidArgument("the output file name is empty");
  }
  if (std::filesystem::is_directory(path, ec)) {
    return Status::InvalidArgument("cannot write '" + path +
                                   "': it is a directory; give a file name");
  }
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
    return Status::InvalidArgument("cannot write '" + path + "': its folder '" +
                                   parent.string() +
                                   "' does not exist; create it first");
  }
  return Status::Ok();
}

Status WriteFileAtomic(const std::string& path, std::string_view contents) {
  // errors name the user's path, not the temp file's
  DSF_RETURN_IF_ERROR(CheckWritablePath(path));
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC,
                        0644);
  if (fd < 0) return Status::IoError(SystemError("cannot create", path));
  // write and sync the temp file, then move it into place
  const bool written = WriteAll(fd, contents) && ::fsync(fd) == 0;
  const std::string write_error = written ? "" : SystemError("cannot write", path);
  if (::close(fd) != 0 && written) {
    ::unlink(temp.c_str());
    return Status::IoError(SystemError("cannot write", path));
  }
  if (!written) {
    ::unlink(temp.c_str());
    return Status::IoError(write_error);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const Status status = Status::IoError(SystemError("cannot write", path));
    ::unlink(temp.c_str());
    return status;
  }
  return Status::Ok();
}

StatusOr<std::string> ReadFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return Status::InvalidArgument("cannot read '" + path +
                                   "': it is a directory, not a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(SystemError("cannot open", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return Status::IoError("cannot read '" + path + "'");
  return text.str();
}

StatusOr<LineAppender> LineAppender::Open(const std::string& path,
                                          std::string_view header) {
  const int fd =
      ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return Status::IoError(SystemError("cannot open", path));
  LineAppender file(fd, path);
  struct stat info;
  if (::fstat(fd, &info) != 0) {
    return Status::IoError(SystemError("cannot stat", path));
  }
  if (info.st_size == 0 && !header.empty()) {
    DSF_RETURN_IF_ERROR(file.Append(header));
  }
  return file;
}

LineAppender::LineAppender(LineAppender&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), path_(std::move(other.path_)) {}

LineAppender& LineAppender::operator=(LineAppender&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
  }
  return *this;
}

LineAppender::~LineAppender() {
  if (fd_ >= 0) ::close(fd_);
}

Status LineAppender::Append(std::string_view line) {
  DSF_CHECK_GE(fd_, 0);
  std::string whole(line);
  whole += '\n';
  // one write per line: with O_APPEND a line is never interleaved or split
  // by a later write, and it is in the OS once this returns
  if (!WriteAll(fd_, whole)) {
    return Status::IoError(SystemError("cannot append to", path_));
  }
  return Status::Ok();
}

StatusOr<MetricsWriter> MetricsWriter::Open(const std::string& path) {
  DSF_ASSIGN_OR_RETURN(LineAppender file, LineAppender::Open(path, kHeader));
  return MetricsWriter(std::move(file));
}

Status MetricsWriter::Write(int64_t iteration, int64_t step,
                            std::string_view key, double value) {
  DSF_CHECK_MSG(key.find_first_of(",\n") == std::string_view::npos,
                "metric key '" << key << "' holds a comma or newline");
  return file_.Append(std::to_string(iteration) + "," + std::to_string(step) +
                      "," + std::string(key) + "," + FormatCsvNumber(value));
}

std::string FormatCsvNumber(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof(buf), value);
  return std::string(buf, result.ptr);
}

}  // namespace dsf
