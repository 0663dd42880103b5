#include "dsf/experiments/config/value_text.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

namespace dsf::value_text {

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
  std::string text = FieldNumberText(x);
  if (text.find_first_of(".eEn") == std::string::npos) text += ".0";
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

std::string AllowedText(const FieldInfo& info) {
  if (!info.choices.empty()) return Join(info.choices, " | ");
  return FieldRangeText(info);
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

}  // namespace dsf::value_text
