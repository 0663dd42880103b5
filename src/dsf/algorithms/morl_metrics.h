// Standard multi-objective RL metrics of a set of value vectors (a CCS or
// Pareto front approximation), all objectives maximised (docs/design.md §8).
// Pure computations on vectors: no learner, environment or tensor.
//
//   Hypervolume        volume dominated by the front above a reference point
//   Sparsity           morl-baselines' sparsity (PGMORL)
//   ExpectedUtility    EUM: mean over weights of the best linear utility
//   Igd                inverted generational distance to a known front
//   MaxUtilityLoss     max over weights of the utility a known front loses
#ifndef DSF_ALGORITHMS_MORL_METRICS_H_
#define DSF_ALGORITHMS_MORL_METRICS_H_

#include <span>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

// Largest (points)^(d − 1) Hypervolume accepts: its slicing makes about that
// many one-dimensional steps, a second at most; the fronts of dsf's outer
// loops (at most a few dozen points, d <= 6) stay far below it.
inline constexpr double kMaxHypervolumeWork = 1e8;

// Lebesgue measure of ∪_p [ref, p] (the boxes between the reference point
// and each point), exact up to rounding, by slicing along the last
// objective (HSO: Zitzler 2001; While et al. 2006): the points sorted by
// the last coordinate split it into slabs, each the (d − 1)-dimensional
// hypervolume of the points above the slab times its height. A point that
// is not strictly above `ref` in every objective adds nothing. Duplicates
// and dominated points are allowed. Errors: an empty or mismatched `ref`,
// non-finite entries, or n^(d − 1) > kMaxHypervolumeWork for the n points
// above `ref` (refused, naming n and d, rather than running for minutes).
StatusOr<double> Hypervolume(std::span<const std::vector<double>> points,
                             std::span<const double> ref);

// morl-baselines' sparsity (morl_baselines/common/performance_indicators.py,
// `sparsity`, from PGMORL, Xu et al. 2020): for each objective, the points'
// values sorted, the squared gaps between neighbours summed; the sum over
// objectives divided by n − 1. 0 for fewer than two points. Lower is
// denser.
double Sparsity(std::span<const std::vector<double>> points);

// EUM (Zintgraf et al. 2015; morl-baselines' `eum`): the mean over
// `weights` of max_p wᵀp — dsf's "SMP value" averaged over the test tasks.
// REQUIRES: points and weights non-empty, all of one dimension.
double ExpectedUtility(std::span<const std::vector<double>> points,
                       std::span<const std::vector<double>> weights);

// Inverted generational distance (as pymoo's IGD, which morl-baselines
// calls): the mean over the points r of `reference` of the Euclidean
// distance from r to the nearest point of `points`. 0 exactly when every
// reference point is in `points`. REQUIRES: both non-empty, one dimension.
double Igd(std::span<const std::vector<double>> points,
           std::span<const std::vector<double>> reference);

// Maximum utility loss (Alegre et al. 2023; morl-baselines'
// `maximum_utility_loss`): max over `weights` of
// max_r wᵀr − max_p wᵀp, the best linear utility of `reference` (the known
// front) minus that of `points`. With `weights` the corner weights of
// `points` (CornerWeights) it is the maximum over the whole simplex: on
// each region where one p is best, wᵀp is linear and max_r wᵀr convex, so
// their difference is largest at a vertex of the region, a corner weight.
// REQUIRES: all non-empty, one dimension.
double MaxUtilityLoss(std::span<const std::vector<double>> points,
                      std::span<const std::vector<double>> reference,
                      std::span<const std::vector<double>> weights);

}  // namespace dsf

#endif  // DSF_ALGORITHMS_MORL_METRICS_H_
