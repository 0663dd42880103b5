// The MORL metrics of an outer-loop run (docs/design.md §8) in metrics.csv,
// with the exact learner where the true front is known: Deep Sea Treasure's
// ten points (IGD 0, the hypervolume of the true front) and the chain's
// exact CCS {(1, 0), (0, γ²)} found by OLS over value-iteration optima.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsf/algorithms/morl_metrics.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("dsf_outer_morl_test_" + name + "_" +
                        std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

StatusOr<RunResult> RunShipped(const std::string& config_name,
                               std::vector<std::string> sets,
                               const std::string& out) {
  sets.push_back("out_dir=" + out);
  const char* source = std::getenv("DSF_SOURCE_DIR");
  DSF_ASSIGN_OR_RETURN(
      RunConfig config,
      LoadRunConfig(std::string(source ? source : ".") + "/configs/" +
                        config_name,
                    sets));
  std::ostringstream console;
  RunOptions options;
  options.progress = ProgressStyle::kNone;
  options.console = &console;
  return RunOne(config, options);
}

// metrics.csv as iteration -> key -> value, and the keys of iteration 1 in
// the order written.
struct Metrics {
  std::map<int, std::map<std::string, double>> values;
  std::vector<std::string> first_iteration_keys;
};
Metrics ReadMetricsCsv(const std::string& run_dir) {
  Metrics m;
  std::istringstream lines(*ReadFile(run_dir + "/metrics.csv"));
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::istringstream in(line);
    std::string cell;
    while (std::getline(in, cell, ',')) cells.push_back(cell);
    const int iteration = std::stoi(cells[0]);
    m.values[iteration][cells[2]] = std::stod(cells[3]);
    if (iteration == 1) m.first_iteration_keys.push_back(cells[2]);
  }
  return m;
}

TEST(OuterMorlMetrics, DeepSeaTreasureExactHasIgdZeroAndTheTrueHypervolume) {
  const std::string out = TempDir("dst");
  const auto r = RunShipped("dst_sfols_exact.toml", {}, out);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Metrics m = ReadMetricsCsv(r->run_dir);
  ASSERT_EQ(static_cast<int>(m.values.size()), r->iterations);

  // the new keys come after every key the iteration wrote before them
  const std::vector<std::string>& keys = m.first_iteration_keys;
  ASSERT_GE(keys.size(), 5u);
  const std::vector<std::string> tail(keys.end() - 5, keys.end());
  EXPECT_EQ(tail, (std::vector<std::string>{
                      "eval/eum", "morl/hypervolume", "morl/sparsity",
                      "morl/igd", "morl/max_utility_loss"}));
  EXPECT_EQ(keys.end()[-6], "time/wall_seconds");

  // the true front and its hypervolume from the OLS box's lower corner
  // (0, −100): φ = [treasure, −1 per step] over 1 − γ = 0.01
  std::vector<std::vector<double>> front;
  for (const auto& p : DeepSeaTreasureFront(0.99)) front.push_back({p[0], p[1]});
  const auto true_hv = Hypervolume(front, std::vector<double>{0.0, -100.0});
  ASSERT_TRUE(true_hv.ok());
  // 1843.749157..., the staircase sum of morl_metrics_test.cc's
  // Hypervolume.DeepSeaTreasureFrontEqualsInclusionExclusion
  EXPECT_NEAR(*true_hv, 1843.749157, 1e-6);
  const auto& last = m.values.rbegin()->second;
  // every vector is exact (deterministic world, exact optima): within 1e-6
  EXPECT_NEAR(last.at("morl/igd"), 0.0, 1e-6);
  EXPECT_NEAR(last.at("morl/max_utility_loss"), 0.0, 1e-6);
  EXPECT_NEAR(last.at("morl/hypervolume"), *true_hv, 1e-6 * *true_hv);
  // the hypervolume only grows and IGD only falls as the CCS fills
  double hv = 0, igd = 1e300;
  for (const auto& [k, values] : m.values) {
    EXPECT_GE(values.at("morl/hypervolume"), hv - 1e-9) << k;
    EXPECT_LE(values.at("morl/igd"), igd + 1e-9) << k;
    EXPECT_DOUBLE_EQ(values.at("eval/eum"), values.at("eval/smp_value")) << k;
    hv = values.at("morl/hypervolume");
    igd = values.at("morl/igd");
  }
  // after the first iteration the CCS is one vector: sparsity 0
  EXPECT_DOUBLE_EQ(m.values.begin()->second.at("morl/sparsity"), 0.0);

  // true_front.json holds the ten points for `dsf plot --kind front`
  const auto written =
      nlohmann::json::parse(*ReadFile(r->run_dir + "/true_front.json"));
  EXPECT_EQ(written.at("source"), "deep_sea_treasure_front");
  EXPECT_EQ(written.at("vectors").get<std::vector<std::vector<double>>>(),
            front);
  fs::remove_all(out);
}

TEST(OuterMorlMetrics, ChainExactCcsIsTheTrueFrontOfTheExactLearner) {
  // chain(states=3), γ = 0.9: the CCS of the start is {(1, 0), (0, 0.81)}
  // (envs/tabular/chain.h). From the reference (−1, −1): [−1,1]x[−1,0] and
  // [−1,0]x[−1,0.81] overlapping in [−1,0]x[−1,0]: 2 + 1.81 − 1 = 2.81.
  // Sparsity: gaps 1 and 0.81, (1 + 0.6561) / 1 = 1.6561.
  const std::string out = TempDir("chain");
  const auto r = RunShipped(
      "dst_sfols_exact.toml",
      {"env=chain(states=3)", "eval.hv_reference=[-1, -1]",
       "eval.test_tasks=5"},
      out);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const auto written =
      nlohmann::json::parse(*ReadFile(r->run_dir + "/true_front.json"));
  EXPECT_EQ(written.at("source"), "exact_ccs");
  const auto vectors =
      written.at("vectors").get<std::vector<std::vector<double>>>();
  ASSERT_EQ(vectors.size(), 2u);
  const Metrics m = ReadMetricsCsv(r->run_dir);
  const auto& last = m.values.rbegin()->second;
  EXPECT_NEAR(last.at("morl/hypervolume"), 2.81, 1e-9);
  EXPECT_NEAR(last.at("morl/sparsity"), 1.6561, 1e-9);
  EXPECT_NEAR(last.at("morl/igd"), 0.0, 1e-9);
  EXPECT_NEAR(last.at("morl/max_utility_loss"), 0.0, 1e-9);
  fs::remove_all(out);
}

TEST(OuterMorlMetrics, RefusesAReferencePointOfTheWrongDimension) {
  const std::string out = TempDir("bad_ref");
  const auto r =
      RunShipped("dst_sfols_exact.toml", {"eval.hv_reference=[0, 0, 0]"}, out);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("eval.hv_reference"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("one value per feature"),
            std::string::npos)
      << r.status().message();
  fs::remove_all(out);
}

}  // namespace
}  // namespace dsf
