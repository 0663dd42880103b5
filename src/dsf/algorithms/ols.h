// Optimistic Linear Support (Algorithm 2): the outer loop of SFOLS and
// RDSFOLS. It decides which task w to train next and keeps the CCS; it knows
// nothing of learners or environments (the experiment driver trains a
// policy for NextWeight() and reports its value vector with AddPolicy).
#ifndef DSF_ALGORITHMS_OLS_H_
#define DSF_ALGORITHMS_OLS_H_

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/fields.h"
#include "dsf/core/status.h"

namespace dsf {

struct OlsConfig {
  int max_iterations = 15;      // policies trained at most (paper: 15 tasks)
  double min_priority = 1e-6;   // ε: corner weights with a lower optimistic
                                // improvement are not queued
  double duplicate_tol = 1e-6;  // a value vector within this (max-norm) of
                                // one in the CCS is a duplicate
  // When a vector joins, drop the CCS vectors it makes obsolete (the SFOLS
  // reference's remove_obsolete_values): those not at the maximum of the
  // CCS, within obsolete_tol, at any visited weight where the new vector
  // is worse than them by more than obsolete_tol. With exact values only
  // vectors the new one ties go; learned ones are noisy, and an
  // overestimated old vector would otherwise keep shaping the corner
  // weights.
  bool remove_obsolete = true;
  double obsolete_tol = 1e-9;
  // The priority of a queued corner weight w_c when the next task is
  // chosen: "optimistic" = its optimistic improvement v̄*(w_c) − v^SMP(w_c)
  // (Algorithm 4, computed when it is queued); "gpi" = GPI-LS (Alegre et
  // al., AAMAS 2023): max_{u∈G} uᵀw_c − v^SMP(w_c), with G the value
  // vectors of the library's (D)GPI policy at every queued weight, set
  // before each pick by SetGpiPriorities. The optimistic bound still
  // decides which corners are queued and dropped.
  std::string priority = "optimistic";
  void Fields(FieldVisitor& v);
};

// A queued corner weight and its priority (optimistic improvement).
struct QueuedWeight {
  std::vector<double> w;
  double priority = 0;
};

// Everything OLS knows, for checkpoints: restoring it continues the loop
// exactly.
struct OlsState {
  int iteration = 0;                           // AddPolicy calls so far
  std::vector<std::vector<double>> vectors;    // CCS value vectors
  std::vector<std::vector<double>> weights;    // weight each was found for
  std::vector<std::vector<double>> visited;    // W: weights trained
  std::vector<double> visited_values;          // best known value at each
  std::vector<QueuedWeight> queue;             // pending, any order
  std::optional<std::vector<double>> pending;  // popped, not yet reported
};

class Ols {
 public:
  // d features; lo/hi [d]: the box bounding any value vector (Algorithm 4).
  Ols(int d, const OlsConfig& config, std::vector<double> lo,
      std::vector<double> hi);
  Ols(int d, const OlsConfig& config, std::vector<double> lo,
      std::vector<double> hi, OlsState state);  // continues state() exactly

  // Pops the highest-priority weight (the simplex corners first, at top
  // priority; ties by lowest index in a deterministic order), or nullopt
  // when the queue is empty or max_iterations policies were added. While a
  // popped weight awaits its AddPolicy (also after a restore), returns that
  // weight again.
  std::optional<std::vector<double>> NextWeight();

  // Reports the value vector [d] of the policy trained for the last popped
  // weight (Algorithm 2, lines 8-17). Returns whether the vector joined the
  // CCS (false for a duplicate or a vector dominated at every corner).
  // REQUIRES: NextWeight returned w and AddPolicy was not called since.
  StatusOr<bool> AddPolicy(std::span<const double> w,
                           std::span<const double> value);

  // GPI-LS (config priority "gpi"): the queued weights whose priority the
  // next pick compares (every queued weight but the simplex corners, which
  // keep their top priority), in queue order; empty while a popped weight
  // awaits its AddPolicy, or when nothing is left to pick.
  std::vector<std::vector<double>> GpiPriorityWeights() const;
  // Sets each of those weights' priority to max_{u∈G} uᵀw_c − v^SMP(w_c),
  // G = gpi_values, one value vector [d] of the library's (D)GPI policy per
  // weight of GpiPriorityWeights(), in its order. A no-op while a popped
  // weight awaits its AddPolicy and once Done(). Errors: a count or size
  // that does not
  // fit, a value that is not finite.
  Status SetGpiPriorities(std::span<const std::vector<double>> gpi_values);

  // True when NextWeight would return nullopt: max_iterations policies
  // added, or the queue empty with no weight pending.
  bool Done() const;
  const OlsState& state() const { return state_; }

 private:
  int d_;
  OlsConfig config_;
  std::vector<double> lo_, hi_;
  OlsState state_;
};

}  // namespace dsf

#endif  // DSF_ALGORITHMS_OLS_H_
