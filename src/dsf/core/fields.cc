#include "dsf/core/fields.h"

#include <charconv>
#include <cmath>

namespace dsf {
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

// Checks every field of a config; keeps the first failure.
class Validator final : public FieldVisitor {
 public:
  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    Take(CheckFieldNumber(Path(key), value, info));
  }
  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    Take(CheckFieldNumber(Path(key), value, info));
  }
  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    Take(CheckFieldNumber(Path(key), static_cast<double>(value), info));
  }
  void Field(std::string_view key, bool& value, const FieldInfo& info) override {}
  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    Take(CheckFieldString(Path(key), value, info));
  }
  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    Take(CheckFieldNumbers(Path(key), value, info));
  }
  void BeginSection(std::string_view name, std::string_view help) override {
    path_.emplace_back(name);
  }
  void EndSection() override { path_.pop_back(); }

  const Status& status() const { return status_; }

 private:
  std::string Path(std::string_view key) const {
    std::string out;
    for (const std::string& section : path_) out += section + ".";
    return out + std::string(key);
  }
  void Take(const std::optional<std::string>& error) {
    if (error && status_.ok()) status_ = Status::InvalidArgument(*error);
  }

  std::vector<std::string> path_;
  Status status_;
};

}  // namespace

Status ValidateFields(const FieldList& fields) {
  Validator validator;
  fields(validator);
  return validator.status();
}

std::string FieldNumberText(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  // fixed notation for ordinary magnitudes, scientific for tiny and huge
  char buf[64];
  const double ax = std::abs(x);
  const auto format = (ax == 0.0 || (ax >= 1e-4 && ax < 1e15))
                          ? std::chars_format::fixed
                          : std::chars_format::scientific;
  const auto result = std::to_chars(buf, buf + sizeof(buf), x, format);
  return std::string(buf, result.ptr);
}

std::string FieldRangeText(const FieldInfo& info) {
  if (info.min && info.max) {
    return std::string(info.min_exclusive ? "(" : "[") +
           FieldNumberText(*info.min) + ", " + FieldNumberText(*info.max) +
           (info.max_exclusive ? ")" : "]");
  }
  if (info.min) {
    return std::string(info.min_exclusive ? "> " : ">= ") +
           FieldNumberText(*info.min);
  }
  if (info.max) {
    return std::string(info.max_exclusive ? "< " : "<= ") +
           FieldNumberText(*info.max);
  }
  return "";
}

std::optional<std::string> CheckFieldNumber(const std::string& key, double x,
                                            const FieldInfo& info) {
  if (!std::isfinite(x)) {
    return key + " = " + FieldNumberText(x) + " is not a finite number";
  }
  if (!InRange(x, info)) {
    return key + " = " + FieldNumberText(x) + " is out of range; allowed: " +
           FieldRangeText(info);
  }
  return std::nullopt;
}

std::optional<std::string> CheckFieldNumbers(const std::string& key,
                                             const std::vector<double>& xs,
                                             const FieldInfo& info) {
  for (size_t i = 0; i < xs.size(); ++i) {
    auto error =
        CheckFieldNumber(key + "[" + std::to_string(i) + "]", xs[i], info);
    if (error) return error;
  }
  return std::nullopt;
}

std::optional<std::string> CheckFieldString(const std::string& key,
                                            const std::string& s,
                                            const FieldInfo& info) {
  if (info.choices.empty()) return std::nullopt;
  std::string choices;
  for (const std::string& choice : info.choices) {
    if (s == choice) return std::nullopt;
    choices += (choices.empty() ? "" : ", ") + choice;
  }
  return key + " = \"" + s + "\" is not an allowed value; choose one of: " +
         choices;
}

}  // namespace dsf
