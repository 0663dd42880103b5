// Config fields, listed once per component.
//
// Every component's Config struct lists its fields in one Fields() method:
//
//   struct TabularSfConfig {
//     double lr = 0.3;  // step size α
//     void Fields(FieldVisitor& v) {
//       v.Field("lr", lr, {.help = "step size α", .min = 0.0,
//                          .min_exclusive = true, .max = 1.0});
//     }
//   };
//
// That one list drives reading TOML, `--set key=value` overrides, validation
// and the resolved config written into a run directory (experiments/).
#ifndef DSF_CORE_FIELDS_H_
#define DSF_CORE_FIELDS_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

// What a field means and which values it allows. Ranges apply to numbers
// (and to each entry of a number list); choices apply to strings.
struct FieldInfo {
  std::string_view help;               // one line: meaning, units, source
  std::optional<double> min;           // lower bound, inclusive unless flagged
  bool min_exclusive = false;
  std::optional<double> max;           // upper bound, inclusive unless flagged
  bool max_exclusive = false;
  std::vector<std::string> choices;    // allowed strings; empty = any
};

// Visits each field of a config. Implementations read, write, override or
// validate. Nested sections are visited between BeginSection/EndSection.
class FieldVisitor {
 public:
  virtual ~FieldVisitor() = default;
  virtual void Field(std::string_view key, double& value,
                     const FieldInfo& info) = 0;
  virtual void Field(std::string_view key, int& value,
                     const FieldInfo& info) = 0;
  virtual void Field(std::string_view key, int64_t& value,
                     const FieldInfo& info) = 0;
  virtual void Field(std::string_view key, bool& value,
                     const FieldInfo& info) = 0;
  virtual void Field(std::string_view key, std::string& value,
                     const FieldInfo& info) = 0;
  virtual void Field(std::string_view key, std::vector<double>& value,
                     const FieldInfo& info) = 0;
  virtual void BeginSection(std::string_view name, std::string_view help) = 0;
  virtual void EndSection() = 0;
};

// A component's field list as a callable: [&](FieldVisitor& v) { c.Fields(v); }.
using FieldList = std::function<void(FieldVisitor&)>;

// OK when every current value satisfies its field's range and choices;
// otherwise the first failure, naming the field by its section path
// ("learner.tabular_sf.lr = 0 is out of range; allowed: (0, 1]").
Status ValidateFields(const FieldList& fields);

// The pieces of those messages, shared with the config readers.
// Shortest text that reads back to the same double: "1", "0.25", "1e-10".
std::string FieldNumberText(double x);
// "[0, 1)", ">= 0", "> 0" or "" for a field without bounds.
std::string FieldRangeText(const FieldInfo& info);
// An error message naming `key` when x, each entry of xs, or s may not be
// its value; nullopt when it may.
std::optional<std::string> CheckFieldNumber(const std::string& key, double x,
                                            const FieldInfo& info);
std::optional<std::string> CheckFieldNumbers(const std::string& key,
                                             const std::vector<double>& xs,
                                             const FieldInfo& info);
std::optional<std::string> CheckFieldString(const std::string& key,
                                            const std::string& s,
                                            const FieldInfo& info);

}  // namespace dsf

#endif  // DSF_CORE_FIELDS_H_
