#include "dsf/algorithms/wcpi.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/core/check.h"
#include "dsf/core/weights.h"

namespace dsf {
namespace {

double MaxNormDistance(std::span<const double> a, std::span<const double> b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

}  // namespace

void WcpiConfig::Fields(FieldVisitor& v) {
  v.Field("max_iterations", max_iterations,
          {.help = "policies trained at most (Algorithm 5's iteration limit)",
           .min = 1.0});
  v.Field("improvement_tol", improvement_tol,
          {.help = "stop when the worst-case value max_j v_jᵀw̄ gains less "
                   "than this from one policy to the next (Algorithm 5, "
                   "line 8)",
           .min = 0.0});
  v.Field("repeat_tol", repeat_tol,
          {.help = "stop when the next w̄ is within this max-norm distance "
                   "of a weight already trained",
           .min = 0.0});
}

Wcpi::Wcpi(int d, const WcpiConfig& config, Rng& rng) : d_(d), config_(config) {
  DSF_CHECK_GE(d_, 1);
  // Line 1: the first task w̄ ~ Dirichlet(1), uniform on the simplex.
  state_.pending = SampleDirichlet1(d_, rng);
  state_.done = config_.max_iterations <= 0;
}

Wcpi::Wcpi(int d, const WcpiConfig& config, WcpiState state)
    : d_(d), config_(config), state_(std::move(state)) {
  DSF_CHECK_GE(d_, 1);
  DSF_CHECK_EQ(state_.vectors.size(), state_.weights.size());
  DSF_CHECK_EQ(state_.vectors.size(), state_.worst_case_values.size());
  DSF_CHECK_MSG(state_.done || state_.pending.has_value(),
                "a WCPI state that is not done needs its next weight");
}

std::optional<std::vector<double>> Wcpi::NextWeight() {
  if (state_.done) return std::nullopt;
  return state_.pending;
}

Status Wcpi::AddPolicy(std::span<const double> w,
                       std::span<const double> value) {
  if (w.size() != static_cast<size_t>(d_) ||
      value.size() != static_cast<size_t>(d_)) {
    return Status::InvalidArgument("WCPI: weight and value vector must have " +
                                   std::to_string(d_) + " entries; got " +
                                   std::to_string(w.size()) + " and " +
                                   std::to_string(value.size()));
  }
  if (!std::all_of(value.begin(), value.end(),
                   [](double x) { return std::isfinite(x); })) {
    return Status::InvalidArgument("WCPI: the value vector " +
                                   FormatWeights(value) + " is not finite");
  }
  if (state_.done || !state_.pending.has_value()) {
    return Status::FailedPrecondition(
        "WCPI: AddPolicy after the loop finished; check Done() or "
        "NextWeight() first");
  }
  if (MaxNormDistance(*state_.pending, w) > kCornerTolerance) {
    return Status::InvalidArgument(
        "WCPI: AddPolicy for w = " + FormatWeights(w) +
        " but the pending weight is " + FormatWeights(*state_.pending));
  }

  // Lines 3 and 7: D ← D ∪ {v} (on a copy, kept only if the LP succeeds).
  WcpiState next = state_;
  next.vectors.emplace_back(value.begin(), value.end());
  next.weights.emplace_back(w.begin(), w.end());
  ++next.iteration;

  // Line 5: w̄ = argmin_w max_j v_jᵀw, and the worst-case value there.
  StatusOr<WorstCase> worst = WorstCaseWeight(next.vectors, d_);
  if (!worst.ok()) return worst.status().WithContext("WCPI: worst-case LP");
  next.worst_case_values.push_back(worst->value);

  // Line 8: stop when the worst-case value no longer improves, when w̄ was
  // trained already, or at the iteration limit.
  const size_t n = next.worst_case_values.size();
  const bool no_gain =
      n >= 2 && next.worst_case_values[n - 1] - next.worst_case_values[n - 2] <
                    config_.improvement_tol;
  const bool repeat =
      std::any_of(next.weights.begin(), next.weights.end(),
                  [&](const std::vector<double>& u) {
                    return MaxNormDistance(u, worst->w) <= config_.repeat_tol;
                  });
  next.done = no_gain || repeat || next.iteration >= config_.max_iterations;
  if (next.done) {
    next.pending.reset();
  } else {
    next.pending = worst->w;
  }
  state_ = std::move(next);
  return Status::Ok();
}

}  // namespace dsf
