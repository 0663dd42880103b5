// Loading a trained library from a run directory, zero-shot transfer to a
// new task and the evaluation protocol on the saved library, checked against
// Deep Sea Treasure's known front (docs/design.md §4.1), value iteration on the
// model, and the run's own eval.csv.
#include "dsf/experiments/transfer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/agents/native_dsf_policy.h"
#include "dsf/agents/test_util.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

class SavedRunTest : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = (fs::temp_directory_path() /
            ("dsf_transfer_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }

  // Runs a shipped config with overrides, quietly; returns its run dir.
  std::string Train(const std::string& config_name,
                    std::vector<std::string> sets) {
    sets.push_back("out_dir=" + out_);
    auto config = LoadRunConfig(SourceDir() + "/configs/" + config_name, sets);
    EXPECT_TRUE(config.ok()) << config.status().message();
    if (!config.ok()) return "";
    std::ostringstream console;
    RunOptions options;
    options.progress = ProgressStyle::kNone;
    options.console = &console;
    auto result = RunOne(*config, options);
    EXPECT_TRUE(result.ok()) << result.status().message();
    return result.ok() ? result->run_dir : "";
  }

  std::string out_;
};

// max over Deep Sea Treasure's ten front points at γ = 0.99 of vᵀw, with
// v = (T·γ^(n−1), −(1 − γ^n)/(1 − γ)) for treasure T reached in n steps:
// the optimal value of w, since all ten are on the CCS (docs/design.md §4.1).
double DstOptimalValue(const std::vector<double>& w) {
  const int steps[] = {1, 3, 5, 7, 8, 9, 13, 14, 17, 19};
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 10; ++i) {
    const int n = steps[i];
    const double v0 = kDeepSeaTreasures[i].value * std::pow(0.99, n - 1);
    const double v1 = -(1.0 - std::pow(0.99, n)) / 0.01;
    best = std::max(best, w[0] * v0 + w[1] * v1);
  }
  return best;
}

TEST_F(SavedRunTest, TransferOfACompleteExactCcsRealisesTheOptimalValue) {
  // dst_sfols_exact recovers all ten front points (outer_run_test), so GPI
  // over its library is optimal for every w.
  const std::string dir = Train("dst_sfols_exact.toml", {"eval.test_tasks=5"});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  EXPECT_EQ(run->library.size(), 10);
  for (const std::vector<double>& w :
       std::vector<std::vector<double>>{{0.5, 0.5},
                                        {0.9, 0.1},
                                        {0.2, 0.8},
                                        {0.05, 0.95},
                                        {1.0, 0.0},
                                        {0.0, 1.0},
                                        {0.13, 0.87}}) {
    TransferOptions options;
    options.w = w;
    auto t = Transfer(*run, options);
    ASSERT_TRUE(t.ok()) << t.status().message();
    const double expected = DstOptimalValue(w);
    EXPECT_NEAR(t->eval.scalar_return, expected, 1e-9) << w[0];
    ASSERT_TRUE(t->optimal_return.has_value());
    EXPECT_NEAR(*t->optimal_return, expected, 1e-9) << w[0];
    // exact ψ: the prediction is the realised value (Eq. 3 with no error)
    EXPECT_NEAR(t->eval.bias, 0.0, 1e-9) << w[0];
    EXPECT_EQ(t->risk, "neutral");
    EXPECT_EQ(t->eval.episodes, 1);  // the run's eval.episodes
  }
}

TEST_F(SavedRunTest, TransferOfAPartialLibraryKeepsTheGpiGuarantee) {
  // After 2 iterations OLS holds the two corners' policies: treasure 23.7
  // in 19 steps for w = (1, 0), 0.7 in 1 step for (0, 1). For w =
  // (0.5, 0.5) their own values are 0.5·(23.7·0.99^18 − (1 − 0.99^19)/0.01)
  // = 1.19742 and 0.5·(0.7 − 1) = −0.15. With exact ψ the GPI policy does
  // at least as well as every member from every (s, a) (Barreto et al.
  // 2017, Theorem 1), so v̂(s0) = max_a max_i Q_i(s0, a) >= 1.19742 and the
  // realised return >= v̂(s0) (bias <= 0), and no policy beats the
  // optimum, 14.0 in 7 steps: 0.5·(14·0.99^6 − (1 − 0.99^7)/0.01) = 3.19363.
  const std::string dir = Train("dst_sfols_exact.toml",
                                {"eval.test_tasks=5", "ols.max_iterations=2"});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_EQ(run->library.size(), 2);
  TransferOptions options;
  options.w = {0.5, 0.5};
  auto t = Transfer(*run, options);
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_NEAR(*t->optimal_return, 3.19363, 1e-5);
  EXPECT_GE(t->eval.predicted, 1.19742 - 1e-5);
  EXPECT_GE(t->eval.scalar_return, t->eval.predicted - 1e-9);
  EXPECT_LE(t->eval.scalar_return, *t->optimal_return + 1e-9);
  EXPECT_LE(t->eval.bias, 1e-9);
}

TEST_F(SavedRunTest, TransferRejectsBadWeightsAndRisks) {
  const std::string dir = Train("dst_sfols_exact.toml",
                                {"eval.test_tasks=2", "ols.max_iterations=2"});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  const auto error = [&](std::vector<double> w, std::string risk) {
    TransferOptions options;
    options.w = std::move(w);
    options.risk = std::move(risk);
    auto t = Transfer(*run, options);
    EXPECT_FALSE(t.ok());
    return t.ok() ? std::string() : t.status().message();
  };
  EXPECT_NE(error({0.2, 0.3, 0.5}, "").find("--w"), std::string::npos);
  EXPECT_NE(error({0.2, 0.3, 0.5}, "").find("3"), std::string::npos);
  EXPECT_FALSE(error({1.5, -0.5}, "").empty());
  EXPECT_FALSE(error({0.3, 0.3}, "").empty());  // Σw = 0.6
  EXPECT_NE(error({0.5, 0.5}, "nonsense").find("--risk"), std::string::npos);
  // an SF library has no distribution for cvar to act on
  EXPECT_NE(error({0.5, 0.5}, "cvar(0.25)").find("SF policies"),
            std::string::npos);
}

TEST_F(SavedRunTest, TransferActsUnderTheRunsRiskOrTheOneGiven) {
  // A DSF library (tabular DSF) on a random MDP, whose stochastic
  // transitions and features give the return distributions spread.
  // Without --risk it acts under the run's operator. Wang(0.75) and
  // CVaR(0.25) distort towards the lower tail, so each φ[D_i(s0, a)ᵀw] is
  // below the mean and so is the predicted value v̂(s0), a max of them
  // (measured: neutral 2.03, wang 1.62, cvar 1.22 with these settings).
  const std::string dir =
      Train("dst_rdsfols.toml",
            {"env=random_mdp", "train.steps=20000", "ols.max_iterations=2",
             "eval.test_tasks=2", "risk=wang(0.75)",
             "learner.tabular_dsf.lr=0.05", "learner.tabular_dsf.kappa=1",
             "seed=" + std::to_string(testing::TestSeedOffset())});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_GT(run->library.at(0).NumQuantiles(), 0);
  TransferOptions options;
  options.w = {0.3, 0.7};
  options.episodes = 20;
  auto own = Transfer(*run, options);
  options.risk = "neutral";
  auto neutral = Transfer(*run, options);
  options.risk = "cvar(0.25)";
  auto cvar = Transfer(*run, options);
  ASSERT_TRUE(own.ok() && neutral.ok() && cvar.ok());
  EXPECT_EQ(own->risk, "wang(0.75)");
  EXPECT_EQ(neutral->risk, "neutral");
  EXPECT_EQ(cvar->risk, "cvar(0.25)");
  std::printf("predicted: neutral %.4f, wang %.4f, cvar %.4f\n",
              neutral->eval.predicted, own->eval.predicted,
              cvar->eval.predicted);
  EXPECT_LT(own->eval.predicted, neutral->eval.predicted - 0.1);
  EXPECT_LT(cvar->eval.predicted, neutral->eval.predicted - 0.1);
  EXPECT_NEAR(cvar->eval.bias, cvar->eval.predicted - cvar->eval.scalar_return,
              1e-12);
  EXPECT_EQ(cvar->eval.episodes, 20);
}

TEST_F(SavedRunTest, EvaluationReproducesTheLastIterationOfEvalCsv) {
  // A learning learner (tabular SF, policy files read back) on 8 test
  // tasks, 3 iterations: the saved library's evaluation must write the
  // same rows, digit for digit, as the run's last iteration.
  const std::string dir =
      Train("dst_sfols.toml", {"train.steps=20000", "ols.max_iterations=3",
                               "eval.test_tasks=8", "seed=3"});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_EQ(run->iteration, 3);
  auto e = EvaluateSavedRun(*run);
  ASSERT_TRUE(e.ok()) << e.status().message();
  const std::string csv = EvaluationCsv(*e);

  auto eval = ReadFile(dir + "/eval.csv");
  ASSERT_TRUE(eval.ok());
  std::istringstream lines(*eval);
  std::string line, header, expected;
  std::getline(lines, header);
  while (std::getline(lines, line)) {
    if (line.rfind("3,", 0) == 0) expected += line + "\n";
  }
  EXPECT_EQ(std::count(expected.begin(), expected.end(), '\n'), 8);
  EXPECT_EQ(csv, header + "\n" + expected);
}

TEST_F(SavedRunTest, NativeFqfRunIsTransferredAndEvaluatedAsItRan) {
  // DSFDQN with proposed fractions on the native engine (policy files of
  // kind 8, agents/native_dsf_policy.h), a tiny budget: the library reads
  // back as native FQF policies, each evaluated at its proposal for the
  // state; `dsf eval` writes the run's last eval.csv rows digit for digit
  // (the same native evaluation of the same parameters) and `dsf
  // transfer` acts under any operator.
  const std::string dir = Train(
      "dst_rdsfols_deep.toml",
      {"learner.dsfdqn.fractions=proposed", "learner.dsfdqn.engine=native",
       "learner.dsfdqn.num_quantiles=4", "learner.dsfdqn.target_quantiles=4",
       "learner.dsfdqn.eval_quantiles=4",
       "learner.dsfdqn.proposal.num_fractions=4",
       "learner.dsfdqn.network.hidden=16", "learner.dsfdqn.batch_size=16",
       "learner.dsfdqn.learning_starts=100",
       "learner.dsfdqn.replay.capacity=1000", "train.steps=300",
       "ols.max_iterations=2", "eval.test_tasks=3"});
  auto run = LoadSavedRun(dir);
  ASSERT_TRUE(run.ok()) << run.status().message();
  ASSERT_EQ(run->iteration, 2);
  ASSERT_GE(run->library.size(), 1);
  for (int i = 0; i < run->library.size(); ++i) {
    const Policy& member = run->library.at(i);
    EXPECT_NE(dynamic_cast<const NativeDsfPolicy*>(&member), nullptr) << i;
    EXPECT_TRUE(member.FractionsDependOnState()) << i;
    EXPECT_EQ(member.FileKind(), NativeDsfPolicy::kFileKindProposed) << i;
  }
  auto e = EvaluateSavedRun(*run);
  ASSERT_TRUE(e.ok()) << e.status().message();
  auto eval = ReadFile(dir + "/eval.csv");
  ASSERT_TRUE(eval.ok());
  std::istringstream lines(*eval);
  std::string line, header, expected;
  std::getline(lines, header);
  while (std::getline(lines, line)) {
    if (line.rfind("2,", 0) == 0) expected += line + "\n";
  }
  EXPECT_EQ(std::count(expected.begin(), expected.end(), '\n'), 3);
  EXPECT_EQ(EvaluationCsv(*e), header + "\n" + expected);

  TransferOptions options;
  options.w = {0.5, 0.5};
  options.episodes = 1;
  auto neutral = Transfer(*run, options);
  ASSERT_TRUE(neutral.ok()) << neutral.status().message();
  options.risk = "cvar(0.25)";
  auto cvar = Transfer(*run, options);
  ASSERT_TRUE(cvar.ok()) << cvar.status().message();
  EXPECT_EQ(cvar->risk, "cvar(0.25)");
  EXPECT_TRUE(std::isfinite(neutral->eval.predicted));
  EXPECT_TRUE(std::isfinite(cvar->eval.predicted));
  // CVaR(0.25) of each member's D(s0, a)ᵀw is at most its mean
  EXPECT_LE(cvar->eval.predicted, neutral->eval.predicted + 1e-9);
}

TEST_F(SavedRunTest, LoadingSaysWhatIsMissing) {
  const auto message = [](const std::string& dir) {
    auto run = LoadSavedRun(dir);
    EXPECT_FALSE(run.ok()) << dir;
    return run.ok() ? std::string() : run.status().message();
  };
  EXPECT_NE(message(out_ + "/absent").find("is not a directory"),
            std::string::npos);
  fs::create_directories(out_ + "/empty");
  EXPECT_NE(message(out_ + "/empty").find("no config.toml"), std::string::npos);
  const std::string dir = Train("dst_sfols_exact.toml",
                                {"eval.test_tasks=2", "ols.max_iterations=1"});
  fs::remove(dir + "/checkpoint/state.json");
  EXPECT_NE(message(dir).find("holds no checkpoint"), std::string::npos);
}

}  // namespace
}  // namespace dsf
