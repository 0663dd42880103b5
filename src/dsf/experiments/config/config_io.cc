#include "dsf/experiments/config/config_io.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "dsf/experiments/config/value_text.h"

namespace dsf {
namespace {

using value_text::Join;
using value_text::JoinPath;
using value_text::NumberText;
using value_text::CheckNumber;
using value_text::CheckNumbers;
using value_text::CheckString;
using value_text::CheckInt32;
using value_text::IntegralValue;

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
// Validating current values.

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

StatusOr<std::string> ReadConfigText(const std::string& path,
                                     std::string_view what) {
  const std::string file = std::string(what) + " '" + path + "'";
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    return Status::NotFound("cannot open " + file + ": " +
                            (ec ? ec.message() : "no such file") +
                            "; check the path");
  }
  if (std::filesystem::is_directory(status)) {
    return Status::InvalidArgument(
        file + " is a directory; give a .toml file such as " +
        (what == "sweep file" ? "configs/sweeps/dst_tabular.toml"
                              : "configs/four_room_dsf.toml"));
  }
  if (!std::filesystem::is_regular_file(status)) {
    return Status::InvalidArgument(
        file + " is not a regular file (a FIFO, socket or device such as "
        "/dev/zero, which could block or never end); give a .toml file");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > static_cast<uintmax_t>(kMaxConfigFileBytes)) {
    return Status::InvalidArgument(
        file + " has " + std::to_string(size) + " bytes, more than the " +
        std::to_string(kMaxConfigFileBytes) +
        " a config may have; is it the right file?");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::NotFound("cannot open " + file + ": " +
                            std::strerror(errno) + "; check the path");
  }
  // read at most the limit (the file may have grown since the check)
  std::string text(static_cast<size_t>(kMaxConfigFileBytes) + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) return Status::IoError("cannot read " + file);
  text.resize(static_cast<size_t>(in.gcount()));
  if (text.size() > static_cast<size_t>(kMaxConfigFileBytes)) {
    return Status::InvalidArgument(file + " is larger than the " +
                                   std::to_string(kMaxConfigFileBytes) +
                                   " bytes a config may have");
  }
  return text;
}

Status ReadTomlFile(const std::string& path, const FieldList& fields) {
  DSF_ASSIGN_OR_RETURN(const std::string text,
                       ReadConfigText(path, "config file"));
  return ReadToml(text, path, fields);
}

}  // namespace dsf
