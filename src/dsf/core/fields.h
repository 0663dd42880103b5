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
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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

}  // namespace dsf

#endif  // DSF_CORE_FIELDS_H_
