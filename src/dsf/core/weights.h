// Task weights w on the probability simplex.
#ifndef DSF_CORE_WEIGHTS_H_
#define DSF_CORE_WEIGHTS_H_

#include <span>
#include <string_view>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

// Tolerance on |Σw − 1| for user-given weights.
inline constexpr double kSimplexTolerance = 1e-6;

// One draw from Dirichlet(1, ..., 1): uniform on the (d−1)-simplex.
// REQUIRES: d >= 1.
std::vector<double> SampleDirichlet1(int d, Rng& rng);

// The d unit vectors e_0, ..., e_{d−1} (the extrema of the simplex).
std::vector<std::vector<double>> SimplexCorners(int d);

// OK when w has dimension d, every entry is finite and >= 0, and Σw = 1
// within kSimplexTolerance; otherwise says which condition failed and how to
// fix it.
Status ValidateWeights(std::span<const double> w, int d);

// Parses "0.2,0.3,0.5" into a vector (no simplex check).
StatusOr<std::vector<double>> ParseWeights(std::string_view text);

// Formats w as "0.2,0.3,0.5" with enough digits to round-trip.
std::string FormatWeights(std::span<const double> w);

double Dot(std::span<const double> a, std::span<const double> b);

}  // namespace dsf

#endif  // DSF_CORE_WEIGHTS_H_
