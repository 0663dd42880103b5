#include "dsf/distributional/fractions.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <string_view>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// Float cumulative softmax sums miss 1 by a few 1e-7.
constexpr double kEndTolerance = 1e-6;

// The config names of the kinds, the one list parsing and printing use.
constexpr std::array<std::pair<std::string_view, FractionKind>, 3>
    kFractionKinds = {{{"fixed", FractionKind::kFixed},
                       {"sampled", FractionKind::kSampled},
                       {"proposed", FractionKind::kProposed}}};

}  // namespace

Fractions FixedFractions(int n) {
  DSF_CHECK_GT(n, 0);
  Fractions f;
  f.tau.resize(n + 1);
  f.tau_hat.resize(n);
  for (int k = 0; k <= n; ++k) f.tau[k] = static_cast<double>(k) / n;
  for (int k = 0; k < n; ++k) f.tau_hat[k] = (2.0 * k + 1.0) / (2.0 * n);
  return f;
}

Fractions SampledFractions(int n, Rng& rng) {
  DSF_CHECK_GT(n, 0);
  Fractions f;
  f.tau.resize(n + 1);
  for (int k = 0; k <= n; ++k) f.tau[k] = static_cast<double>(k) / n;
  // τ̂ ~ U(0, 1) i.i.d., redrawn at 0 so every point is inside (0, 1)
  f.tau_hat.resize(n);
  for (double& t : f.tau_hat) {
    do {
      t = rng.Uniform();
    } while (t == 0.0);
  }
  std::sort(f.tau_hat.begin(), f.tau_hat.end());
  return f;
}

Status ValidateFractionEdges(std::span<const double> tau) {
  if (tau.size() < 2) {
    return Status::InvalidArgument(
        "fraction edges need at least 2 values (0 and 1), got " +
        std::to_string(tau.size()));
  }
  for (size_t k = 0; k < tau.size(); ++k) {
    if (!std::isfinite(tau[k])) {
      return Status::InvalidArgument("fraction edge " + std::to_string(k) +
                                     " is not finite");
    }
  }
  if (std::abs(tau.front()) > kEndTolerance ||
      std::abs(tau.back() - 1.0) > kEndTolerance) {
    std::ostringstream out;
    out << "fraction edges must run from 0 to 1, got " << tau.front() << " ... "
        << tau.back();
    return Status::InvalidArgument(out.str());
  }
  for (size_t k = 0; k + 1 < tau.size(); ++k) {
    if (tau[k + 1] < tau[k]) {
      std::ostringstream out;
      out << "fraction edges must be non-decreasing, but edge " << k + 1 << " ("
          << tau[k + 1] << ") < edge " << k << " (" << tau[k] << ")";
      return Status::InvalidArgument(out.str());
    }
  }
  return Status::Ok();
}

Fractions FractionsFromEdges(std::span<const double> tau) {
  const Status valid = ValidateFractionEdges(tau);
  DSF_CHECK_MSG(valid.ok(), valid.message());
  const size_t n = tau.size() - 1;
  Fractions f;
  f.tau.assign(tau.begin(), tau.end());
  f.tau.front() = 0.0;
  f.tau.back() = 1.0;
  // interior edges may sit within the tolerance outside [0, 1]
  for (double& t : f.tau) t = std::clamp(t, 0.0, 1.0);
  f.tau_hat.resize(n);
  BinMidpoints(f.tau, f.tau_hat);
  return f;
}

void BinMidpoints(std::span<const double> tau, std::span<double> tau_hat) {
  DSF_CHECK_EQ(tau.size(), tau_hat.size() + 1);
  for (size_t k = 0; k < tau_hat.size(); ++k) {
    tau_hat[k] = 0.5 * (tau[k] + tau[k + 1]);
  }
}

StatusOr<FractionKind> ParseFractionKind(std::string_view name) {
  std::string names;
  for (const auto& [kind_name, kind] : kFractionKinds) {
    if (kind_name == name) return kind;
    names += names.empty() ? "" : ", ";
    names += kind_name;
  }
  return Status::InvalidArgument("unknown fraction kind '" + std::string(name) +
                                 "'; choose one of: " + names);
}

std::string FractionKindName(FractionKind kind) {
  for (const auto& [kind_name, k] : kFractionKinds) {
    if (k == kind) return std::string(kind_name);
  }
  DSF_CHECK_MSG(false, "bad FractionKind " << static_cast<int>(kind));
}

}  // namespace dsf
