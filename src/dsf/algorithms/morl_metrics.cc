#include "dsf/algorithms/morl_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "dsf/core/check.h"

namespace dsf {
namespace {

double Dot(std::span<const double> a, std::span<const double> b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

double BestUtility(std::span<const std::vector<double>> points,
                   std::span<const double> w) {
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& p : points) best = std::max(best, Dot(w, p));
  return best;
}

void CheckSameDimension(std::span<const std::vector<double>> a,
                        std::span<const std::vector<double>> b) {
  DSF_CHECK(!a.empty());
  DSF_CHECK(!b.empty());
  const size_t d = a.front().size();
  for (const auto& x : a) DSF_CHECK_EQ(x.size(), d);
  for (const auto& x : b) DSF_CHECK_EQ(x.size(), d);
}

// The hypervolume of `points` (each strictly above ref in its first `d`
// coordinates) in those coordinates.
double Slice(std::vector<const double*> points, const double* ref, int d) {
  if (points.empty()) return 0.0;
  if (d == 1) {
    double top = ref[0];
    for (const double* p : points) top = std::max(top, p[0]);
    return top - ref[0];
  }
  const int last = d - 1;
  std::sort(points.begin(), points.end(),
            [last](const double* a, const double* b) { return a[last] > b[last]; });
  double volume = 0;
  std::vector<const double*> above;
  above.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    above.push_back(points[i]);
    const double bottom =
        i + 1 < points.size() ? points[i + 1][last] : ref[last];
    const double height = points[i][last] - bottom;
    if (height > 0) volume += height * Slice(above, ref, last);
  }
  return volume;
}

}  // namespace

StatusOr<double> Hypervolume(std::span<const std::vector<double>> points,
                             std::span<const double> ref) {
  const size_t d = ref.size();
  if (d == 0) {
    return Status::InvalidArgument(
        "hypervolume: the reference point is empty; it needs one value per "
        "objective");
  }
  for (size_t i = 0; i < d; ++i) {
    if (!std::isfinite(ref[i])) {
      return Status::InvalidArgument("hypervolume: reference point entry " +
                                     std::to_string(i) + " is not finite");
    }
  }
  std::vector<const double*> above;
  for (size_t j = 0; j < points.size(); ++j) {
    const std::vector<double>& p = points[j];
    if (p.size() != d) {
      return Status::InvalidArgument(
          "hypervolume: point " + std::to_string(j) + " has " +
          std::to_string(p.size()) + " objectives, the reference point " +
          std::to_string(d));
    }
    bool strictly_above = true;
    for (size_t i = 0; i < d; ++i) {
      if (!std::isfinite(p[i])) {
        return Status::InvalidArgument("hypervolume: point " +
                                       std::to_string(j) +
                                       " has a non-finite entry");
      }
      strictly_above = strictly_above && p[i] > ref[i];
    }
    if (strictly_above) above.push_back(p.data());
  }
  const double n = static_cast<double>(above.size());
  if (std::pow(n, static_cast<double>(d) - 1) > kMaxHypervolumeWork) {
    return Status::InvalidArgument(
        "hypervolume of " + std::to_string(above.size()) + " points in " +
        std::to_string(d) + " objectives refused: exact slicing takes about " +
        "n^(d - 1) steps, more than " + std::to_string(kMaxHypervolumeWork) +
        " (fronts of a few dozen points with d <= 6 are fine)");
  }
  return Slice(std::move(above), ref.data(), static_cast<int>(d));
}

double Sparsity(std::span<const std::vector<double>> points) {
  if (points.size() < 2) return 0.0;
  const size_t d = points.front().size();
  double sum = 0;
  std::vector<double> column(points.size());
  for (size_t i = 0; i < d; ++i) {
    for (size_t j = 0; j < points.size(); ++j) {
      DSF_CHECK_EQ(points[j].size(), d);
      column[j] = points[j][i];
    }
    std::sort(column.begin(), column.end());
    for (size_t j = 1; j < column.size(); ++j) {
      const double gap = column[j] - column[j - 1];
      sum += gap * gap;
    }
  }
  return sum / static_cast<double>(points.size() - 1);
}

double ExpectedUtility(std::span<const std::vector<double>> points,
                       std::span<const std::vector<double>> weights) {
  CheckSameDimension(points, weights);
  double sum = 0;
  for (const auto& w : weights) sum += BestUtility(points, w);
  return sum / static_cast<double>(weights.size());
}

double Igd(std::span<const std::vector<double>> points,
           std::span<const std::vector<double>> reference) {
  CheckSameDimension(points, reference);
  double sum = 0;
  for (const auto& r : reference) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& p : points) {
      double squared = 0;
      for (size_t i = 0; i < r.size(); ++i) {
        squared += (p[i] - r[i]) * (p[i] - r[i]);
      }
      nearest = std::min(nearest, squared);
    }
    sum += std::sqrt(nearest);
  }
  return sum / static_cast<double>(reference.size());
}

double MaxUtilityLoss(std::span<const std::vector<double>> points,
                      std::span<const std::vector<double>> reference,
                      std::span<const std::vector<double>> weights) {
  CheckSameDimension(points, reference);
  CheckSameDimension(points, weights);
  double worst = -std::numeric_limits<double>::infinity();
  for (const auto& w : weights) {
    worst = std::max(worst, BestUtility(reference, w) - BestUtility(points, w));
  }
  return worst;
}

}  // namespace dsf
