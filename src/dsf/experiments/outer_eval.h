// The evaluation side of the outer loops (docs/design.md §7-8), as values in
// and values out: the fixed test tasks, the per-iteration random streams, the
// value vector a new policy reports to OLS / WCPI, the box that bounds the
// optimistic LP, and the bias summary. Internal to experiments/.
#ifndef DSF_EXPERIMENTS_OUTER_EVAL_H_
#define DSF_EXPERIMENTS_OUTER_EVAL_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

// The test tasks of an experiment: n Dirichlet(1) draws [n][d] from
// Rng(test_seed), independent of the run's seed (docs/design.md §8).
std::vector<std::vector<double>> TestTasks(int d, int n, uint64_t test_seed);

// Every random stream of an outer run is a pure function of (seed, stream,
// index), so iteration k draws the same numbers whether the run got there
// in one go or was resumed (no generator state to checkpoint).
enum class Stream : uint64_t {
  kTrain = 1,       // index = iteration: TrainTask's generator
  kValue = 2,       // index = iteration: value-vector episodes of a new policy
  kEvaluation = 3,  // index = test task: the same episodes every iteration,
                    // so evaluations differ only by the library
  kWcpiStart = 4,   // index 0: WCPI's random first weight
  kGpiPriority = 5,  // index = iteration: GPI-LS's episodes at the queued
                     // weights before the pick
};
Rng StreamRng(uint64_t seed, Stream stream, uint64_t index);

// The "predicted" value vector of a policy (docs/design.md §7): at the start
// state, the policy's own risk-adjusted vector for its greedy action,
// averaged over `episodes` resets of env: ψ(s0, a*) with a* = argmax_a
// ψ(s0, a)ᵀw for an SF policy; ρ_φ = RiskAdjustedVector of the sorted
// quantiles at a* = argmax_a φ[D(s0, a)ᵀw] for a DSF policy. Returns [D].
std::vector<double> PredictedValueVector(Environment& env, const Policy& policy,
                                         std::span<const double> w,
                                         const RiskOperator& risk, int episodes,
                                         Rng& rng);

// The "monte_carlo" value vector of a new policy (docs/design.md §7): the
// mean discounted vector return of `episodes` greedy (D)GPI episodes of
// `library` plus `policy` for w. With best_of_own ("monte_carlo_best") the
// new policy's own greedy episodes are run too, from the same draws of
// `rng`, and the vector of the two whose realised value wᵀv is higher is
// returned (ties: the (D)GPI one): both are values of a policy the library
// holds, and a member trained for another task that overestimates a state
// on the new policy's path can turn the (D)GPI episodes onto a path the CCS
// already has. `own` says which was taken.
struct MonteCarloValue {
  std::vector<double> vector;  // [D]
  bool own = false;
};
MonteCarloValue MonteCarloValueVector(Environment& env,
                                      std::span<const Policy* const> library,
                                      const Policy& policy,
                                      std::span<const double> w,
                                      const RiskOperator& risk, int episodes,
                                      bool best_of_own, const Rng& rng);

// A box lo <= v <= hi [D] that holds every value vector (Algorithm 4's LP
// bound): per feature, [min(0, min φ), max(0, max φ)] / (1 − γ). The 0 is
// there because an episode may end at once; for DeepSeaTreasure at γ = 0.99
// it is [0, 2370] x [−100, 0].
struct FeatureBox {
  std::vector<double> lo, hi;  // [D]
};
// From the φ of every outcome of a tabular model.
FeatureBox FeatureBoxFromModel(const TabularModel& model, double gamma);
// From per-feature ranges of φ seen so far (phi_min <= phi_max).
FeatureBox FeatureBoxFromRange(std::span<const double> phi_min,
                               std::span<const double> phi_max, double gamma);

// An environment that records the range of φ over every step it made, for
// environments without a model.
class FeatureRangeEnv final : public Environment {
 public:
  explicit FeatureRangeEnv(Environment& inner);
  const EnvSpec& Spec() const override { return inner_.Spec(); }
  void Reset(Rng& rng, TimeStep* out) override { inner_.Reset(rng, out); }
  void Step(int action, TimeStep* out) override;
  const TabularModel* Model() const override { return inner_.Model(); }

  // Whether any step was made (or Include called); before that the ranges
  // are [0, 0].
  bool seen() const { return seen_; }
  const std::vector<double>& phi_min() const { return phi_min_; }
  const std::vector<double>& phi_max() const { return phi_max_; }
  // Widens the ranges (to restore them from a checkpoint).
  void Include(std::span<const double> phi_min,
               std::span<const double> phi_max);

 private:
  Environment& inner_;
  bool seen_ = false;
  std::vector<double> phi_min_, phi_max_;  // [D]
};

// Mean, median and the 10th / 90th percentiles (linear interpolation
// between order statistics) and the maximum of a non-empty sample.
struct SampleSummary {
  double mean = 0, median = 0, p10 = 0, p90 = 0, max = 0;
};
SampleSummary Summarize(std::vector<double> xs);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_OUTER_EVAL_H_
