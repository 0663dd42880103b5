// How the `dsf` binary ends (docs/design.md §9): exit 0 on success, 2 on any
// user error (bad arguments, config, name or file; the message on stderr
// starts with "error: "), 1 on an internal failure or, for sweep, a failed
// run. Fail is the only place a Status becomes an exit code.
#ifndef DSF_CLI_EXIT_STATUS_H_
#define DSF_CLI_EXIT_STATUS_H_

#include <cstddef>
#include <string>

#include "dsf/core/status.h"

namespace dsf::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitUser = 2;

// Longest message printed whole; a longer one (it quotes a huge value from
// the input) keeps its start and its end, where the advice is.
inline constexpr size_t kMaxMessage = 2000;

// message, or its first 3/4 and last 1/4 of kMaxMessage characters with the
// count of those left out between them.
std::string Capped(const std::string& message);

// Prints "error: <message>" (Capped) to stderr; returns kExitInternal for
// an internal error, else kExitUser.
int Fail(const Status& status);

}  // namespace dsf::cli

#endif  // DSF_CLI_EXIT_STATUS_H_
