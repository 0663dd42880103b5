#include "dsf/experiments/run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("dsf_run_test_" + name + "_" +
                        std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

// A small stochastic MDP, quick to learn on.
RunConfig SmallRun(const std::string& out_dir) {
  RunConfig c;
  c.env = "random_mdp(states=10,actions=2,features=2,seed=3)";
  c.w = {0.7, 0.3};
  c.out_dir = out_dir;
  c.learner.kind = "tabular_dsf";
  c.learner.tabular_dsf.num_quantiles = 4;
  c.train.steps = 1000;
  c.train.log_every = 250;
  c.eval.episodes = 3;
  c.eval.eval_every = 500;
  return c;
}

RunOptions Quiet(std::ostream* console) {
  RunOptions options;
  options.progress = ProgressStyle::kPlain;
  options.console = console;
  return options;
}

TEST(RunOne, WritesConfigMetricsEvalLogAndSummary) {
  const std::string out = TempDir("outputs");
  std::ostringstream console;
  auto r = RunOne(SmallRun(out), Quiet(&console));
  ASSERT_TRUE(r.ok()) << r.status().message();
  const std::string dir = out + "/random_mdp_states_10_actions_2_features_2_seed_3__tabular_dsf__neutral__seed0";
  EXPECT_EQ(r->run_dir, dir);

  // the resolved config reads back, with the environment's γ filled in
  RunConfig back;
  ASSERT_TRUE(ReadTomlFile(dir + "/config.toml", FieldsOf(back)).ok());
  EXPECT_EQ(back.env, SmallRun(out).env);
  EXPECT_EQ(back.gamma, r->resolved.gamma);
  EXPECT_GE(back.gamma, 0.0);
  EXPECT_EQ(back.train.steps, 1000);

  // metrics: progress at 250, 500, 750, 1000; evaluations at 500 and 1000
  const std::string metrics = *ReadFile(dir + "/metrics.csv");
  EXPECT_EQ(metrics.rfind("iteration,step,key,value\n", 0), 0u);
  EXPECT_TRUE(Contains(metrics, "0,250,train/steps_per_second,"));
  EXPECT_TRUE(Contains(metrics, "0,500,eval/return,"));
  EXPECT_TRUE(Contains(metrics, "0,1000,eval/return,"));
  EXPECT_TRUE(Contains(metrics, "0,1000,eval/bias,"));
  EXPECT_TRUE(Contains(metrics, "0,1000,eval/return_1,"));
  EXPECT_TRUE(Contains(metrics, "0,1000,train/mean_episode_return,"));
  const std::string eval = *ReadFile(dir + "/eval.csv");
  EXPECT_TRUE(Contains(eval, "iteration,step,w_0,w_1,return,"
                             "undiscounted_return,predicted,bias,episodes\n"
                             "0,500,0.7,0.3,"));
  EXPECT_TRUE(Contains(eval, "\n0,1000,0.7,0.3,"));

  // the log holds what the console showed
  const std::string log = *ReadFile(dir + "/log.txt");
  EXPECT_TRUE(Contains(log, "train step 250/1000"));
  EXPECT_TRUE(Contains(log, "eval  step 1000"));
  EXPECT_TRUE(Contains(console.str(), "bias"));
  EXPECT_TRUE(Contains(console.str(), dir));

  // the summary agrees with the returned result
  const auto summary = nlohmann::json::parse(*ReadFile(dir + "/summary.json"));
  EXPECT_DOUBLE_EQ(summary["eval"]["return"].get<double>(),
                   r->final_eval.scalar_return);
  EXPECT_EQ(summary["train"]["steps"].get<int64_t>(), 1000);
  fs::remove_all(out);
}

TEST(RunOne, RefusesToMixRunsUnlessOverwriting) {
  const std::string out = TempDir("twice");
  std::ostringstream console;
  ASSERT_TRUE(RunOne(SmallRun(out), Quiet(&console)).ok());
  auto again = RunOne(SmallRun(out), Quiet(&console));
  ASSERT_FALSE(again.ok());
  EXPECT_TRUE(Contains(again.status().message(), "--overwrite"));
  RunOptions options = Quiet(&console);
  options.overwrite = true;
  auto replaced = RunOne(SmallRun(out), options);
  ASSERT_TRUE(replaced.ok()) << replaced.status().message();
  const std::string metrics = *ReadFile(replaced->run_dir + "/metrics.csv");
  // one header: the old rows are gone
  EXPECT_EQ(metrics.find("iteration,step"), metrics.rfind("iteration,step"));
  fs::remove_all(out);
}

TEST(RunOne, ExactLearnerOnADeterministicWorldHasNoBias) {
  // DeepSeaTreasure is deterministic and the exact learner's ψ is exact, so
  // the predicted value equals the realised discounted return.
  const std::string out = TempDir("exact");
  RunConfig c;
  c.env = "deep_sea_treasure";
  c.w = {0.5, 0.5};
  c.out_dir = out;
  c.learner.kind = "exact";
  c.eval.episodes = 1;
  for (const double gamma : {kEnvGamma, 0.9}) {
    c.gamma = gamma;
    c.name = gamma == kEnvGamma ? "own" : "override";
    std::ostringstream console;
    auto r = RunOne(c, Quiet(&console));
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_NEAR(r->final_eval.bias, 0.0, 1e-6) << gamma;
    EXPECT_NEAR(r->final_eval.predicted, r->final_eval.scalar_return, 1e-6);
    // the run reports the model's exact optimum, which the exact learner's
    // greedy policy attains
    ASSERT_TRUE(r->optimal_return.has_value());
    EXPECT_NEAR(*r->optimal_return, r->final_eval.scalar_return, 1e-9);
    EXPECT_TRUE(Contains(console.str(), "exact optimum"));
    if (gamma != kEnvGamma) {
      EXPECT_EQ(r->resolved.gamma, 0.9);
    }
  }
  fs::remove_all(out);
}

TEST(ResolveRunConfig, NamesTheComponentThatCannotBeMade) {
  RunConfig c = SmallRun("unused");
  c.env = "nowhere";
  EXPECT_TRUE(Contains(ResolveRunConfig(c).status().message(),
                       "unknown environment 'nowhere'"));
  c = SmallRun("unused");
  c.risk = "panic";
  EXPECT_TRUE(Contains(ResolveRunConfig(c).status().message(),
                       "unknown risk operator 'panic'"));
  c = SmallRun("unused");
  c.w = {0.2, 0.3, 0.5};
  EXPECT_TRUE(Contains(ResolveRunConfig(c).status().message(),
                       "weight vector has 3 entries"));
  c = SmallRun("unused");
  c.gamma = 0.8;
  auto resolved = ResolveRunConfig(c);
  ASSERT_TRUE(resolved.ok());
  EXPECT_EQ(resolved->gamma, 0.8);
}

}  // namespace
}  // namespace dsf
