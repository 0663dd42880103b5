#include "dsf/cli/exit_status.h"

#include <iostream>

namespace dsf::cli {

std::string Capped(const std::string& message) {
  if (message.size() <= kMaxMessage) return message;
  const size_t head = kMaxMessage * 3 / 4, tail = kMaxMessage / 4;
  return message.substr(0, head) + " [... " +
         std::to_string(message.size() - head - tail) +
         " characters left out ...] " + message.substr(message.size() - tail);
}

int Fail(const Status& status) {
  std::cerr << "error: " << Capped(status.message()) << "\n";
  return status.code() == StatusCode::kInternal ? kExitInternal : kExitUser;
}

}  // namespace dsf::cli
