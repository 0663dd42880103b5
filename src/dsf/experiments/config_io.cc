#include "dsf/experiments/config_io.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

#include <toml++/toml.h>

namespace dsf {
namespace {

// ---------------------------------------------------------------------------
// Value text and checks shared by every visitor.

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
                     std::string_view key = "") {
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

bool InRange(double x, const FieldInfo& info) {
  if (info.min && (info.min_exclusive ? x <= *info.min : x < *info.min)) {
    return false;
  }
  if (info.max && (info.max_exclusive ? x >= *info.max : x > *info.max)) {
    return false;
  }
  return true;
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

// ---------------------------------------------------------------------------
// Reading a TOML table.

std::string TomlTypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

class TomlReader final : public FieldVisitor {
 public:
  TomlReader(const toml::table& root, std::string source)
      : source_(std::move(source)) {
    frames_.push_back({&root, {}, {}});
  }

  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    double x = 0.0;
    if (!ReadDouble(*node, Path(key), &x)) return;
    if (auto error = CheckNumber(Path(key), x, info)) return Fail(*node, *error);
    value = x;
  }

  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    int64_t x = 0;
    if (!ReadInteger(*node, Path(key), &x)) return;
    if (auto error = CheckInt32(Path(key), x)) return Fail(*node, *error);
    if (auto error = CheckNumber(Path(key), static_cast<double>(x), info)) {
      return Fail(*node, *error);
    }
    value = static_cast<int>(x);
  }

  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    int64_t x = 0;
    if (!ReadInteger(*node, Path(key), &x)) return;
    if (auto error = CheckNumber(Path(key), static_cast<double>(x), info)) {
      return Fail(*node, *error);
    }
    value = x;
  }

  void Field(std::string_view key, bool& value, const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (!node->is_boolean()) return WrongType(*node, Path(key), "a boolean");
    value = node->as_boolean()->get();
  }

  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (!node->is_string()) return WrongType(*node, Path(key), "a string");
    std::string s = node->as_string()->get();
    if (auto error = CheckString(Path(key), s, info)) return Fail(*node, *error);
    value = std::move(s);
  }

  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const toml::array* array = node->as_array();
    if (array == nullptr) {
      return WrongType(*node, Path(key), "an array of numbers");
    }
    std::vector<double> xs;
    for (size_t i = 0; i < array->size(); ++i) {
      const std::string item_key = Path(key) + "[" + std::to_string(i) + "]";
      double x = 0.0;
      if (!ReadDouble((*array)[i], item_key, &x)) return;
      if (auto error = CheckNumber(item_key, x, info)) {
        return Fail((*array)[i], *error);
      }
      xs.push_back(x);
    }
    value = std::move(xs);
  }

  void BeginSection(std::string_view name, std::string_view help) override {
    const toml::node* node = Find(name);
    Frame frame{nullptr, frames_.back().path, {}};
    frame.path.emplace_back(name);
    if (node != nullptr) {
      frame.table = node->as_table();
      if (frame.table == nullptr) {
        WrongType(*node, JoinPath(frame.path),
                  "a section ([" + JoinPath(frame.path) + "])");
      }
    }
    frames_.push_back(std::move(frame));
  }

  void EndSection() override {
    CheckUnknownKeys(frames_.back());
    frames_.pop_back();
  }

  // Checks the top level and returns the first error.
  Status Finish() {
    CheckUnknownKeys(frames_.front());
    return status_;
  }

 private:
  struct Frame {
    const toml::table* table;        // nullptr when absent from the text
    std::vector<std::string> path;   // section names from the top
    std::vector<std::string> known;  // keys the field list visited
  };

  std::string Path(std::string_view key) const {
    return JoinPath(frames_.back().path, key);
  }

  // The node of `key` in the current section, or nullptr; records the key.
  const toml::node* Find(std::string_view key) {
    Frame& frame = frames_.back();
    frame.known.emplace_back(key);
    if (!status_.ok() || frame.table == nullptr) return nullptr;
    return frame.table->get(key);
  }

  std::string Where(const toml::node& node) const {
    const auto& begin = node.source().begin;
    std::string where = source_;
    if (begin.line > 0) {
      where += ":" + std::to_string(begin.line) + ":" +
               std::to_string(begin.column);
    }
    return where + ": ";
  }

  void Fail(const toml::node& node, const std::string& message) {
    if (status_.ok()) status_ = Status::InvalidArgument(Where(node) + message);
  }

  void WrongType(const toml::node& node, const std::string& key,
                 const std::string& expected) {
    Fail(node, key + " has the wrong type: expected " + expected + ", got " +
                   TomlTypeName(node));
  }

  bool ReadDouble(const toml::node& node, const std::string& key, double* x) {
    if (const auto* i = node.as_integer()) {
      *x = static_cast<double>(i->get());
    } else if (const auto* f = node.as_floating_point()) {
      *x = f->get();
    } else {
      WrongType(node, key, "a number");
      return false;
    }
    return true;
  }

  bool ReadInteger(const toml::node& node, const std::string& key,
                   int64_t* x) {
    if (const auto* i = node.as_integer()) {
      *x = i->get();
      return true;
    }
    if (const auto* f = node.as_floating_point()) {
      if (const auto integral = IntegralValue(f->get())) {
        *x = *integral;
        return true;
      }
      Fail(node, key + " has the wrong type: expected an integer, got the float " +
                     NumberText(f->get()));
      return false;
    }
    WrongType(node, key, "an integer");
    return false;
  }

  void CheckUnknownKeys(const Frame& frame) {
    if (!status_.ok() || frame.table == nullptr) return;
    for (const auto& [key, node] : *frame.table) {
      bool known = false;
      for (const std::string& k : frame.known) known = known || k == key.str();
      if (known) continue;
      const std::string section =
          frame.path.empty() ? "at the top level" : "in [" + JoinPath(frame.path) + "]";
      Fail(node, "unknown key '" + JoinPath(frame.path, key.str()) +
                     "'; valid keys " + section + ": " + Join(frame.known, ", "));
      return;
    }
  }

  std::string source_;
  std::vector<Frame> frames_;
  Status status_;
};

// ---------------------------------------------------------------------------
// Overriding one key.

class Overrider final : public FieldVisitor {
 public:
  Overrider(std::string assignment, std::vector<std::string> target,
            std::string value)
      : assignment_(std::move(assignment)),
        target_(std::move(target)),
        value_(std::move(value)) {}

  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    if (!Matches(key)) return;
    const auto x = ParseDouble(value_);
    if (!x) return Fail("expected a number, got '" + value_ + "'");
    if (auto error = CheckNumber(JoinPath(path_, key), *x, info)) {
      return Fail(*error);
    }
    value = *x;
  }

  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    int64_t x = 0;
    if (!MatchInteger(key, info, &x)) return;
    if (auto error = CheckInt32(JoinPath(path_, key), x)) return Fail(*error);
    value = static_cast<int>(x);
  }

  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    int64_t x = 0;
    if (MatchInteger(key, info, &x)) value = x;
  }

  void Field(std::string_view key, bool& value, const FieldInfo& info) override {
    if (!Matches(key)) return;
    const std::string s = Trim(value_);
    if (s != "true" && s != "false") {
      return Fail("expected true or false, got '" + value_ + "'");
    }
    value = s == "true";
  }

  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    if (!Matches(key)) return;
    std::string s = Trim(value_);
    if (s.size() >= 2 && s.front() == '"' && s.back() == '"') {
      s = s.substr(1, s.size() - 2);
    }
    if (auto error = CheckString(JoinPath(path_, key), s, info)) {
      return Fail(*error);
    }
    value = std::move(s);
  }

  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    if (!Matches(key)) return;
    std::string s = Trim(value_);
    if (s.size() >= 2 && s.front() == '[' && s.back() == ']') {
      s = Trim(std::string_view(s).substr(1, s.size() - 2));
    }
    std::vector<double> xs;
    size_t start = 0;
    while (!s.empty() && start <= s.size()) {
      size_t end = s.find(',', start);
      if (end == std::string::npos) end = s.size();
      const std::string item = Trim(std::string_view(s).substr(start, end - start));
      const auto x = ParseDouble(item);
      if (!x) {
        return Fail("expected a list of numbers such as [0.5, 0.5], got '" +
                    value_ + "' (cannot read '" + item + "')");
      }
      xs.push_back(*x);
      start = end + 1;
    }
    if (auto error = CheckNumbers(JoinPath(path_, key), xs, info)) {
      return Fail(*error);
    }
    value = std::move(xs);
  }

  void BeginSection(std::string_view name, std::string_view help) override {
    Record(name, /*is_section=*/true);
    path_.emplace_back(name);
  }

  void EndSection() override { path_.pop_back(); }

  Status Finish() const {
    if (!status_.ok() || applied_) return status_;
    // find the first component of the target that does not exist
    std::vector<std::string> prefix;
    for (size_t i = 0; i < target_.size(); ++i) {
      const auto it = keys_.find(JoinPath(prefix));
      const std::string name = JoinPath(prefix, target_[i]);
      bool is_section = false, is_field = false;
      std::vector<std::string> valid;
      if (it != keys_.end()) {
        for (const auto& [key, section] : it->second) {
          valid.push_back(key);
          if (key == target_[i]) (section ? is_section : is_field) = true;
        }
      }
      const bool last = i + 1 == target_.size();
      if (last && is_section) {
        return Error("'" + name +
                     "' is a section, not a key; set one of its keys, e.g. " +
                     name + "." + FirstKey(name) + "=...");
      }
      if (!last && is_field) {
        return Error("'" + name + "' is a key, not a section");
      }
      if (!is_section && !is_field) {
        const std::string where =
            prefix.empty() ? "at the top level" : "in [" + JoinPath(prefix) + "]";
        return Error("unknown key '" + name + "'; valid keys " + where + ": " +
                     Join(valid, ", "));
      }
      prefix.push_back(target_[i]);
    }
    return Error("unknown key '" + JoinPath(target_) + "'");
  }

 private:
  // Records `key` in the current section and tells whether it is the target.
  bool Matches(std::string_view key) {
    Record(key, /*is_section=*/false);
    if (!status_.ok() || path_.size() + 1 != target_.size()) return false;
    for (size_t i = 0; i < path_.size(); ++i) {
      if (path_[i] != target_[i]) return false;
    }
    if (target_.back() != key) return false;
    applied_ = true;
    return true;
  }

  bool MatchInteger(std::string_view key, const FieldInfo& info, int64_t* x) {
    if (!Matches(key)) return false;
    const auto parsed = ParseInteger(value_);
    if (!parsed) {
      Fail("expected an integer, got '" + value_ + "'");
      return false;
    }
    if (auto error =
            CheckNumber(JoinPath(path_, key), static_cast<double>(*parsed), info)) {
      Fail(*error);
      return false;
    }
    *x = *parsed;
    return true;
  }

  void Record(std::string_view key, bool is_section) {
    keys_[JoinPath(path_)].emplace_back(std::string(key), is_section);
  }

  std::string FirstKey(const std::string& section) const {
    const auto it = keys_.find(section);
    if (it == keys_.end() || it->second.empty()) return "key";
    return it->second.front().first;
  }

  Status Error(const std::string& message) const {
    return Status::InvalidArgument("--set " + assignment_ + ": " + message);
  }

  void Fail(const std::string& message) {
    if (status_.ok()) status_ = Error(message);
  }

  std::string assignment_;
  std::vector<std::string> target_;  // section names then the key
  std::string value_;
  std::vector<std::string> path_;
  // section path → its keys in visit order, each flagged when a section
  std::map<std::string, std::vector<std::pair<std::string, bool>>> keys_;
  bool applied_ = false;
  Status status_;
};

// ---------------------------------------------------------------------------
// Validating current values.

class Validator final : public FieldVisitor {
 public:
  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    Take(CheckNumber(JoinPath(path_, key), value, info));
  }
  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    Take(CheckNumber(JoinPath(path_, key), value, info));
  }
  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    Take(CheckNumber(JoinPath(path_, key), static_cast<double>(value), info));
  }
  void Field(std::string_view key, bool& value, const FieldInfo& info) override {}
  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    Take(CheckString(JoinPath(path_, key), value, info));
  }
  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    Take(CheckNumbers(JoinPath(path_, key), value, info));
  }
  void BeginSection(std::string_view name, std::string_view help) override {
    path_.emplace_back(name);
  }
  void EndSection() override { path_.pop_back(); }

  const Status& status() const { return status_; }

 private:
  void Take(const std::optional<std::string>& error) {
    if (error && status_.ok()) status_ = Status::InvalidArgument(*error);
  }

  std::vector<std::string> path_;
  Status status_;
};

// ---------------------------------------------------------------------------
// Writing and describing: both collect (key, value text, info) per section.

struct Entry {
  std::string key;
  std::string type;   // "float", "integer", "boolean", "string", "list"
  std::string value;  // TOML text
  std::string help;
  std::string allowed;
};

struct Section {
  std::string name;
  std::string help;
  std::vector<std::string> path;
  std::vector<Entry> entries;
  std::vector<std::unique_ptr<Section>> children;
};

class Collector final : public FieldVisitor {
 public:
  Collector() { stack_.push_back(&root_); }

  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    Add(key, "float", FormatDouble(value), info);
  }
  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    Add(key, "integer", std::to_string(value), info);
  }
  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    Add(key, "integer", std::to_string(value), info);
  }
  void Field(std::string_view key, bool& value, const FieldInfo& info) override {
    Add(key, "boolean", value ? "true" : "false", info);
  }
  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    Add(key, "string", QuoteToml(value), info);
  }
  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    Add(key, "list", FormatList(value), info);
  }
  void BeginSection(std::string_view name, std::string_view help) override {
    auto section = std::make_unique<Section>();
    section->name = std::string(name);
    section->help = std::string(help);
    section->path = stack_.back()->path;
    section->path.emplace_back(name);
    Section* raw = section.get();
    stack_.back()->children.push_back(std::move(section));
    stack_.push_back(raw);
  }
  void EndSection() override { stack_.pop_back(); }

  const Section& root() const { return root_; }

 private:
  void Add(std::string_view key, std::string type, std::string value,
           const FieldInfo& info) {
    stack_.back()->entries.push_back({std::string(key), std::move(type),
                                      std::move(value), std::string(info.help),
                                      AllowedText(info)});
  }

  Section root_;
  std::vector<Section*> stack_;
};

void WriteComment(std::string_view text, std::string* out) {
  std::istringstream lines{std::string(text)};
  std::string line;
  while (std::getline(lines, line)) *out += line.empty() ? "#\n" : "# " + line + "\n";
}

void WriteSection(const Section& section, std::string* out) {
  if (!section.path.empty()) {
    *out += "\n";
    if (!section.help.empty()) WriteComment(section.help, out);
    std::vector<std::string> keys;
    for (const std::string& name : section.path) keys.push_back(TomlKey(name));
    *out += "[" + Join(keys, ".") + "]\n";
  }
  for (const Entry& entry : section.entries) {
    std::string comment = entry.help;
    if (!entry.allowed.empty()) {
      comment += (comment.empty() ? "" : "; ") + std::string("allowed: ") +
                 entry.allowed;
    }
    if (!comment.empty()) WriteComment(comment, out);
    *out += TomlKey(entry.key) + " = " + entry.value + "\n";
  }
  for (const auto& child : section.children) WriteSection(*child, out);
}

void DescribeSection(const Section& section,
                     std::vector<std::vector<std::string>>* rows) {
  if (!section.path.empty()) {
    rows->push_back({"[" + JoinPath(section.path) + "]", "section", "", "",
                     section.help});
  }
  for (const Entry& entry : section.entries) {
    rows->push_back({JoinPath(section.path, entry.key), entry.type, entry.value,
                     entry.allowed, entry.help});
  }
  for (const auto& child : section.children) DescribeSection(*child, rows);
}

}  // namespace

Status ReadToml(std::string_view text, std::string_view source,
                const FieldList& fields) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    return Status::InvalidArgument(
        std::string(source) + ":" + std::to_string(begin.line) + ":" +
        std::to_string(begin.column) + ": TOML syntax error: " +
        std::string(e.description()));
  }
  TomlReader reader(root, std::string(source));
  fields(reader);
  return reader.Finish();
}

Status ReadTomlFile(const std::string& path, const FieldList& fields) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::NotFound("cannot open config file '" + path +
                            "': " + std::strerror(errno) +
                            "; check the path");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    return Status::IoError("cannot read config file '" + path + "'");
  }
  return ReadToml(text.str(), path, fields);
}

Status ApplyOverride(std::string_view assignment, const FieldList& fields) {
  const std::string whole = Trim(assignment);
  const size_t eq = whole.find('=');
  const std::string key = Trim(std::string_view(whole).substr(0, eq));
  if (eq == std::string::npos || key.empty()) {
    return Status::InvalidArgument("--set '" + whole +
                                   "' must be key=value, e.g. train.steps=2000");
  }
  std::vector<std::string> target;
  size_t start = 0;
  while (start <= key.size()) {
    size_t dot = key.find('.', start);
    if (dot == std::string::npos) dot = key.size();
    std::string part = Trim(std::string_view(key).substr(start, dot - start));
    if (part.empty()) {
      return Status::InvalidArgument("--set " + whole + ": key '" + key +
                                     "' has an empty component");
    }
    target.push_back(std::move(part));
    start = dot + 1;
  }
  Overrider overrider(whole, std::move(target), whole.substr(eq + 1));
  fields(overrider);
  return overrider.Finish();
}

Status ApplyOverrides(std::span<const std::string> assignments,
                      const FieldList& fields) {
  for (const std::string& assignment : assignments) {
    DSF_RETURN_IF_ERROR(ApplyOverride(assignment, fields));
  }
  return Status::Ok();
}

Status ValidateFields(const FieldList& fields) {
  Validator validator;
  fields(validator);
  return validator.status();
}

std::string WriteToml(const FieldList& fields, std::string_view header) {
  Collector collector;
  fields(collector);
  std::string out;
  if (!header.empty()) {
    WriteComment(header, &out);
    out += "\n";
  }
  WriteSection(collector.root(), &out);
  return out;
}

std::string DescribeFields(const FieldList& fields) {
  Collector collector;
  fields(collector);
  std::vector<std::vector<std::string>> rows = {
      {"key", "type", "default", "allowed", "meaning"}};
  DescribeSection(collector.root(), &rows);
  // pad every column but the last to its widest cell
  std::vector<size_t> width(5, 0);
  for (const auto& row : rows) {
    for (size_t c = 0; c + 1 < row.size(); ++c) {
      width[c] = std::max(width[c], row[c].size());
    }
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line = "  ";
    for (size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line += std::string(width[c] - row[c].size() + 2, ' ');
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  return out;
}

}  // namespace dsf
