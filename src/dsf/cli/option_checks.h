// Checks on the `dsf` options that CLI11 does not make itself.
#ifndef DSF_CLI_OPTION_CHECKS_H_
#define DSF_CLI_OPTION_CHECKS_H_

#include <CLI/CLI.hpp>
#include <charconv>
#include <limits>
#include <string>
#include <system_error>

#include "dsf/core/status.h"

namespace dsf::cli {

// The text of an integer option within the range of T: CLI11 alone clamps
// a number past int64 ("--steps 99999999999999999999" ran for ever).
template <typename T>
CLI::Validator IntegerText() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        T value{};
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        if (ec == std::errc::result_out_of_range) {
          return "Value " + text + " is out of range (" +
                 std::to_string(std::numeric_limits<T>::min()) + " to " +
                 std::to_string(std::numeric_limits<T>::max()) + ")";
        }
        if (ec != std::errc() || ptr != end) {
          return "Value " + text + " is not an integer";
        }
        return "";
      },
      "INTEGER");
}

// An option given with an empty value ("--out ''") is refused rather than
// taken as absent.
inline Status NotEmpty(const CLI::Option* option, const std::string& value,
                const std::string& meaning) {
  if (option->count() > 0 && value.empty()) {
    return Status::InvalidArgument(option->get_name() +
                                   " was given an empty value; give " +
                                   meaning);
  }
  return Status::Ok();
}

}  // namespace dsf::cli

#endif  // DSF_CLI_OPTION_CHECKS_H_
