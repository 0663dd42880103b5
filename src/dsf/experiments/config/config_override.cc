// ApplyOverride: one `--set section.key=value` through the field list.
#include "dsf/experiments/config/config_io.h"

#include <map>
#include <utility>
#include <vector>

#include "dsf/experiments/config/value_text.h"

namespace dsf {
namespace {

using value_text::Trim;
using value_text::Join;
using value_text::JoinPath;
using value_text::CheckNumber;
using value_text::CheckNumbers;
using value_text::CheckString;
using value_text::CheckInt32;
using value_text::ParseDouble;
using value_text::ParseInteger;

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
}  // namespace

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

}  // namespace dsf
