// ActionDiscretizer: a finite set of control vectors for a continuous-control
// environment (docs/design.md §4.2), index ↔ control vector.
//
// Grid order (documented, stable): the product grid of `levels` evenly
// spaced values in [−1, 1] per actuator, in itertools.product order — the
// LAST actuator varies fastest: index = Σ_j l_j · levels^(J−1−j), where l_j
// is actuator j's level (0 → −1, levels−1 → +1). With levels = 3 and two
// actuators: 0 = (−1,−1), 1 = (−1,0), 2 = (−1,1), 3 = (0,−1), ...
#ifndef DSF_ENVS_ACTION_DISCRETIZER_H_
#define DSF_ENVS_ACTION_DISCRETIZER_H_

#include <span>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

class ActionDiscretizer {
 public:
  // levels^num_actuators controls. Errors: num_actuators < 1, levels < 2,
  // or more than 2^20 actions.
  static StatusOr<ActionDiscretizer> Grid(int num_actuators, int levels);
  // An explicit list of control vectors (all the same length, entries in
  // [−1, 1], at least one). Index i is controls[i].
  static StatusOr<ActionDiscretizer> FromList(
      std::vector<std::vector<double>> controls);

  int size() const { return size_; }
  int num_actuators() const { return num_actuators_; }
  // The control vector of an action. REQUIRES: 0 <= index < size().
  std::span<const double> Control(int index) const;
  // The index of a control vector in the set, or −1 when it is not one.
  int Index(std::span<const double> control) const;

 private:
  ActionDiscretizer(int num_actuators, std::vector<double> controls);
  int num_actuators_ = 0;
  int size_ = 0;
  std::vector<double> controls_;  // [size * num_actuators], row-major
};

}  // namespace dsf

#endif  // DSF_ENVS_ACTION_DISCRETIZER_H_
