// The outer loops end to end on the tabular worlds with the exact learner,
// where the answers are known: Deep Sea Treasure's convex front at γ = 0.99
// (docs/design.md §4.1), V* of FourRoom by value iteration, and the bias
// report's sign and zero (Eq. 3, Theorem 4).
#include "dsf/experiments/outer_run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/agents/test_util.h"
#include "dsf/algorithms/corner_weights.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

std::string TempDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() /
      ("dsf_outer_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

// Runs a shipped config with overrides, quietly.
RunResult RunConfigFile(const std::string& config_name,
                        std::vector<std::string> sets, const std::string& out) {
  sets.push_back("out_dir=" + out);
  auto config = LoadRunConfig(SourceDir() + "/configs/" + config_name, sets);
  EXPECT_TRUE(config.ok()) << config.status().message();
  std::ostringstream console;
  RunOptions options;
  options.progress = ProgressStyle::kNone;
  options.console = &console;
  auto result = RunOne(*config, options);
  EXPECT_TRUE(result.ok()) << result.status().message();
  return result.ok() ? *result : RunResult{};
}

// The ten points of Deep Sea Treasure's discounted front at γ = 0.99:
// (T·γ^(n−1), −(1 − γ^n)/(1 − γ)) for treasure T reached in n steps.
std::vector<std::vector<double>> DstFront() {
  std::vector<std::vector<double>> front;
  for (const auto& p : DeepSeaTreasureFront(0.99)) front.push_back({p[0], p[1]});
  return front;
}

double MaxNorm(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

// eval.csv rows: (iteration, bias) of every (iteration, test task).
std::vector<std::pair<int, double>> EvalBiases(const std::string& run_dir) {
  std::istringstream lines(*ReadFile(run_dir + "/eval.csv"));
  std::string line;
  std::getline(lines, line);  // header
  std::vector<std::string> header;
  {
    std::istringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) header.push_back(cell);
  }
  const size_t bias_col =
      std::find(header.begin(), header.end(), "bias") - header.begin();
  EXPECT_LT(bias_col, header.size());
  std::vector<std::pair<int, double>> rows;
  while (std::getline(lines, line)) {
    std::vector<std::string> cells;
    std::istringstream in(line);
    std::string cell;
    while (std::getline(in, cell, ',')) cells.push_back(cell);
    rows.emplace_back(std::stoi(cells[0]), std::stod(cells[bias_col]));
  }
  return rows;
}

TEST(DstSfolsExact, FindsTheWholeFrontAndEmptiesTheQueue) {
  const std::string out = TempDir("dst_sfols_exact");
  const RunResult r = RunConfigFile("dst_sfols_exact.toml", {}, out);
  ASSERT_FALSE(r.run_dir.empty());

  // ccs.json holds each front point within 1e-6, and nothing else
  const auto ccs = nlohmann::json::parse(*ReadFile(r.run_dir + "/ccs.json"));
  const auto vectors =
      ccs.at("vectors").get<std::vector<std::vector<double>>>();
  EXPECT_EQ(vectors.size(), 10u);
  EXPECT_EQ(ccs.at("weights").size(), vectors.size());
  for (const auto& point : DstFront()) {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& v : vectors) best = std::min(best, MaxNorm(v, point));
    EXPECT_LE(best, 1e-6) << point[0] << ", " << point[1];
  }
  // the summary counts them against the known front
  const auto summary =
      nlohmann::json::parse(*ReadFile(r.run_dir + "/summary.json"));
  EXPECT_EQ(summary.at("front_points").get<int>(), 10);
  EXPECT_EQ(summary.at("front_points_within_1pct").get<int>(), 10);
  EXPECT_EQ(summary.at("front_points_within_2pct").get<int>(), 10);

  // the loop stopped on an empty queue, not on max_iterations
  auto checkpoint = ReadCheckpoint(r.run_dir);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  ASSERT_TRUE(checkpoint->ols.has_value());
  EXPECT_TRUE(checkpoint->ols->queue.empty());
  EXPECT_LT(r.iterations, r.resolved.ols.max_iterations);
  EXPECT_EQ(checkpoint->iteration, r.iterations);
  fs::remove_all(out);
}

TEST(DstSfolsExact, BiasIsNeverPositiveAndZeroOnceTheCcsIsComplete) {
  const std::string out = TempDir("dst_bias");
  const RunResult r = RunConfigFile("dst_sfols_exact.toml", {}, out);
  ASSERT_FALSE(r.run_dir.empty());
  const auto rows = EvalBiases(r.run_dir);
  ASSERT_EQ(rows.size(), static_cast<size_t>(r.iterations) * 60);
  // GPI acts on a lower bound of the optimum (Eq. 3): v̂ <= realised
  for (const auto& [iteration, bias] : rows) {
    EXPECT_LE(bias, 1e-6) << "iteration " << iteration;
  }
  // a complete CCS makes GPI optimal (Theorem 4): v̂ = realised
  for (const auto& [iteration, bias] : rows) {
    if (iteration == r.iterations) {
      EXPECT_LE(std::abs(bias), 1e-6)
          << "test task row of iteration " << iteration;
    }
  }
  // and some earlier iteration underestimated (the check is not vacuous)
  EXPECT_LT(
      std::min_element(rows.begin(), rows.end(),
                       [](auto& a, auto& b) { return a.second < b.second; })
          ->second,
      -1e-3);
  fs::remove_all(out);
}

TEST(DstDgpiWcpiExact, EndsNoWorseThanTheBestSingleVectorWorstCase) {
  const std::string out = TempDir("dst_wcpi");
  const RunResult r = RunConfigFile("dst_dgpi_wcpi_exact.toml", {}, out);
  ASSERT_FALSE(r.run_dir.empty());
  ASSERT_FALSE(r.ccs_vectors.empty());
  // worst case of the library: min over the simplex of max_j v_jᵀw
  auto worst = WorstCaseWeight(r.ccs_vectors, 2);
  ASSERT_TRUE(worst.ok()) << worst.status().message();
  // best single front point: max_v min_w vᵀw = max_v min(v_0, v_1) = −1,
  // the nearest treasure (0.7, −1)
  double best_single = -std::numeric_limits<double>::infinity();
  for (const auto& v : DstFront()) {
    best_single = std::max(best_single, std::min(v[0], v[1]));
  }
  EXPECT_DOUBLE_EQ(best_single, -1.0);
  EXPECT_GE(worst->value, best_single - 1e-9);
  fs::remove_all(out);
}

TEST(FourRoomSfolsExact, EveryVectorIsTheExactOptimumOfItsWeight) {
  // the real config runs 100 iterations to its empty queue; the first 4
  // cover the simplex corners and one interior corner
  const std::string out = TempDir("four_room");
  const RunResult r =
      RunConfigFile("four_room_sfols_exact.toml",
                    {"ols.max_iterations=4", "eval.test_tasks=3"}, out);
  ASSERT_FALSE(r.run_dir.empty());
  ASSERT_GE(r.ccs_vectors.size(), 3u);
  const auto world = FourRoomWorld::Shared();
  const TabularModel* model = world->model().get();
  for (size_t i = 0; i < r.ccs_vectors.size(); ++i) {
    const std::vector<double>& w = r.ccs_weights[i];
    const OptimalSolution best = SolveOptimal(*model, w, 0.95);
    const std::vector<double> psi0 = InitialPsi(
        *model, TabularPolicy::Deterministic(best.policy, model->num_actions),
        best.psi);
    EXPECT_NEAR(Dot(w, r.ccs_vectors[i]), Dot(w, psi0), 1e-6)
        << "w = " << FormatWeights(w);
    EXPECT_LE(MaxNorm(r.ccs_vectors[i], psi0), 1e-6)
        << "w = " << FormatWeights(w);
  }
  // the true front of the MORL metrics is the whole exact CCS, found before
  // the run by the same OLS: 36 vectors (42 before ols.remove_obsolete drops
  // those no corner weight needs), whose best value at each of the run's
  // weights is the run's optimal one
  const auto front =
      nlohmann::json::parse(*ReadFile(r.run_dir + "/true_front.json"));
  EXPECT_EQ(front.at("source"), "exact_ccs");
  const auto vectors =
      front.at("vectors").get<std::vector<std::vector<double>>>();
  EXPECT_EQ(vectors.size(), 36u);
  for (size_t i = 0; i < r.ccs_vectors.size(); ++i) {
    const std::vector<double>& w = r.ccs_weights[i];
    double best = -std::numeric_limits<double>::infinity();
    for (const auto& t : vectors) best = std::max(best, Dot(w, t));
    EXPECT_NEAR(best, Dot(w, r.ccs_vectors[i]), 1e-9)
        << "w = " << FormatWeights(w);
  }
  fs::remove_all(out);
}

// The run's seed override: the config's seed 0 plus DSF_TEST_SEED_OFFSET.
std::string TrainSeed() {
  return "seed=" + std::to_string(testing::TestSeedOffset());
}

// How many of the ten front points some vector matches within 1% in every
// component (the acceptance tolerance for learned SFs).
int FrontPointsWithinOnePercent(const std::vector<std::vector<double>>& ccs) {
  return DeepSeaTreasureFrontPointsWithin(ccs, 0.99, 0.01);
}

TEST(DstSfols, TabularSfRecoversAtLeastNineFrontPoints) {
  // the shipped budget: about 1 s, all ten points for seeds 0-5 (tabular,
  // no BLAS: the same under every OpenBLAS and ATen kernel)
  const std::string out = TempDir("dst_sfols");
  const RunResult r =
      RunConfigFile("dst_sfols.toml", {"eval.test_tasks=5", TrainSeed()}, out);
  const int within = FrontPointsWithinOnePercent(r.ccs_vectors);
  std::printf("front points within 1%% error: %d of 10\n", within);
  EXPECT_GE(within, 9);
  fs::remove_all(out);
}

TEST(DstRdsfols, TabularDsfRecoversAtLeastNineFrontPoints) {
  // the shipped budget: about 12 s on one core, all ten points for seeds
  // 0-2 (tabular, no BLAS: the same under every OpenBLAS and ATen kernel)
  const std::string out = TempDir("dst_rdsfols");
  const RunResult r = RunConfigFile("dst_rdsfols.toml",
                                    {"eval.test_tasks=5", TrainSeed()}, out);
  const int within = FrontPointsWithinOnePercent(r.ccs_vectors);
  std::printf("front points within 1%% error: %d of 10\n", within);
  EXPECT_GE(within, 9);
  fs::remove_all(out);
}

TEST(DstRdsfolsDeep, ShippedConfigRunsEndToEndAtATinyBudget) {
  // the shipped deep config with 2 iterations of 300 steps: DSFDQN on the
  // one-hot cells runs through OLS, and the summary counts the front (the
  // budget recovers nothing to speak of; the shipped one is measured in the
  // config's comments)
  const std::string out = TempDir("dst_rdsfols_deep");
  const RunResult r = RunConfigFile(
      "dst_rdsfols_deep.toml",
      {"train.steps=300", "learner.dsfdqn.learning_starts=100",
       "learner.dsfdqn.replay.capacity=1000",
       "ols.max_iterations=2", "eval.test_tasks=2"},
      out);
  ASSERT_FALSE(r.run_dir.empty());
  EXPECT_EQ(r.iterations, 2);
  EXPECT_EQ(r.resolved.learner.kind, "dsfdqn");
  const auto summary =
      nlohmann::json::parse(*ReadFile(r.run_dir + "/summary.json"));
  EXPECT_EQ(summary.at("front_points").get<int>(), 10);
  const int within = summary.at("front_points_within_2pct").get<int>();
  EXPECT_GE(within, 0);
  EXPECT_LE(within, static_cast<int>(r.ccs_vectors.size()));
  fs::remove_all(out);
}

}  // namespace
}  // namespace dsf
