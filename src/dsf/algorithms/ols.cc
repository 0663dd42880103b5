#include "dsf/algorithms/ols.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/core/check.h"
#include "dsf/core/weights.h"

namespace dsf {
namespace {

// A new vector "beats" the SMP value at w' (Algorithm 2, line 10) or improves
// on it (line 9) by this margin, as in the SFOLS reference.
constexpr double kBeatTolerance = 1e-12;

double MaxNormDistance(std::span<const double> a, std::span<const double> b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

bool ContainsNear(std::span<const std::vector<double>> set,
                  std::span<const double> x, double tol) {
  return std::any_of(set.begin(), set.end(), [&](const std::vector<double>& y) {
    return MaxNormDistance(y, x) <= tol;
  });
}

bool AllFinite(std::span<const double> x) {
  return std::all_of(x.begin(), x.end(),
                     [](double v) { return std::isfinite(v); });
}

// Corner weights of a CCS (Algorithm 3); with one feature the simplex is the
// single weight [1].
StatusOr<std::vector<std::vector<double>>> Corners(
    std::span<const std::vector<double>> vectors, int d) {
  if (d == 1) return SimplexCorners(1);
  return CornerWeights(vectors, d);
}

}  // namespace

void OlsConfig::Fields(FieldVisitor& v) {
  v.Field("max_iterations", max_iterations,
          {.help = "policies trained at most (Algorithm 2's iteration limit; "
                   "paper: 15 tasks)",
           .min = 1.0});
  v.Field("min_priority", min_priority,
          {.help = "ε: corner weights whose optimistic improvement "
                   "(Algorithm 4) is at most this are not queued",
           .min = 0.0});
  v.Field("remove_obsolete", remove_obsolete,
          {.help = "when a vector joins the CCS, drop the vectors it makes "
                   "obsolete: not at the CCS maximum at any visited weight "
                   "where the new vector is worse than them (SFOLS "
                   "reference's remove_obsolete_values); the library keeps "
                   "their policies"});
  v.Field("obsolete_tol", obsolete_tol,
          {.help = "tolerance of remove_obsolete's comparisons",
           .min = 0.0});
  v.Field("priority", priority,
          {.help = "priority of a queued corner weight w_c: optimistic = its "
                   "optimistic improvement (Algorithm 4, SFOLS); gpi = "
                   "GPI-LS (Alegre et al. 2023): max over the value vectors "
                   "G of the library's (D)GPI policy at every queued weight "
                   "of uᵀw_c, minus the CCS's best value at w_c, evaluated "
                   "before each pick (eval.episodes episodes per weight)",
           .choices = {"optimistic", "gpi"}});
  v.Field("duplicate_tol", duplicate_tol,
          {.help = "a value vector within this max-norm distance of one in "
                   "the CCS is a duplicate and does not join it",
           .min = 0.0});
}

Ols::Ols(int d, const OlsConfig& config, std::vector<double> lo,
         std::vector<double> hi)
    : d_(d), config_(config), lo_(std::move(lo)), hi_(std::move(hi)) {
  DSF_CHECK_GE(d_, 1);
  DSF_CHECK_EQ(lo_.size(), static_cast<size_t>(d_));
  DSF_CHECK_EQ(hi_.size(), static_cast<size_t>(d_));
  // Lines 2-4: the extrema of the simplex at maximum priority, popped in
  // index order.
  for (std::vector<double>& e : SimplexCorners(d_)) {
    state_.queue.push_back(
        {std::move(e), std::numeric_limits<double>::infinity()});
  }
}

Ols::Ols(int d, const OlsConfig& config, std::vector<double> lo,
         std::vector<double> hi, OlsState state)
    : d_(d),
      config_(config),
      lo_(std::move(lo)),
      hi_(std::move(hi)),
      state_(std::move(state)) {
  DSF_CHECK_GE(d_, 1);
  DSF_CHECK_EQ(lo_.size(), static_cast<size_t>(d_));
  DSF_CHECK_EQ(hi_.size(), static_cast<size_t>(d_));
  DSF_CHECK_EQ(state_.vectors.size(), state_.weights.size());
  DSF_CHECK_EQ(state_.visited.size(), state_.visited_values.size());
}

std::vector<std::vector<double>> Ols::GpiPriorityWeights() const {
  std::vector<std::vector<double>> out;
  if (state_.pending.has_value() || Done()) return out;
  for (const QueuedWeight& q : state_.queue) {
    if (std::isfinite(q.priority)) out.push_back(q.w);
  }
  return out;
}

Status Ols::SetGpiPriorities(std::span<const std::vector<double>> gpi_values) {
  if (state_.pending.has_value() || Done()) return Status::Ok();
  const std::vector<std::vector<double>> weights = GpiPriorityWeights();
  if (gpi_values.size() != weights.size()) {
    return Status::InvalidArgument(
        "OLS: " + std::to_string(gpi_values.size()) +
        " GPI value vectors for " + std::to_string(weights.size()) +
        " queued weights");
  }
  for (const std::vector<double>& u : gpi_values) {
    if (u.size() != static_cast<size_t>(d_) || !AllFinite(u)) {
      return Status::InvalidArgument("OLS: the GPI value vector " +
                                     FormatWeights(u) + " is not " +
                                     std::to_string(d_) + " finite numbers");
    }
  }
  size_t j = 0;
  for (QueuedWeight& q : state_.queue) {
    if (!std::isfinite(q.priority)) continue;
    double best = -std::numeric_limits<double>::infinity();
    for (const std::vector<double>& u : gpi_values) {
      best = std::max(best, Dot(u, q.w));
    }
    q.priority = best - SmpValue(state_.vectors, q.w);
    ++j;
  }
  DSF_CHECK_EQ(j, weights.size());
  return Status::Ok();
}

bool Ols::Done() const {
  if (state_.iteration >= config_.max_iterations) return true;
  return state_.queue.empty() && !state_.pending.has_value();
}

std::optional<std::vector<double>> Ols::NextWeight() {
  // A popped weight not yet reported (e.g. after a restore) is asked again.
  if (state_.pending.has_value()) return state_.pending;
  if (Done()) return std::nullopt;

  // Line 6: the maximum priority; ties go to the earliest queued.
  std::vector<QueuedWeight>& queue = state_.queue;
  size_t best = 0;
  for (size_t i = 1; i < queue.size(); ++i) {
    if (queue[i].priority > queue[best].priority) best = i;
  }
  state_.pending = std::move(queue[best].w);
  queue.erase(queue.begin() + static_cast<std::ptrdiff_t>(best));
  return state_.pending;
}

StatusOr<bool> Ols::AddPolicy(std::span<const double> w,
                              std::span<const double> value) {
  if (w.size() != static_cast<size_t>(d_) ||
      value.size() != static_cast<size_t>(d_)) {
    return Status::InvalidArgument("OLS: weight and value vector must have " +
                                   std::to_string(d_) + " entries; got " +
                                   std::to_string(w.size()) + " and " +
                                   std::to_string(value.size()));
  }
  if (!AllFinite(value)) {
    return Status::InvalidArgument("OLS: the value vector " +
                                   FormatWeights(value) + " is not finite");
  }
  if (!state_.pending.has_value()) {
    return Status::FailedPrecondition(
        "OLS: AddPolicy without a pending weight; call NextWeight first");
  }
  if (MaxNormDistance(*state_.pending, w) > kCornerTolerance) {
    return Status::InvalidArgument(
        "OLS: AddPolicy for w = " + FormatWeights(w) +
        " but the pending weight is " + FormatWeights(*state_.pending));
  }

  // Work on a copy so that a failed solver call leaves the state unchanged.
  OlsState next = state_;
  next.pending.reset();
  ++next.iteration;
  const std::vector<double> v(value.begin(), value.end());

  // Line 8: W ← W ∪ {w}, with the best value known there.
  const std::vector<double> weight(w.begin(), w.end());
  double best_at_w = Dot(v, weight);
  if (!next.vectors.empty()) {
    best_at_w = std::max(best_at_w, SmpValue(next.vectors, weight));
  }
  next.visited.push_back(weight);
  next.visited_values.push_back(best_at_w);

  // Line 9: a duplicate, or a vector that improves the SMP value at no
  // corner weight (so nowhere: the gap is linear on each piece), is not new.
  bool joins = !ContainsNear(next.vectors, v, config_.duplicate_tol);
  if (joins && !next.vectors.empty()) {
    DSF_ASSIGN_OR_RETURN(const std::vector<std::vector<double>> corners,
                         Corners(next.vectors, d_));
    joins = std::any_of(
        corners.begin(), corners.end(), [&](const std::vector<double>& c) {
          return Dot(v, c) > SmpValue(next.vectors, c) + kBeatTolerance;
        });
  }
  if (!joins) {
    state_ = std::move(next);
    return false;
  }

  // Line 10: drop the queued weights the new vector already beats.
  if (!next.vectors.empty()) {
    std::erase_if(next.queue, [&](const QueuedWeight& q) {
      return Dot(v, q.w) >= SmpValue(next.vectors, q.w) - kBeatTolerance;
    });
  }

  // The vectors v makes obsolete: kept only where some visited weight has
  // them at the CCS maximum and v below them there.
  if (config_.remove_obsolete && !next.vectors.empty()) {
    const double tol = config_.obsolete_tol;
    std::vector<std::vector<double>> kept_vectors, kept_weights;
    for (size_t i = 0; i < next.vectors.size(); ++i) {
      const std::vector<double>& u = next.vectors[i];
      const bool needed = std::any_of(
          next.visited.begin(), next.visited.end(),
          [&](const std::vector<double>& wv) {
            const double uw = Dot(u, wv);
            return uw >= SmpValue(next.vectors, wv) - tol &&
                   Dot(v, wv) < uw - tol;
          });
      if (needed) {
        kept_vectors.push_back(u);
        kept_weights.push_back(next.weights[i]);
      }
    }
    next.vectors = std::move(kept_vectors);
    next.weights = std::move(kept_weights);
  }

  // Line 12: D ← D ∪ {v}; the best known value of each visited weight is
  // now the SMP value there.
  next.vectors.push_back(v);
  next.weights.push_back(weight);
  for (size_t j = 0; j < next.visited.size(); ++j) {
    next.visited_values[j] = SmpValue(next.vectors, next.visited[j]);
  }

  // Lines 11, 13-15: queue each new corner weight by its optimistic
  // improvement Δ(w') = v̄*(w') − v^SMP(w') (Algorithm 4).
  DSF_ASSIGN_OR_RETURN(const std::vector<std::vector<double>> corners,
                       Corners(next.vectors, d_));
  for (const std::vector<double>& c : corners) {
    if (ContainsNear(next.visited, c, kCornerTolerance)) continue;
    const bool queued = std::any_of(
        next.queue.begin(), next.queue.end(), [&](const QueuedWeight& q) {
          return MaxNormDistance(q.w, c) <= kCornerTolerance;
        });
    if (queued) continue;
    StatusOr<double> optimistic =
        OptimisticValue(c, next.visited, next.visited_values, lo_, hi_);
    if (!optimistic.ok()) {
      return optimistic.status().WithContext(
          "OLS: optimistic value at corner weight " + FormatWeights(c));
    }
    const double priority = *optimistic - SmpValue(next.vectors, c);
    if (priority > config_.min_priority) next.queue.push_back({c, priority});
  }
  state_ = std::move(next);
  return true;
}

}  // namespace dsf
