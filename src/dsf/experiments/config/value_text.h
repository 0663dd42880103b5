// Value text and value checks shared by the config visitors of
// config_io.h (reading, overriding, validating, writing). Internal to
// experiments/.
#ifndef DSF_EXPERIMENTS_CONFIG_VALUE_TEXT_H_
#define DSF_EXPERIMENTS_CONFIG_VALUE_TEXT_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/fields.h"

namespace dsf::value_text {

// s without leading and trailing blanks.
std::string Trim(std::string_view s);
std::string Join(const std::vector<std::string>& items, std::string_view sep);
// "a.b.key" from the section path and a key (either may be empty).
std::string JoinPath(const std::vector<std::string>& path,
                     std::string_view key = "");

// Shortest text that reads back to the same double, as a TOML float
// ("0.1", "3.0", "1e-10", "inf", "nan").
std::string FormatDouble(double x);
// The same for messages, without a trailing ".0": "1", "0.25".
inline std::string NumberText(double x) { return FieldNumberText(x); }
// "[0.5, 0.25]" in TOML syntax.
std::string FormatList(const std::vector<double>& values);
// A TOML basic string with the characters TOML requires escaped.
std::string QuoteToml(std::string_view s);
// A key as TOML writes it: bare when it can be, quoted otherwise.
std::string TomlKey(std::string_view key);

// The choices "a | b" of a string field, else RangeText.
std::string AllowedText(const FieldInfo& info);

// The value checks are core's (core/fields.h).
inline constexpr auto& CheckNumber = CheckFieldNumber;
inline constexpr auto& CheckNumbers = CheckFieldNumbers;
inline constexpr auto& CheckString = CheckFieldString;
std::optional<std::string> CheckInt32(const std::string& key, int64_t x);

// x as an int64 when it is integral and representable.
std::optional<int64_t> IntegralValue(double x);

// The whole text as a number (blanks and a leading '+' allowed), or nullopt.
std::optional<double> ParseDouble(std::string_view text);
// An integer, or a number with an integral value ("1e5").
std::optional<int64_t> ParseInteger(std::string_view text);

}  // namespace dsf::value_text

#endif  // DSF_EXPERIMENTS_CONFIG_VALUE_TEXT_H_
