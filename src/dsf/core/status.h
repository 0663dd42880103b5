// Status and StatusOr<T>: the channel for user-facing failures.
//
// A failed Status carries a message that says what was wrong and what to do
// about it. Only the CLI turns a Status into an exit code.
#ifndef DSF_CORE_STATUS_H_
#define DSF_CORE_STATUS_H_

#include <optional>
#include <string>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,    // bad user input: config value, name, weight vector
  kNotFound,           // missing file or unknown name
  kFailedPrecondition, // the request cannot be served in the current state
  kIoError,            // a read or write failed
  kInternal,           // a solver or library reported an unexpected failure
};

class Status {
 public:
  Status() = default;
  static Status Ok() { return Status(); }
  static Status InvalidArgument(std::string m) {
    return Status(StatusCode::kInvalidArgument, std::move(m));
  }
  static Status NotFound(std::string m) {
    return Status(StatusCode::kNotFound, std::move(m));
  }
  static Status FailedPrecondition(std::string m) {
    return Status(StatusCode::kFailedPrecondition, std::move(m));
  }
  static Status IoError(std::string m) {
    return Status(StatusCode::kIoError, std::move(m));
  }
  static Status Internal(std::string m) {
    return Status(StatusCode::kInternal, std::move(m));
  }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // Returns a copy whose message is "context: message".
  Status WithContext(const std::string& context) const {
    if (ok()) return *this;
    return Status(code_, context + ": " + message_);
  }

 private:
  Status(StatusCode code, std::string message)
      : code_(code), message_(std::move(message)) {}
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Either a value or a failed Status.
template <typename T>
class StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) {  // NOLINT
    DSF_CHECK_MSG(!status_.ok(), "StatusOr built from an OK status");
  }

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }

  // REQUIRES: ok().
  T& value() & {
    DSF_CHECK_MSG(ok(), status_.message());
    return *value_;
  }
  const T& value() const& {
    DSF_CHECK_MSG(ok(), status_.message());
    return *value_;
  }
  T&& value() && {
    DSF_CHECK_MSG(ok(), status_.message());
    return std::move(*value_);
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace dsf

#define DSF_STATUS_CONCAT_INNER_(a, b) a##b
#define DSF_STATUS_CONCAT_(a, b) DSF_STATUS_CONCAT_INNER_(a, b)

// Returns the status from the enclosing function if it is not OK.
#define DSF_RETURN_IF_ERROR(expr)            \
  do {                                       \
    ::dsf::Status dsf_status_ = (expr);      \
    if (!dsf_status_.ok()) return dsf_status_; \
  } while (0)

// DSF_ASSIGN_OR_RETURN(auto x, MakeX()); returns the status on failure.
#define DSF_ASSIGN_OR_RETURN(lhs, expr) \
  DSF_ASSIGN_OR_RETURN_IMPL_(DSF_STATUS_CONCAT_(dsf_statusor_, __LINE__), lhs, expr)
#define DSF_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()

#endif  // DSF_CORE_STATUS_H_
