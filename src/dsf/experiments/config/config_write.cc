// WriteToml and DescribeFields: the field list as TOML text and as a table.
#include "dsf/experiments/config/config_io.h"

#include <memory>
#include <sstream>
#include <utility>
#include <vector>

#include "dsf/core/text_table.h"
#include "dsf/experiments/config/value_text.h"

namespace dsf {
namespace {

using value_text::Join;
using value_text::JoinPath;
using value_text::FormatDouble;
using value_text::FormatList;
using value_text::QuoteToml;
using value_text::TomlKey;
using value_text::AllowedText;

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
  return TextTable(rows);
}

namespace {

// "section.key" -> value text of every key line WriteToml wrote, in order.
std::vector<std::pair<std::string, std::string>> KeyValues(
    std::string_view text) {
  std::vector<std::pair<std::string, std::string>> out;
  std::istringstream lines{std::string(text)};
  std::string line, section;
  while (std::getline(lines, line)) {
    if (line.empty() || line.front() == '#') continue;
    if (line.front() == '[') {
      section = line.substr(1, line.find(']') - 1) + ".";
      continue;
    }
    const size_t eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    out.emplace_back(section + line.substr(0, eq), line.substr(eq + 3));
  }
  return out;
}

}  // namespace

std::vector<std::string> ChangedKeys(std::string_view before,
                                     std::string_view after) {
  const auto old_values = KeyValues(before), new_values = KeyValues(after);
  const auto find = [](const auto& values, const std::string& key)
      -> const std::string* {
    for (const auto& [k, v] : values) {
      if (k == key) return &v;
    }
    return nullptr;
  };
  std::vector<std::string> changed;
  for (const auto& [key, value] : new_values) {
    const std::string* old = find(old_values, key);
    if (old == nullptr || *old != value) {
      changed.push_back(key + " (" + (old ? *old : "(absent)") + " -> " +
                        value + ")");
    }
  }
  for (const auto& [key, value] : old_values) {
    if (find(new_values, key) == nullptr) {
      changed.push_back(key + " (" + value + " -> (absent))");
    }
  }
  return changed;
}

}  // namespace dsf
