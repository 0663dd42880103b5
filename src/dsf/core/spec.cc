#include "dsf/core/spec.h"

#include <charconv>

namespace dsf {
namespace {

std::string Trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t\n");
  if (a == std::string_view::npos) return "";
  const size_t b = s.find_last_not_of(" \t\n");
  return std::string(s.substr(a, b - a + 1));
}

}  // namespace

StatusOr<ParsedSpec> ParseSpec(std::string_view text) {
  ParsedSpec spec;
  const std::string whole = Trim(text);
  const size_t open = whole.find('(');
  spec.name = Trim(std::string_view(whole).substr(0, open));
  if (spec.name.empty()) {
    return Status::InvalidArgument("empty name in '" + whole +
                                   "'; write name or name(key=value,...)");
  }
  if (open == std::string::npos) {
    if (whole.find(')') != std::string::npos) {
      return Status::InvalidArgument("unbalanced ')' in '" + whole + "'");
    }
    return spec;
  }
  if (whole.back() != ')') {
    return Status::InvalidArgument("'" + whole +
                                   "' must end with ')' after its arguments");
  }
  const std::string inner = whole.substr(open + 1, whole.size() - open - 2);
  if (inner.find_first_of("()") != std::string::npos) {
    return Status::InvalidArgument("nested parentheses in '" + whole + "'");
  }
  if (Trim(inner).empty()) return spec;
  size_t start = 0;
  while (start <= inner.size()) {
    size_t end = inner.find(',', start);
    if (end == std::string::npos) end = inner.size();
    const std::string item = Trim(std::string_view(inner).substr(start, end - start));
    if (item.empty()) {
      return Status::InvalidArgument("empty argument in '" + whole + "'");
    }
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      spec.args.emplace_back("", item);
    } else {
      std::string key = Trim(std::string_view(item).substr(0, eq));
      std::string value = Trim(std::string_view(item).substr(eq + 1));
      if (key.empty() || value.empty()) {
        return Status::InvalidArgument("argument '" + item + "' in '" + whole +
                                       "' must be key=value");
      }
      spec.args.emplace_back(std::move(key), std::move(value));
    }
    start = end + 1;
  }
  return spec;
}

StatusOr<double> SpecDouble(std::string_view key, std::string_view value) {
  double x = 0.0;
  const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), x);
  if (ec != std::errc() || ptr != value.data() + value.size()) {
    return Status::InvalidArgument("parameter '" + std::string(key) + "' = '" +
                                   std::string(value) + "' is not a number");
  }
  return x;
}

StatusOr<int> SpecInt(std::string_view key, std::string_view value) {
  int x = 0;
  const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), x);
  if (ec != std::errc() || ptr != value.data() + value.size()) {
    return Status::InvalidArgument("parameter '" + std::string(key) + "' = '" +
                                   std::string(value) + "' is not an integer");
  }
  return x;
}

}  // namespace dsf
