// The geometry of a convex coverage set (docs/design.md §7): corner weights
// (Algorithm 3, Definition 4) by vertex enumeration with cddlib, and the
// linear programs of optimistic improvement (Algorithm 4) and of WCPI's
// worst-case weight (Algorithm 5, line 5) with GLPK. Pure functions of
// value vectors and weights.
#ifndef DSF_ALGORITHMS_CORNER_WEIGHTS_H_
#define DSF_ALGORITHMS_CORNER_WEIGHTS_H_

#include <span>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

// Two weights closer than this in max-norm are one corner.
inline constexpr double kCornerTolerance = 1e-9;

// The weights of the vertices of P = {(w, c) : v_jᵀw − c ≤ 0 ∀j, w ≥ 0,
// Σw = 1} for value vectors v_j [d] (d >= 2), the simplex corners included
// (they are vertices of P). Duplicates (within kCornerTolerance) are merged;
// the order is deterministic (lexicographic). With no vectors the result is
// the simplex corners. Errors: vectors of the wrong dimension, non-finite
// entries, or a cddlib failure (with cddlib's error named).
StatusOr<std::vector<std::vector<double>>> CornerWeights(
    std::span<const std::vector<double>> values, int d);

// max_j v_jᵀw (the SMP value at w, Definition 3). REQUIRES: values non-empty.
double SmpValue(std::span<const std::vector<double>> values,
                std::span<const double> w);

// Algorithm 4's optimistic upper bound on the optimal value at w:
//   max_v wᵀv  s.t.  W_jᵀv ≤ V_j for each visited weight W_j with its best
//   known value V_j, and lo ≤ v ≤ hi (the box that keeps the LP bounded:
//   each feature's range of φ over 1 − γ).
// Errors: dimension mismatches, lo > hi, or a GLPK failure (message names
// GLPK's status). An infeasible LP (inconsistent V_j) is an error, not a
// crash.
StatusOr<double> OptimisticValue(std::span<const double> w,
                                 std::span<const std::vector<double>> weights,
                                 std::span<const double> values,
                                 std::span<const double> lo,
                                 std::span<const double> hi);

// Algorithm 5, line 5: w̄ = argmin over the simplex of max_j v_jᵀw, by one
// LP (min t s.t. v_jᵀw ≤ t ∀j, w ≥ 0, Σw = 1).
struct WorstCase {
  std::vector<double> w;  // [d] the worst-case weight
  double value = 0;       // max_j v_jᵀw̄
};
StatusOr<WorstCase> WorstCaseWeight(std::span<const std::vector<double>> values,
                                    int d);

}  // namespace dsf

#endif  // DSF_ALGORITHMS_CORNER_WEIGHTS_H_
