#include "dsf/experiments/field_text.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

namespace dsf::field_text {
namespace {

bool InRange(double x, const FieldInfo& info) {
  if (info.min && (info.min_exclusive ? x <= *info.min : x < *info.min)) {
    return false;
  }
  if (info.max && (info.max_exclusive ? x >= *info.max : x > *info.max)) {
    return false;
  }
  return true;
}

}  // namespace

std::string Trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string_view::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(a, b - a + 1));
}

std::string Join(const std::vector<std::string>& items, std::string_view sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += sep;
    out += items[i];
  }
  return out;
}

std::string JoinPath(const std::vector<std::string>& path,
                     std::string_view key) {
  std::string out = Join(path, ".");
  if (!key.empty()) {
    if (!out.empty()) out += '.';
    out += key;
  }
  return out;
}

// Shortest text that reads back to the same double, as a TOML float.
std::string FormatDouble(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  const double ax = std::abs(x);
  const auto format = (ax == 0.0 || (ax >= 1e-4 && ax < 1e15))
                          ? std::chars_format::fixed
                          : std::chars_format::scientific;
  const auto result = std::to_chars(buf, buf + sizeof(buf), x, format);
  std::string text(buf, result.ptr);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
  return text;
}

// Shortest text that reads back to the same double, for messages: "1", "0.25".
std::string NumberText(double x) {
  std::string text = FormatDouble(x);
  if (text.size() > 2 && text.compare(text.size() - 2, 2, ".0") == 0) {
    text.resize(text.size() - 2);
  }
  return text;
}

std::string FormatList(const std::vector<double>& values) {
  std::vector<std::string> items;
  for (double x : values) items.push_back(FormatDouble(x));
  return "[" + Join(items, ", ") + "]";
}

// A TOML basic string with the characters TOML requires escaped.
std::string QuoteToml(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// A key as TOML writes it: bare when it can be, quoted otherwise.
std::string TomlKey(std::string_view key) {
  const bool bare =
      !key.empty() &&
      key.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                            "0123456789_-") == std::string_view::npos;
  return bare ? std::string(key) : QuoteToml(key);
}

// "[0, 1)", ">= 0", "> 0" or "" for a field without bounds.
std::string RangeText(const FieldInfo& info) {
  if (info.min && info.max) {
    return std::string(info.min_exclusive ? "(" : "[") +
           NumberText(*info.min) + ", " + NumberText(*info.max) +
           (info.max_exclusive ? ")" : "]");
  }
  if (info.min) {
    return std::string(info.min_exclusive ? "> " : ">= ") +
           NumberText(*info.min);
  }
  if (info.max) {
    return std::string(info.max_exclusive ? "< " : "<= ") +
           NumberText(*info.max);
  }
  return "";
}

std::string AllowedText(const FieldInfo& info) {
  if (!info.choices.empty()) return Join(info.choices, " | ");
  return RangeText(info);
}

// An error message when x may not be the value of `key`.
std::optional<std::string> CheckNumber(const std::string& key, double x,
                                       const FieldInfo& info) {
  if (!std::isfinite(x)) {
    return key + " = " + NumberText(x) + " is not a finite number";
  }
  if (!InRange(x, info)) {
    return key + " = " + NumberText(x) + " is out of range; allowed: " +
           RangeText(info);
  }
  return std::nullopt;
}

std::optional<std::string> CheckNumbers(const std::string& key,
                                        const std::vector<double>& xs,
                                        const FieldInfo& info) {
  for (size_t i = 0; i < xs.size(); ++i) {
    auto error = CheckNumber(key + "[" + std::to_string(i) + "]", xs[i], info);
    if (error) return error;
  }
  return std::nullopt;
}

std::optional<std::string> CheckString(const std::string& key,
                                       const std::string& s,
                                       const FieldInfo& info) {
  if (info.choices.empty()) return std::nullopt;
  for (const std::string& choice : info.choices) {
    if (s == choice) return std::nullopt;
  }
  return key + " = " + QuoteToml(s) + " is not an allowed value; choose one of: " +
         Join(info.choices, ", ");
}

// x as an int64 when it is integral and representable.
std::optional<int64_t> IntegralValue(double x) {
  if (!std::isfinite(x) || std::trunc(x) != x) return std::nullopt;
  if (x < -9.2233720368547758e18 || x >= 9.2233720368547758e18) {
    return std::nullopt;
  }
  return static_cast<int64_t>(x);
}

std::optional<std::string> CheckInt32(const std::string& key, int64_t x) {
  if (x < std::numeric_limits<int>::min() ||
      x > std::numeric_limits<int>::max()) {
    return key + " = " + std::to_string(x) +
           " does not fit a 32-bit integer";
  }
  return std::nullopt;
}

// Parsers for the text of a --set value.
std::optional<double> ParseDouble(std::string_view text) {
  std::string s = Trim(text);
  if (!s.empty() && s[0] == '+') s.erase(0, 1);
  double x = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
    return std::nullopt;
  }
  return x;
}

std::optional<int64_t> ParseInteger(std::string_view text) {
  std::string s = Trim(text);
  if (!s.empty() && s[0] == '+') s.erase(0, 1);
  int64_t x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (!s.empty() && ec == std::errc() && ptr == s.data() + s.size()) return x;
  const auto d = ParseDouble(s);
  if (!d) return std::nullopt;
  return IntegralValue(*d);
}

}  // namespace dsf::field_text
