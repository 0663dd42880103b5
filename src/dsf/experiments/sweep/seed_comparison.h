// A sweep's numbers over seeds (docs/design.md §9): per group of grid
// points that differ only in `seed`, the mean ± std over seeds of each
// iteration's expected return, SMP value and mean bias; and, where the grid
// has an `algorithm` key, the final-iteration difference of each later
// algorithm from the first (rdsfols − sfols in the main job) in the
// expected return and the mean bias, paired by seed, with a Student t
// confidence interval. The numbers come from summary.csv (SweepSummaryCsv);
// `dsf sweep` prints them (SeedComparisonText) and writes them beside
// summary.csv as comparison.json (SeedComparisonJson).
#ifndef DSF_EXPERIMENTS_SWEEP_SEED_COMPARISON_H_
#define DSF_EXPERIMENTS_SWEEP_SEED_COMPARISON_H_

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/experiments/sweep/sweep.h"

namespace dsf {

// ------------------------------------------------------------- statistics

// Mean and sample standard deviation (divisor n − 1; 0 for n = 1) of the
// values, n of them. REQUIRES: values not empty.
struct MeanStd {
  int n = 0;
  double mean = 0.0;
  double std = 0.0;
};
MeanStd MeanAndStd(std::span<const double> values);

// The p-quantile of Student's t distribution with `dof` degrees of freedom
// (0.975 and 2 dof: 4.30265), from its CDF through the regularized
// incomplete beta function, to 1e-10 relative. REQUIRES: 0 < p < 1,
// dof >= 1.
double StudentTQuantile(double p, int dof);

// The two-sided `level` confidence interval of the mean of the
// differences: mean ± t_{(1+level)/2, n−1} · std / √n (a paired t interval
// when each difference is one seed's). REQUIRES: at least 2 differences,
// 0 < level < 1.
struct TInterval {
  MeanStd differences;
  double level = 0.95;
  double t = 0.0;  // the t quantile used
  double low = 0.0, high = 0.0;
};
TInterval MeanTInterval(std::span<const double> differences,
                        double level = 0.95);

// ------------------------------------------------------------- the sweep

// The summary metrics over seeds, in summary.csv's column names.
inline constexpr const char* kSeedMetrics[] = {"expected_return", "smp_value",
                                               "bias_mean"};
// Those of the final-iteration differences.
inline constexpr const char* kDifferenceMetrics[] = {"expected_return",
                                                     "bias_mean"};

// One iteration of a group: each metric over the seeds that have it. A run
// that stopped before the group's last iteration (OLS ends when its queue
// is empty) keeps its last values, as in the figures of `dsf plot`.
struct SeedIteration {
  int64_t iteration = 0;
  std::vector<MeanStd> metrics;  // one per kSeedMetrics; n = 0 when none
};

// The runs of one combination of the grid's keys other than seed.
struct SeedGroup {
  std::vector<std::string> values;  // one per SeedComparison::keys
  std::vector<std::string> seeds;   // the seeds that have a row
  std::vector<SeedIteration> iterations;
};

// b − a of one metric at each paired seed's final iteration (its last row).
struct SeedDifference {
  std::string metric;                 // one of kDifferenceMetrics
  std::vector<std::string> keys;      // SeedComparison::keys' values of a
  std::string a, b;                   // the two algorithms, b − a
  std::vector<std::string> seeds;     // seeds that both have, in a's order
  std::vector<double> values;         // b − a per seed
  MeanStd differences;                // of values (n = 0 when no pair)
  bool has_interval = false;          // at least 2 pairs
  TInterval interval;                 // 95%, t with n − 1 dof
  double mean_a = 0.0, mean_b = 0.0;  // each side's mean over those seeds
};

struct SeedComparison {
  std::vector<std::string> keys;  // the grid keys other than seed
  std::vector<SeedGroup> groups;  // in summary.csv's order
  std::vector<SeedDifference> differences;
};

// The comparison of a summary.csv of a sweep whose grid has a `seed` key;
// differences when it also has an `algorithm` key of 2 or more values:
// each later value against the first, for each combination of the other
// keys (groups). Errors: the file cannot be read; InvalidArgument when it
// lacks a column or holds a number that does not parse (the message names
// the file and line).
StatusOr<SeedComparison> CompareSeeds(const std::string& summary_csv,
                                      const std::vector<SweepGridKey>& grid);

// Whether the grid has a `seed` key (CompareSeeds' precondition).
bool HasSeedKey(const std::vector<SweepGridKey>& grid);

// The table of groups × iterations (mean ± std, the number of seeds) and
// one block per difference: its mean, its interval and one sentence of
// what the interval says.
std::string SeedComparisonText(const SeedComparison& comparison);

// The same numbers as JSON (comparison.json), full precision.
std::string SeedComparisonJson(const SeedComparison& comparison);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_SWEEP_SEED_COMPARISON_H_
