#include "dsf/core/weights.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <string>

#include "dsf/core/check.h"

namespace dsf {

std::vector<double> SampleDirichlet1(int d, Rng& rng) {
  DSF_CHECK_GE(d, 1);
  // normalised i.i.d. Exp(1) draws are Dirichlet(1)
  std::vector<double> w(d);
  double total = 0.0;
  for (double& x : w) {
    do {
      x = -std::log1p(-rng.Uniform());
    } while (x <= 0.0);
    total += x;
  }
  for (double& x : w) x /= total;
  return w;
}

std::vector<std::vector<double>> SimplexCorners(int d) {
  DSF_CHECK_GE(d, 1);
  std::vector<std::vector<double>> corners(d, std::vector<double>(d, 0.0));
  for (int i = 0; i < d; ++i) corners[i][i] = 1.0;
  return corners;
}

Status ValidateWeights(std::span<const double> w, int d) {
  if (static_cast<int>(w.size()) != d) {
    return Status::InvalidArgument(
        "weight vector has " + std::to_string(w.size()) +
        " entries but the environment has " + std::to_string(d) +
        " features; give exactly " + std::to_string(d) + " weights");
  }
  double total = 0.0;
  for (int i = 0; i < d; ++i) {
    if (!std::isfinite(w[i])) {
      return Status::InvalidArgument("weight " + std::to_string(i) +
                                     " is not a finite number");
    }
    if (w[i] < 0.0) {
      std::ostringstream m;
      m << "weight " << i << " is negative (" << w[i]
        << "); weights must be >= 0 and sum to 1";
      return Status::InvalidArgument(m.str());
    }
    total += w[i];
  }
  if (std::abs(total - 1.0) > kSimplexTolerance) {
    std::ostringstream m;
    m.precision(10);
    m << "weights sum to " << total << ", not 1 (tolerance "
      << kSimplexTolerance << "); weights must lie on the simplex";
    return Status::InvalidArgument(m.str());
  }
  return Status::Ok();
}

StatusOr<std::vector<double>> ParseWeights(std::string_view text) {
  std::vector<double> w;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string_view::npos) end = text.size();
    std::string item(text.substr(start, end - start));
    // trim blanks
    const size_t a = item.find_first_not_of(" \t");
    const size_t b = item.find_last_not_of(" \t");
    item = a == std::string::npos ? "" : item.substr(a, b - a + 1);
    double value = 0.0;
    const auto [ptr, ec] =
        std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || ec != std::errc() || ptr != item.data() + item.size()) {
      return Status::InvalidArgument("cannot read '" + item +
                                     "' as a number in weights '" +
                                     std::string(text) +
                                     "'; write them like 0.2,0.3,0.5");
    }
    w.push_back(value);
    start = end + 1;
  }
  return w;
}

std::string FormatWeights(std::span<const double> w) {
  std::ostringstream out;
  out.precision(17);
  for (size_t i = 0; i < w.size(); ++i) out << (i ? "," : "") << w[i];
  return out.str();
}

double Dot(std::span<const double> a, std::span<const double> b) {
  DSF_CHECK_EQ(a.size(), b.size());
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace dsf
