#include "dsf/envs/tabular/tabular_model.h"

#include <cmath>
#include <string>

namespace dsf {
namespace {

constexpr double kProbabilityTolerance = 1e-9;

std::string Size(size_t n) { return std::to_string(n); }

}  // namespace

Status TabularModel::Validate() const {
  // dimensions
  if (num_states <= 0 || num_actions <= 0 || feature_dim <= 0) {
    return Status::InvalidArgument(
        "tabular model needs num_states, num_actions and feature_dim > 0 "
        "(got " +
        std::to_string(num_states) + ", " + std::to_string(num_actions) + ", " +
        std::to_string(feature_dim) + ")");
  }
  const size_t pairs = static_cast<size_t>(num_states) * num_actions;
  if (initial.size() != static_cast<size_t>(num_states)) {
    return Status::InvalidArgument(
        "initial has " + Size(initial.size()) +
        " entries, expected num_states = " + std::to_string(num_states));
  }
  if (begin.size() != pairs + 1) {
    return Status::InvalidArgument(
        "begin has " + Size(begin.size()) +
        " entries, expected S*A + 1 = " + Size(pairs + 1));
  }
  const size_t outcomes = prob.size();
  if (next.size() != outcomes || terminal.size() != outcomes ||
      phi.size() != outcomes * feature_dim) {
    return Status::InvalidArgument(
        "outcome arrays disagree: prob " + Size(outcomes) + ", next " +
        Size(next.size()) + ", terminal " + Size(terminal.size()) + ", phi " +
        Size(phi.size()) + " (expected prob*feature_dim)");
  }
  if (begin.front() != 0 || begin.back() != static_cast<int>(outcomes)) {
    return Status::InvalidArgument(
        "begin must start at 0 and end at the number of outcomes " +
        Size(outcomes));
  }

  // start distribution
  double initial_total = 0.0;
  for (int s = 0; s < num_states; ++s) {
    if (!(initial[s] >= 0.0) || !std::isfinite(initial[s])) {
      return Status::InvalidArgument("initial[" + std::to_string(s) +
                                     "] is negative or not finite");
    }
    initial_total += initial[s];
  }
  if (std::abs(initial_total - 1.0) > kProbabilityTolerance) {
    return Status::InvalidArgument(
        "initial sums to " + std::to_string(initial_total) + ", expected 1");
  }

  // outcomes of every (s, a)
  for (size_t i = 0; i < pairs; ++i) {
    const auto where = [&] {
      return "(s=" + std::to_string(i / num_actions) +
             ", a=" + std::to_string(i % num_actions) + ")";
    };
    if (begin[i + 1] <= begin[i]) {
      return Status::InvalidArgument(where() + " has no outcomes");
    }
    double total = 0.0;
    for (int o = begin[i]; o < begin[i + 1]; ++o) {
      if (!(prob[o] >= 0.0) || !std::isfinite(prob[o])) {
        return Status::InvalidArgument(where() + " outcome " +
                                       std::to_string(o) +
                                       " has a negative or non-finite prob");
      }
      if (next[o] < 0 || next[o] >= num_states) {
        return Status::InvalidArgument(
            where() + " outcome " + std::to_string(o) + " has next state " +
            std::to_string(next[o]) + " out of range");
      }
      for (int d = 0; d < feature_dim; ++d) {
        if (!std::isfinite(phi[static_cast<size_t>(o) * feature_dim + d])) {
          return Status::InvalidArgument(where() + " outcome " +
                                         std::to_string(o) +
                                         " has a non-finite feature");
        }
      }
      total += prob[o];
    }
    if (std::abs(total - 1.0) > kProbabilityTolerance) {
      return Status::InvalidArgument(where() + " probabilities sum to " +
                                     std::to_string(total) + ", expected 1");
    }
  }
  return Status::Ok();
}

int SampleOutcome(const TabularModel& model, int s, int a, Rng& rng) {
  const int first = model.Begin(s, a);
  const int last = model.End(s, a);
  if (last - first == 1) return first;
  // walk the cumulative probabilities; the last positive outcome absorbs
  // rounding
  const double u = rng.Uniform();
  double acc = 0.0;
  int last_positive = first;
  for (int o = first; o < last; ++o) {
    if (model.prob[o] <= 0.0) continue;
    acc += model.prob[o];
    last_positive = o;
    if (u < acc) return o;
  }
  return last_positive;
}

}  // namespace dsf
