// Config files: TOML reading, `--set key=value` overrides, validation,
// writing and describing, all driven by a config's one field list
// (core/fields.h, STYLE.md rule 5).
//
//   RunConfig config;
//   DSF_RETURN_IF_ERROR(ReadTomlFile("configs/four_room_dsf.toml",
//                                    FieldsOf(config)));
//   DSF_RETURN_IF_ERROR(ApplyOverride("train.steps=2000", FieldsOf(config)));
//   std::string text = WriteToml(FieldsOf(config));
//
// Keys are dotted paths: a field `lr` inside the section `tabular_dsf` of
// section `learner` is `learner.tabular_dsf.lr` on the command line and
// `lr` under `[learner.tabular_dsf]` in a file.
//
// Every value is checked against its field: the TOML type (an integer field
// takes an integer, or a float with an integral value such as 1e5; a float
// field takes either), the range and the choices of its FieldInfo, and
// finiteness. Keys the field list does not name are errors at every level;
// the message names the key and lists the valid keys of its section.
#ifndef DSF_EXPERIMENTS_CONFIG_CONFIG_IO_H_
#define DSF_EXPERIMENTS_CONFIG_CONFIG_IO_H_

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/fields.h"
#include "dsf/core/status.h"

namespace dsf {

// FieldList (a config's Fields() as a callable) is core's: dsf/core/fields.h.

// The field list of any struct with `void Fields(FieldVisitor&)`.
template <typename Config>
FieldList FieldsOf(Config& config) {
  return [&config](FieldVisitor& v) { config.Fields(v); };
}

// Reads TOML text into the config; keys absent from the text keep their
// current values. `source` names the text in messages ("file.toml"), which
// start with "source:line:column:" where a position is known.
Status ReadToml(std::string_view text, std::string_view source,
                const FieldList& fields);

// The largest config or sweep file read: 1 MiB (the largest shipped config
// is under 10 KiB; a larger file is a mistake, such as a data file).
inline constexpr int64_t kMaxConfigFileBytes = 1 << 20;

// The text of a config or sweep file (`what` names it: "config file").
// Refused before reading anything: a path that is not a regular file (a
// directory, a FIFO, a device such as /dev/zero) and a file above
// kMaxConfigFileBytes. Errors: NotFound when it cannot be opened.
StatusOr<std::string> ReadConfigText(const std::string& path,
                                     std::string_view what);

// Reads a TOML file (ReadConfigText). Errors: as ReadConfigText, a TOML
// syntax error (with file, line and column), any invalid value or key.
Status ReadTomlFile(const std::string& path, const FieldList& fields);

// Applies one "section.key=value" assignment; the value is parsed by the
// field's type: numbers as written, booleans as true/false, strings as
// written (surrounding double quotes are dropped), number lists as
// "[a, b]" or "a,b".
Status ApplyOverride(std::string_view assignment, const FieldList& fields);

// Applies assignments in order; the first failure is returned.
Status ApplyOverrides(std::span<const std::string> assignments,
                      const FieldList& fields);

// ValidateFields (every current value within its field's range and
// choices) is core's: dsf/core/fields.h.

// The config as TOML, each key preceded by its help as a comment; reading
// the text back gives the same values. `header` lines (may be empty) are
// written first as comments.
std::string WriteToml(const FieldList& fields, std::string_view header = "");

// The keys whose values differ between two texts that WriteToml wrote, in
// the order of `after`, as "seed (0 -> 7)"; a key only one text has shows
// "(absent)" on the other side. Empty when every value is equal (comments
// are ignored).
std::vector<std::string> ChangedKeys(std::string_view before,
                                     std::string_view after);

// A table of every key: dotted key, type, current value, allowed values and
// help, one line each, for `dsf config` and `dsf train --help`.
std::string DescribeFields(const FieldList& fields);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_CONFIG_CONFIG_IO_H_
