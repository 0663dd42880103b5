#include "dsf/experiments/sweep/seed_comparison.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "dsf/core/check.h"
#include "dsf/core/text_table.h"
#include "dsf/experiments/outputs.h"

namespace dsf {

// ------------------------------------------------------------- statistics

MeanStd MeanAndStd(std::span<const double> values) {
  DSF_CHECK(!values.empty());
  MeanStd out;
  out.n = static_cast<int>(values.size());
  double sum = 0.0;
  for (const double x : values) sum += x;
  out.mean = sum / out.n;
  if (out.n > 1) {
    double squares = 0.0;
    for (const double x : values) squares += (x - out.mean) * (x - out.mean);
    out.std = std::sqrt(squares / (out.n - 1));
  }
  return out;
}

namespace {

// The continued fraction of the regularized incomplete beta function
// (modified Lentz; Numerical Recipes 3rd ed. §6.4, betacf), for
// x < (a + 1) / (a + b + 2), where it converges fast.
double BetaContinuedFraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300;
  constexpr double kEpsilon = 1e-15;
  double c = 1.0;
  double d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 10000; ++m) {
    // the even step d_{2m}, then the odd step d_{2m+1}
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    d = 1.0 + aa * d;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::fabs(step - 1.0) < kEpsilon) break;
  }
  return h;
}

// I_x(a, b), the regularized incomplete beta function.
double RegularizedBeta(double a, double b, double x) {
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
               a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1.0) / (a + b + 2.0)) {
    return front * BetaContinuedFraction(a, b, x) / a;
  }
  return 1.0 - front * BetaContinuedFraction(b, a, 1.0 - x) / b;
}

// P(T <= t) for T ~ Student t with `dof` degrees of freedom, t >= 0.
double StudentTCdf(double t, int dof) {
  const double nu = dof;
  return 1.0 - 0.5 * RegularizedBeta(nu / 2.0, 0.5, nu / (nu + t * t));
}

}  // namespace

double StudentTQuantile(double p, int dof) {
  DSF_CHECK_MSG(p > 0.0 && p < 1.0, "p = " + std::to_string(p));
  DSF_CHECK_GE(dof, 1);
  if (p < 0.5) return -StudentTQuantile(1.0 - p, dof);
  if (p == 0.5) return 0.0;
  // bracket, then bisect the increasing CDF
  double low = 0.0, high = 1.0;
  while (StudentTCdf(high, dof) < p) {
    low = high;
    high *= 2.0;
  }
  for (int i = 0; i < 200 && high - low > 1e-12 * high; ++i) {
    const double mid = 0.5 * (low + high);
    (StudentTCdf(mid, dof) < p ? low : high) = mid;
  }
  return 0.5 * (low + high);
}

TInterval MeanTInterval(std::span<const double> differences, double level) {
  DSF_CHECK_GE(differences.size(), 2u);
  DSF_CHECK_MSG(level > 0.0 && level < 1.0, "level = " + std::to_string(level));
  TInterval out;
  out.differences = MeanAndStd(differences);
  out.level = level;
  out.t = StudentTQuantile(0.5 * (1.0 + level), out.differences.n - 1);
  const double half = out.t * out.differences.std /
                      std::sqrt(static_cast<double>(out.differences.n));
  out.low = out.differences.mean - half;
  out.high = out.differences.mean + half;
  return out;
}

// ------------------------------------------------------------- the sweep

namespace {

constexpr const char* kSeedKey = "seed";
constexpr const char* kAlgorithmKey = "algorithm";

// One run's rows of summary.csv: iteration → metric values (nullopt where
// the cell is empty), in kSeedMetrics' order.
struct RunRows {
  std::vector<std::string> values;  // the non-seed grid keys' values
  std::string seed;
  std::map<int64_t, std::vector<std::optional<double>>> rows;
};

// The run's row in effect at iteration k: its last at or before k.
const std::vector<std::optional<double>>* RowAt(const RunRows& run, int64_t k) {
  auto it = run.rows.upper_bound(k);
  if (it == run.rows.begin()) return nullptr;
  return &std::prev(it)->second;
}

StatusOr<std::vector<RunRows>> ReadRuns(const std::string& path,
                                        const std::vector<std::string>& keys) {
  DSF_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  std::istringstream lines(text);
  std::string line;
  std::vector<RunRows> runs;
  if (!std::getline(lines, line)) return runs;
  const std::vector<std::string> header = SplitCsvLine(line);
  const auto column = [&](const std::string& name) -> StatusOr<int> {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) {
      return Status::InvalidArgument(path + " has no column '" + name +
                                     "'; it is not a summary.csv of this "
                                     "sweep (run the sweep again)");
    }
    return static_cast<int>(it - header.begin());
  };
  DSF_ASSIGN_OR_RETURN(const int run_column, column("run"));
  DSF_ASSIGN_OR_RETURN(const int seed_column, column(kSeedKey));
  DSF_ASSIGN_OR_RETURN(const int iteration_column, column("iteration"));
  std::vector<int> key_columns, metric_columns;
  for (const std::string& key : keys) {
    DSF_ASSIGN_OR_RETURN(const int c, column(key));
    key_columns.push_back(c);
  }
  for (const char* metric : kSeedMetrics) {
    DSF_ASSIGN_OR_RETURN(const int c, column(metric));
    metric_columns.push_back(c);
  }

  std::map<std::string, size_t> index;  // run name → runs position
  for (int number = 2; std::getline(lines, line); ++number) {
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitCsvLine(line);
    const auto bad = [&](const std::string& what) {
      return Status::InvalidArgument(path + ":" + std::to_string(number) +
                                     ": " + what);
    };
    if (f.size() != header.size()) {
      return bad(std::to_string(f.size()) + " fields, the header has " +
                 std::to_string(header.size()));
    }
    const auto number_of = [&](int c) -> StatusOr<std::optional<double>> {
      if (f[c].empty()) return std::optional<double>();
      char* end = nullptr;
      errno = 0;
      const double x = std::strtod(f[c].c_str(), &end);
      if (end == f[c].c_str() || *end != '\0' || errno == ERANGE ||
          !std::isfinite(x)) {
        return bad("'" + header[c] + "' is '" + f[c] + "', not a number");
      }
      return std::optional<double>(x);
    };
    DSF_ASSIGN_OR_RETURN(const std::optional<double> iteration,
                         number_of(iteration_column));
    if (!iteration) return bad("no iteration");
    auto [at, added] = index.try_emplace(f[run_column], runs.size());
    if (added) {
      RunRows run;
      for (const int c : key_columns) run.values.push_back(f[c]);
      run.seed = f[seed_column];
      runs.push_back(std::move(run));
    }
    std::vector<std::optional<double>> metrics;
    for (const int c : metric_columns) {
      DSF_ASSIGN_OR_RETURN(const std::optional<double> x, number_of(c));
      metrics.push_back(x);
    }
    runs[at->second].rows[static_cast<int64_t>(*iteration)] =
        std::move(metrics);
  }
  return runs;
}

// The metric's position in kSeedMetrics.
int MetricIndex(const std::string& metric) {
  for (int i = 0; i < static_cast<int>(std::size(kSeedMetrics)); ++i) {
    if (metric == kSeedMetrics[i]) return i;
  }
  DSF_CHECK_MSG(false, "unknown metric " + metric);
  return -1;
}

}  // namespace

bool HasSeedKey(const std::vector<SweepGridKey>& grid) {
  return std::any_of(grid.begin(), grid.end(),
                     [](const SweepGridKey& k) { return k.key == kSeedKey; });
}

StatusOr<SeedComparison> CompareSeeds(const std::string& summary_csv,
                                      const std::vector<SweepGridKey>& grid) {
  if (!HasSeedKey(grid)) {
    return Status::InvalidArgument(
        "the sweep's grid has no 'seed' key: there is nothing to take "
        "over seeds");
  }
  SeedComparison out;
  const SweepGridKey* algorithms = nullptr;
  for (const SweepGridKey& k : grid) {
    if (k.key == kSeedKey) continue;
    out.keys.push_back(k.key);
    if (k.key == kAlgorithmKey) algorithms = &k;
  }
  DSF_ASSIGN_OR_RETURN(const std::vector<RunRows> runs,
                       ReadRuns(summary_csv, out.keys));

  // the runs of each group, in order of appearance
  std::vector<std::vector<const RunRows*>> members;
  for (const RunRows& run : runs) {
    auto it = std::find_if(
        out.groups.begin(), out.groups.end(),
        [&](const SeedGroup& g) { return g.values == run.values; });
    if (it == out.groups.end()) {
      out.groups.push_back({.values = run.values});
      members.emplace_back();
      it = out.groups.end() - 1;
    }
    it->seeds.push_back(run.seed);
    members[it - out.groups.begin()].push_back(&run);
  }

  // each iteration of a group over its seeds, a stopped run's last row
  // carried on
  for (size_t g = 0; g < out.groups.size(); ++g) {
    std::vector<int64_t> iterations;
    for (const RunRows* run : members[g]) {
      for (const auto& [k, row] : run->rows) iterations.push_back(k);
    }
    std::sort(iterations.begin(), iterations.end());
    iterations.erase(std::unique(iterations.begin(), iterations.end()),
                     iterations.end());
    for (const int64_t k : iterations) {
      SeedIteration it{.iteration = k};
      for (size_t m = 0; m < std::size(kSeedMetrics); ++m) {
        std::vector<double> xs;
        for (const RunRows* run : members[g]) {
          const auto* row = RowAt(*run, k);
          if (row != nullptr && (*row)[m]) xs.push_back(*(*row)[m]);
        }
        it.metrics.push_back(xs.empty() ? MeanStd{} : MeanAndStd(xs));
      }
      out.groups[g].iterations.push_back(std::move(it));
    }
  }

  // each later algorithm against the first, paired by seed at each run's
  // final row
  if (algorithms == nullptr || algorithms->values.size() < 2) return out;
  const size_t algorithm_at =
      std::find(out.keys.begin(), out.keys.end(), kAlgorithmKey) -
      out.keys.begin();
  const std::string& first = algorithms->values[0];
  for (size_t gb = 0; gb < out.groups.size(); ++gb) {
    const std::vector<std::string>& vb = out.groups[gb].values;
    if (vb[algorithm_at] == first) continue;
    std::vector<std::string> va = vb;
    va[algorithm_at] = first;
    size_t ga = 0;
    while (ga < out.groups.size() && out.groups[ga].values != va) ++ga;
    if (ga == out.groups.size()) continue;  // no finished run of `first`
    for (const char* metric : kDifferenceMetrics) {
      const int m = MetricIndex(metric);
      SeedDifference d{
          .metric = metric, .keys = va, .a = first, .b = vb[algorithm_at]};
      std::vector<double> as, bs;
      for (const RunRows* ra : members[ga]) {
        for (const RunRows* rb : members[gb]) {
          if (rb->seed != ra->seed) continue;
          const auto& xa = ra->rows.rbegin()->second[m];
          const auto& xb = rb->rows.rbegin()->second[m];
          if (!xa || !xb) continue;
          d.seeds.push_back(ra->seed);
          d.values.push_back(*xb - *xa);
          as.push_back(*xa);
          bs.push_back(*xb);
        }
      }
      if (!d.values.empty()) {
        d.differences = MeanAndStd(d.values);
        d.mean_a = MeanAndStd(as).mean;
        d.mean_b = MeanAndStd(bs).mean;
      }
      if (d.values.size() >= 2) {
        d.has_interval = true;
        d.interval = MeanTInterval(d.values, 0.95);
      }
      out.differences.push_back(std::move(d));
    }
  }
  return out;
}

namespace {

std::string Format(const char* format, double x) {
  char text[64];
  std::snprintf(text, sizeof(text), format, x);
  return text;
}

// "3.936 ± 0.05213"; "" without values; the mean alone for one seed.
std::string MeanStdText(const MeanStd& s) {
  if (s.n == 0) return "";
  if (s.n == 1) return Format("%.4g", s.mean);
  return Format("%.4g", s.mean) + " ± " + Format("%.2g", s.std);
}

std::string Signed(double x) { return Format("%+.3g", x); }

// Characters of UTF-8 text, as a terminal shows them ("±" and "−" one
// each).
size_t Width(const std::string& text) {
  size_t n = 0;
  for (const char c : text) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}

// Rows as columns aligned by Width, two spaces apart, each line after
// `indent`, no trailing blanks.
std::string Table(const std::vector<std::vector<std::string>>& rows,
                  const std::string& indent) {
  std::vector<size_t> width;
  for (const auto& row : rows) {
    width.resize(std::max(width.size(), row.size()), 0);
    for (size_t c = 0; c < row.size(); ++c) {
      width[c] = std::max(width[c], Width(row[c]));
    }
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line = indent;
    for (size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) {
        line += std::string(width[c] - Width(row[c]) + 2, ' ');
      }
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  return out;
}

std::string MetricName(const std::string& metric) {
  if (metric == "expected_return") return "expected return";
  if (metric == "smp_value") return "SMP value";
  if (metric == "bias_mean") return "mean bias";
  return metric;
}

// What a difference's interval says, in one sentence.
std::string Verdict(const SeedDifference& d) {
  if (!d.has_interval) {
    return "one seed pair: no interval (give the grid 2 or more seeds)";
  }
  const TInterval& ci = d.interval;
  if (ci.low <= 0.0 && ci.high >= 0.0) {
    return "the interval includes 0: no difference shown at this budget";
  }
  const bool higher = ci.low > 0.0;
  std::string text = "the interval excludes 0: " + d.b + "'s " +
                     MetricName(d.metric) + " is " +
                     (higher ? "higher" : "lower") + " than " + d.a + "'s";
  // bias = predicted − realised: below 0 both underestimate
  if (d.metric == "bias_mean" && d.mean_a < 0.0 && d.mean_b < 0.0) {
    text += higher ? " (both underestimate; " + d.b + " less)"
                   : " (both underestimate; " + d.b + " more)";
  }
  return text;
}

}  // namespace

std::string SeedComparisonText(const SeedComparison& c) {
  std::string out;
  // the groups × iterations
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> head = c.keys;
  head.insert(head.end(), {"iteration", "seeds"});
  for (const char* metric : kSeedMetrics) head.push_back(MetricName(metric));
  rows.push_back(head);
  for (const SeedGroup& g : c.groups) {
    for (const SeedIteration& it : g.iterations) {
      std::vector<std::string> row = g.values;
      int seeds = 0;
      for (const MeanStd& m : it.metrics) seeds = std::max(seeds, m.n);
      row.push_back(std::to_string(it.iteration));
      row.push_back(std::to_string(seeds));
      for (const MeanStd& m : it.metrics) row.push_back(MeanStdText(m));
      rows.push_back(std::move(row));
    }
  }
  out +=
      "  over seeds: mean ± std (sample std, n − 1); a run that stopped "
      "early keeps its last iteration\n";
  out += Table(rows, "  ");

  // the differences, one block per pair of algorithms
  for (size_t i = 0; i < c.differences.size();) {
    const SeedDifference& d = c.differences[i];
    std::string where;
    for (size_t k = 0; k < c.keys.size(); ++k) {
      if (c.keys[k] == kAlgorithmKey) continue;
      where += (where.empty() ? "" : ", ") + c.keys[k] + " = " + d.keys[k];
    }
    std::string seeds;
    for (const std::string& s : d.seeds) {
      seeds += (seeds.empty() ? "" : ", ") + s;
    }
    out += "\n  " + d.b + " − " + d.a +
           (where.empty() ? "" : " (" + where + ")") +
           " at the final iteration, paired by seed (" +
           std::to_string(d.values.size()) +
           (d.values.size() == 1 ? " pair" : " pairs") +
           (seeds.empty()
                ? ""
                : (d.seeds.size() == 1 ? ": seed " : ": seeds ") + seeds) +
           ")";
    if (d.has_interval) {
      out += "; 95% CI: Student t, " +
             std::to_string(d.interval.differences.n - 1) +
             " dof (t = " + Format("%.4g", d.interval.t) + ")";
    }
    out += "\n";
    rows.clear();
    for (; i < c.differences.size() && c.differences[i].keys == d.keys &&
           c.differences[i].b == d.b;
         ++i) {
      const SeedDifference& m = c.differences[i];
      if (m.values.empty()) {
        rows.push_back({MetricName(m.metric), "no seed finished both"});
        continue;
      }
      rows.push_back({MetricName(m.metric), Signed(m.differences.mean),
                      m.has_interval ? "[" + Signed(m.interval.low) + ", " +
                                           Signed(m.interval.high) + "]"
                                     : "",
                      Verdict(m)});
    }
    out += Table(rows, "    ");
  }
  return out;
}

std::string SeedComparisonJson(const SeedComparison& c) {
  using nlohmann::json;
  const auto stat = [](const MeanStd& s) {
    return json{{"n", s.n}, {"mean", s.mean}, {"std", s.std}};
  };
  json groups = json::array();
  for (const SeedGroup& g : c.groups) {
    json keys = json::object();
    for (size_t i = 0; i < c.keys.size(); ++i) keys[c.keys[i]] = g.values[i];
    json iterations = json::array();
    for (const SeedIteration& it : g.iterations) {
      json row = {{"iteration", it.iteration}};
      for (size_t m = 0; m < std::size(kSeedMetrics); ++m) {
        row[kSeedMetrics[m]] =
            it.metrics[m].n == 0 ? json(nullptr) : stat(it.metrics[m]);
      }
      iterations.push_back(row);
    }
    groups.push_back(
        {{"keys", keys}, {"seeds", g.seeds}, {"iterations", iterations}});
  }
  json differences = json::array();
  for (const SeedDifference& d : c.differences) {
    json keys = json::object();
    for (size_t i = 0; i < c.keys.size(); ++i) {
      if (c.keys[i] != kAlgorithmKey) keys[c.keys[i]] = d.keys[i];
    }
    json row = {{"metric", d.metric},
                {"difference", d.b + " - " + d.a},
                {"a", d.a},
                {"b", d.b},
                {"keys", keys},
                {"iteration", "final"},
                {"seeds", d.seeds},
                {"values", d.values},
                {"mean_a", d.mean_a},
                {"mean_b", d.mean_b},
                {"verdict", Verdict(d)}};
    if (!d.values.empty()) row["differences"] = stat(d.differences);
    if (d.has_interval) {
      row["ci95"] = {
          {"method", "paired Student t, n - 1 dof"},
          {"dof", d.interval.differences.n - 1},
          {"t", d.interval.t},
          {"low", d.interval.low},
          {"high", d.interval.high},
          {"excludes_zero", d.interval.low > 0.0 || d.interval.high < 0.0}};
    }
    differences.push_back(row);
  }
  const json root = {{"what",
                      "dsf sweep: the metrics over seeds per group "
                      "and iteration, and the final-iteration "
                      "differences paired by seed"},
                     {"std", "sample standard deviation (n - 1)"},
                     {"group_keys", c.keys},
                     {"groups", groups},
                     {"differences", differences}};
  return root.dump(2) + "\n";
}

}  // namespace dsf
