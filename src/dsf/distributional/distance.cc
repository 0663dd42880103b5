#include "dsf/distributional/distance.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "dsf/core/check.h"

namespace dsf {
namespace {

void CheckRepresentation(std::span<const double> z,
                         std::span<const double> tau) {
  DSF_CHECK_GT(z.size(), 0u);
  DSF_CHECK_EQ(tau.size(), z.size() + 1);
  DSF_CHECK_EQ(tau.front(), 0.0);
  DSF_CHECK_EQ(tau.back(), 1.0);
  DSF_CHECK_MSG(std::is_sorted(z.begin(), z.end()),
                "quantile values must be sorted (see SortQuantiles)");
  DSF_CHECK_MSG(std::is_sorted(tau.begin(), tau.end()),
                "bin edges must be non-decreasing");
}

}  // namespace

double Wasserstein1(std::span<const double> z1, std::span<const double> tau1,
                    std::span<const double> z2, std::span<const double> tau2) {
  CheckRepresentation(z1, tau1);
  CheckRepresentation(z2, tau2);

  // walk the merged edges: on [u, next) both quantile functions are constant
  double distance = 0.0;
  double u = 0.0;
  size_t a = 0;
  size_t b = 0;
  while (a < z1.size() && b < z2.size()) {
    const double next = std::min(tau1[a + 1], tau2[b + 1]);
    distance += (next - u) * std::abs(z1[a] - z2[b]);
    u = next;
    if (tau1[a + 1] == next) ++a;
    if (tau2[b + 1] == next) ++b;
  }
  return distance;
}

double Wasserstein1ToSamples(std::span<const double> z,
                             std::span<const double> tau,
                             std::span<const double> samples) {
  DSF_CHECK_GT(samples.size(), 0u);
  // the empirical quantile function: sorted samples on edges j/S
  std::vector<double> sorted(samples.begin(), samples.end());
  std::sort(sorted.begin(), sorted.end());
  const size_t s = sorted.size();
  std::vector<double> edges(s + 1);
  for (size_t j = 0; j <= s; ++j) {
    edges[j] = static_cast<double>(j) / static_cast<double>(s);
  }
  return Wasserstein1(z, tau, sorted, edges);
}

}  // namespace dsf
