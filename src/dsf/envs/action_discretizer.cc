#include "dsf/envs/action_discretizer.h"

#include <algorithm>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr long kMaxActions = 1L << 20;

}  // namespace

ActionDiscretizer::ActionDiscretizer(int num_actuators,
                                     std::vector<double> controls)
    : num_actuators_(num_actuators),
      size_(static_cast<int>(controls.size()) / num_actuators),
      controls_(std::move(controls)) {}

StatusOr<ActionDiscretizer> ActionDiscretizer::Grid(int num_actuators,
                                                    int levels) {
  if (num_actuators < 1) {
    return Status::InvalidArgument(
        "an action grid needs at least one actuator, got " +
        std::to_string(num_actuators));
  }
  if (levels < 2) {
    return Status::InvalidArgument(
        "levels must be at least 2 (the values -1 and 1 per actuator), got " +
        std::to_string(levels));
  }

  // levels^num_actuators, stopping as soon as it passes the cap
  long size = 1;
  for (int j = 0; j < num_actuators; ++j) {
    size *= levels;
    if (size > kMaxActions) {
      return Status::InvalidArgument(
          "levels=" + std::to_string(levels) + " with " +
          std::to_string(num_actuators) + " actuators gives more than " +
          std::to_string(kMaxActions) + " actions; use fewer levels");
    }
  }

  // the values of one actuator: level l → −1 + 2l / (levels − 1)
  std::vector<double> values(levels);
  for (int l = 0; l < levels; ++l) {
    values[l] = -1.0 + 2.0 * l / (levels - 1);
  }

  // row i: the digits of i in base `levels`, the last actuator least
  // significant (itertools.product order)
  std::vector<double> controls(size * num_actuators);
  for (long i = 0; i < size; ++i) {
    long rest = i;
    for (int j = num_actuators - 1; j >= 0; --j) {
      controls[i * num_actuators + j] = values[rest % levels];
      rest /= levels;
    }
  }
  return ActionDiscretizer(num_actuators, std::move(controls));
}

StatusOr<ActionDiscretizer> ActionDiscretizer::FromList(
    std::vector<std::vector<double>> controls) {
  if (controls.empty()) {
    return Status::InvalidArgument(
        "an action list needs at least one control vector");
  }
  if (static_cast<long>(controls.size()) > kMaxActions) {
    return Status::InvalidArgument(
        "an action list holds at most " + std::to_string(kMaxActions) +
        " control vectors, got " + std::to_string(controls.size()));
  }
  const size_t num_actuators = controls[0].size();
  if (num_actuators == 0) {
    return Status::InvalidArgument("control vectors need at least one entry");
  }

  // every row the same length with finite entries in [−1, 1]
  std::vector<double> flat;
  flat.reserve(controls.size() * num_actuators);
  for (size_t i = 0; i < controls.size(); ++i) {
    if (controls[i].size() != num_actuators) {
      return Status::InvalidArgument(
          "control vector " + std::to_string(i) + " has " +
          std::to_string(controls[i].size()) +
          " entries, control vector 0 has " + std::to_string(num_actuators));
    }
    for (double u : controls[i]) {
      if (!(u >= -1.0 && u <= 1.0)) {
        return Status::InvalidArgument("control vector " + std::to_string(i) +
                                       " has entry " + std::to_string(u) +
                                       " outside [-1, 1]");
      }
      flat.push_back(u);
    }
  }
  return ActionDiscretizer(static_cast<int>(num_actuators), std::move(flat));
}

std::span<const double> ActionDiscretizer::Control(int index) const {
  DSF_CHECK_GE(index, 0);
  DSF_CHECK_LT(index, size_);
  return std::span<const double>(controls_).subspan(
      static_cast<size_t>(index) * num_actuators_, num_actuators_);
}

int ActionDiscretizer::Index(std::span<const double> control) const {
  if (static_cast<int>(control.size()) != num_actuators_) return -1;
  // a linear scan: exact match of every entry, first row wins
  for (int i = 0; i < size_; ++i) {
    const double* row =
        controls_.data() + static_cast<size_t>(i) * num_actuators_;
    if (std::equal(control.begin(), control.end(), row)) return i;
  }
  return -1;
}

}  // namespace dsf
