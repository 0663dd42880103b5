#include "dsf/experiments/sweep/sweep.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

// An outer-loop base with the exact learner: resolving it is cheap.
constexpr const char* kBase =
    "env = \"deep_sea_treasure\"\nalgorithm = \"sfols\"\n"
    "[learner]\nkind = \"exact\"\n"
    "[train]\nsteps = 1\n";

// The message of a sweep text that must fail, with every part in it.
void ExpectError(const std::string& text,
                 std::initializer_list<std::string> parts) {
  const auto plan = ParseSweep(text, "s.toml", "out");
  ASSERT_FALSE(plan.ok()) << text;
  for (const std::string& part : parts) {
    EXPECT_TRUE(Contains(plan.status().message(), part))
        << "missing '" << part << "' in: " << plan.status().message();
  }
}

std::vector<std::string> Names(const SweepPlan& plan) {
  std::vector<std::string> names;
  for (const SweepRun& run : plan.runs) names.push_back(run.name);
  return names;
}

TEST(ParseSweep, ExpandsTheGridInFileOrderWithTheLastKeyFastest) {
  // seed comes first in the file, so it varies slowest even though toml++
  // sorts keys by name
  const auto plan = ParseSweep(std::string(kBase) +
                                   "[grid]\nseed = [0, 1]\n"
                                   "algorithm = [\"sfols\", \"wcpi\"]\n",
                               "dir/my_sweep.toml", "");
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_EQ(plan->name, "my_sweep");  // the file's stem
  EXPECT_EQ(plan->dir, "runs/my_sweep");
  ASSERT_EQ(plan->grid.size(), 2u);
  EXPECT_EQ(plan->grid[0].key, "seed");
  EXPECT_EQ(plan->grid[1].key, "algorithm");
  EXPECT_EQ(Names(*plan),
            (std::vector<std::string>{
                "deep_sea_treasure__sfols__exact_neutral__seed0",
                "deep_sea_treasure__wcpi__exact_neutral__seed0",
                "deep_sea_treasure__sfols__exact_neutral__seed1",
                "deep_sea_treasure__wcpi__exact_neutral__seed1"}));
  const SweepRun& last = plan->runs[3];
  EXPECT_EQ(last.index, 3);
  EXPECT_EQ(last.values, (std::vector<std::string>{"1", "wcpi"}));
  EXPECT_EQ(last.config.seed, 1);
  EXPECT_EQ(last.config.algorithm, "wcpi");
  EXPECT_EQ(last.config.out_dir, "runs/my_sweep");
  EXPECT_EQ(RunName(last.config), last.name);
  // resolved: DST's own γ filled in
  EXPECT_DOUBLE_EQ(last.config.gamma, 0.99);
}

TEST(ParseSweep, SweepKeysAndOutOverrideNameTheDirectory) {
  const auto plan =
      ParseSweep(std::string("name = \"fig\"\nout_dir = \"results\"\n") +
                     kBase + "[grid]\nseed = [3]\n",
                 "s.toml", "");
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_EQ(plan->dir, "results/fig");
  const auto moved = ParseSweep(
      std::string("name = \"fig\"\n") + kBase + "[grid]\nseed = [3]\n",
      "s.toml", "/tmp/elsewhere");
  ASSERT_TRUE(moved.ok()) << moved.status().message();
  EXPECT_EQ(moved->dir, "/tmp/elsewhere/fig");
  EXPECT_EQ(moved->runs[0].config.out_dir, "/tmp/elsewhere/fig");
}

TEST(ParseSweep, JobsIsTheFilesRunsAtATime) {
  const auto plan = ParseSweep(
      std::string("jobs = 2\n") + kBase + "[grid]\nseed = [3]\n", "s.toml",
      "");
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_EQ(plan->jobs, 2);
  const auto plain =
      ParseSweep(std::string(kBase) + "[grid]\nseed = [3]\n", "s.toml", "");
  ASSERT_TRUE(plain.ok()) << plain.status().message();
  EXPECT_EQ(plain->jobs, 1);
  for (const char* bad : {"jobs = 0\n", "jobs = \"2\"\n", "jobs = 1.5\n"}) {
    ExpectError(std::string(bad) + kBase + "[grid]\nseed = [3]\n",
                {"s.toml:1:8: jobs must be an integer in [1, 4096]"});
  }
}

TEST(ParseSweep, QuotedAndNestedDottedGridKeysAreTheSameKey) {
  const std::string base =
      "env = \"deep_sea_treasure\"\nalgorithm = \"sfols\"\n"
      "[learner]\nkind = \"tabular_sf\"\n";
  const auto quoted = ParseSweep(
      base + "[grid]\n\"learner.tabular_sf.lr\" = [0.5, 1.0]\n", "s.toml", "");
  const auto nested = ParseSweep(
      base + "[grid.learner.tabular_sf]\nlr = [0.5, 1.0]\n", "s.toml", "");
  ASSERT_TRUE(quoted.ok()) << quoted.status().message();
  ASSERT_TRUE(nested.ok()) << nested.status().message();
  for (const SweepPlan* plan : {&*quoted, &*nested}) {
    ASSERT_EQ(plan->grid.size(), 1u);
    EXPECT_EQ(plan->grid[0].key, "learner.tabular_sf.lr");
    // 1.0 is written in shortest form
    EXPECT_EQ(plan->grid[0].values, (std::vector<std::string>{"0.5", "1"}));
    EXPECT_DOUBLE_EQ(plan->runs[0].config.learner.tabular_sf.lr, 0.5);
    EXPECT_DOUBLE_EQ(plan->runs[1].config.learner.tabular_sf.lr, 1.0);
  }
}

TEST(ParseSweep, CollidingRunNamesGetTheDifferingGridKeyAppended) {
  // lr is not part of RunName, so both points would be ..._seed0; seed is
  // part of it and differs within no colliding group
  const auto plan = ParseSweep(
      "env = \"deep_sea_treasure\"\nalgorithm = \"sfols\"\n"
      "[learner]\nkind = \"tabular_sf\"\n"
      "[grid]\nseed = [0, 1]\n\"learner.tabular_sf.lr\" = [0.5, 1.0]\n",
      "s.toml", "");
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_EQ(Names(*plan),
            (std::vector<std::string>{
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed0__learner."
                "tabular_sf.lr_0.5",
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed0__learner."
                "tabular_sf.lr_1",
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed1__learner."
                "tabular_sf.lr_0.5",
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed1__learner."
                "tabular_sf.lr_1"}));
  for (const SweepRun& run : plan->runs) {
    EXPECT_EQ(run.config.name, run.name);
    EXPECT_EQ(RunName(run.config), run.name);
  }
}

TEST(ParseSweep, ValuesThatSanitizeAlikeAreRejected) {
  // two spellings of one environment: the same sanitized name, with or
  // without the env=... suffix
  ExpectError(std::string(kBase) +
                  "[grid]\nenv = [\"random_mdp(states=5,seed=7)\", "
                  "\"random_mdp(states=5, seed=7)\"]\n",
              {"same run directory name",
               "'random_mdp_states_5_seed_7__sfols__exact_neutral__seed0__env_"
               "random_mdp_states_5_seed_7'"});
}

TEST(ParseSweep, InvalidGridsNameTheKeyAndValue) {
  const std::string base = kBase;
  ExpectError(base, {"s.toml", "needs a [grid] table"});
  ExpectError(base + "[grid]\n", {"[grid] has no keys"});
  ExpectError(base + "[grid]\nseed = []\n",
              {"s.toml:8:", "grid key 'seed' has an empty list"});
  ExpectError(base + "[grid]\nseed = 3\n",
              {"grid key 'seed' must be a list of values"});
  ExpectError(base + "[grid]\n\"learner.tabular_sf.alpha\" = [1]\n",
              {"grid key 'learner.tabular_sf.alpha' value '1'",
               "unknown key 'learner.tabular_sf.alpha'", "lr"});
  ExpectError(base + "[grid]\nseed = [0, -1]\n",
              {"grid key 'seed' value '-1'", "seed = -1 is out of range"});
  ExpectError(base + "[grid]\nseed = [0, 0]\n",
              {"grid key 'seed' value '0' appears twice"});
  ExpectError(base + "[grid]\n\"train.steps\" = [\"many\"]\n",
              {"grid key 'train.steps' value 'many'", "expected an integer"});
  ExpectError(base + "[grid]\nout_dir = [\"a\", \"b\"]\n",
              {"grid key 'out_dir' cannot be swept"});
  ExpectError(base + "[grid]\nseed = [{a = 1}]\n",
              {"grid key 'seed' value 1 must be a string, number"});
}

TEST(ParseSweep, InvalidCombinationsNameTheGridPoint) {
  // sfols with a risk operator is valid key by key, not together
  ExpectError(std::string(kBase) +
                  "[grid]\nalgorithm = [\"sfols\", \"rdsfols\"]\n"
                  "risk = [\"cvar(0.25)\"]\n",
              {"grid point 1 (algorithm=sfols, risk=cvar(0.25))",
               "risk must be \"neutral\""});
  // only resolving the environment finds this one
  ExpectError(std::string(kBase) +
                  "[grid]\nenv = [\"deep_sea_treasure\", "
                  "\"nowhere\"]\n",
              {"grid point 2 (env=nowhere)", "unknown environment 'nowhere'"});
}

TEST(ParseSweep, InlineBaseKeysAndTheBaseFileAreChecked) {
  ExpectError("[train]\nstep = 5\n[grid]\nseed = [0]\n",
              {"s.toml:2:", "unknown key 'train.step'"});
  ExpectError("base = \"absent.toml\"\n[grid]\nseed = [0]\n",
              {"s.toml: base", "cannot open config file", "absent.toml"});
  ExpectError("name = \"a b\"\n[grid]\nseed = [0]\n",
              {"sweep name 'a b' is not a usable directory name"});
  ExpectError("[grid\n", {"s.toml:1:", "TOML syntax error"});
}

TEST(LoadSweep, TheExampleSweepHasFourTabularRuns) {
  const auto plan =
      LoadSweep(SourceDir() + "/configs/sweeps/dst_tabular.toml", "/tmp/x");
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  EXPECT_EQ(plan->dir, "/tmp/x/dst_tabular");
  EXPECT_EQ(Names(*plan),
            (std::vector<std::string>{
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed0",
                "deep_sea_treasure__sfols__tabular_sf_neutral__seed1",
                "deep_sea_treasure__wcpi__tabular_sf_neutral__seed0",
                "deep_sea_treasure__wcpi__tabular_sf_neutral__seed1"}));
  // base (../dst_sfols.toml) then the inline keys
  EXPECT_EQ(plan->runs[0].config.learner.kind, "tabular_sf");
  EXPECT_EQ(plan->runs[0].config.train.steps, 2000);
  EXPECT_EQ(plan->runs[0].config.eval.test_tasks, 8);
  EXPECT_FALSE(LoadSweep(SourceDir() + "/configs/sweeps/absent.toml").ok());
}

// A plan whose run directories live in a fresh temp folder.
class SweepDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("dsf_sweep_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    auto plan = ParseSweep(std::string(kBase) +
                               "[grid]\nalgorithm = [\"sfols\"]\n"
                               "seed = [0, 1]\n",
                           "s.toml", dir_);
    ASSERT_TRUE(plan.ok()) << plan.status().message();
    plan_ = *plan;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string RunDir(int i) const {
    return plan_.dir + "/" + plan_.runs[i].name;
  }
  // The run's config.toml as `dsf train` would write it.
  void WriteConfig(int i, RunConfig config) const {
    fs::create_directories(RunDir(i));
    ASSERT_TRUE(
        WriteFileAtomic(RunDir(i) + "/config.toml", WriteToml(FieldsOf(config)))
            .ok());
  }
  void Write(const std::string& path, const std::string& text) const {
    ASSERT_TRUE(WriteFileAtomic(path, text).ok());
  }

  std::string dir_;
  SweepPlan plan_;
};

TEST_F(SweepDir, InspectTellsFreshResumableAndFinishedRuns) {
  EXPECT_EQ(*InspectSweepRun(plan_.runs[0]), SweepRunState::kFresh);
  WriteConfig(0, plan_.runs[0].config);
  EXPECT_EQ(*InspectSweepRun(plan_.runs[0]), SweepRunState::kFresh);
  fs::create_directories(RunDir(0) + "/checkpoint");
  Write(RunDir(0) + "/checkpoint/state.json", "{}");
  EXPECT_EQ(*InspectSweepRun(plan_.runs[0]), SweepRunState::kResumable);
  // a summary cut short is not a finished run
  Write(RunDir(0) + "/summary.json", "{\"name\": ");
  EXPECT_EQ(*InspectSweepRun(plan_.runs[0]), SweepRunState::kResumable);
  Write(RunDir(0) + "/summary.json", "{\"name\": \"x\"}");
  EXPECT_EQ(*InspectSweepRun(plan_.runs[0]), SweepRunState::kFinished);
}

TEST_F(SweepDir, ARunDirectoryOfAnotherConfigIsAnError) {
  RunConfig other = plan_.runs[1].config;
  other.eval.test_tasks = 7;
  WriteConfig(1, other);
  const auto state = InspectSweepRun(plan_.runs[1]);
  ASSERT_FALSE(state.ok());
  EXPECT_EQ(state.status().code(), StatusCode::kFailedPrecondition);
  // the run directory's value, then the sweep's
  EXPECT_TRUE(Contains(state.status().message(), "eval.test_tasks (7 -> 60)"))
      << state.status().message();
  // only out_dir differing (a moved sweep folder) is the same run
  RunConfig moved = plan_.runs[1].config;
  moved.out_dir = "/elsewhere";
  WriteConfig(1, moved);
  EXPECT_TRUE(InspectSweepRun(plan_.runs[1]).ok());
}

TEST_F(SweepDir, SummaryHasOneRowPerIterationOfEachFinishedRun) {
  // run 0 finished with two iterations; run 1 has metrics but no summary.
  // Each iteration's MORL metrics follow the bias columns, written after
  // the others as outer_run.cc does; iteration 1 has no igd and
  // max_utility_loss (as a run without a known front), whose cells stay
  // empty.
  for (int i : {0, 1}) {
    fs::create_directories(RunDir(i));
    std::string metrics = std::string(MetricsWriter::kHeader) + "\n";
    for (int k : {1, 2}) {
      const std::string p =
          std::to_string(k) + "," + std::to_string(100 * k) + ",";
      metrics += p + "eval/expected_return," + std::to_string(10 + k) + "\n" +
                 p + "eval/smp_value,0.5\n" + p + "eval/bias_mean,-1\n" + p +
                 "eval/bias_median,-2\n" + p + "eval/bias_p10,-3\n" + p +
                 "eval/bias_p90,-0.25\n" + p + "eval/bias_max,0\n" + p +
                 "outer/library_size,1\n" + p + "time/wall_seconds,1.5\n" + p +
                 "eval/eum,0.5\n" + p + "morl/hypervolume," +
                 std::to_string(2 * k) + "\n" + p + "morl/sparsity," +
                 (k == 1 ? "0" : "0.125") + "\n";
      if (k == 2) {
        metrics += p + "morl/igd,0.01\n" + p + "morl/max_utility_loss,0.02\n";
      }
    }
    Write(RunDir(i) + "/metrics.csv", metrics);
  }
  Write(RunDir(0) + "/summary.json", "{\"name\": \"x\"}");
  const auto csv = SweepSummaryCsv(plan_);
  ASSERT_TRUE(csv.ok()) << csv.status().message();
  const std::string name = plan_.runs[0].name;
  EXPECT_EQ(*csv,
            "run,algorithm,seed,iteration,expected_return,smp_value,bias_mean,"
            "bias_median,bias_p10,bias_p90,bias_max,eum,hypervolume,sparsity,"
            "igd,max_utility_loss,steps,wall_seconds\n" +
                name +
                ",sfols,0,1,11,0.5,-1,-2,-3,-0.25,0,0.5,2,0,,,100,1.5\n" +
                name +
                ",sfols,0,2,12,0.5,-1,-2,-3,-0.25,0,0.5,4,0.125,0.01,0.02,200,"
                "1.5\n");
}

TEST(SweepSummaryCsv, ASingleRunHasItsFinalEvaluationAsIterationZero) {
  const std::string dir = (fs::temp_directory_path() /
                           ("dsf_sweep_single_" + std::to_string(::getpid())))
                              .string();
  fs::remove_all(dir);
  const auto plan = ParseSweep(
      "env = \"deep_sea_treasure\"\nw = [0.5, 0.5]\n"
      "[learner]\nkind = \"exact\"\n"
      "[grid]\nrisk = [\"neutral\"]\n\"w\" = [[0.5, 0.5], [0.25, 0.75]]\n",
      "s.toml", dir);
  ASSERT_TRUE(plan.ok()) << plan.status().message();
  ASSERT_EQ(plan->runs.size(), 2u);
  EXPECT_EQ(plan->grid[1].values[1], "[0.25, 0.75]");
  const std::string run_dir = plan->dir + "/" + plan->runs[0].name;
  fs::create_directories(run_dir);
  // an evaluation at step 500 and the final one at 1000: the final counts
  ASSERT_TRUE(WriteFileAtomic(run_dir + "/metrics.csv",
                              "iteration,step,key,value\n"
                              "0,500,eval/return,1\n0,500,eval/bias,-9\n"
                              "0,1000,eval/return,2.5\n0,1000,eval/bias,-0.5\n"
                              "0,1000,time/wall_seconds,3\n")
                  .ok());
  ASSERT_TRUE(WriteFileAtomic(run_dir + "/summary.json", "{\"name\": 1}").ok());
  const auto csv = SweepSummaryCsv(*plan);
  ASSERT_TRUE(csv.ok()) << csv.status().message();
  // the w column is quoted: its text holds a comma; no CCS, so no SMP
  // value and no MORL metrics
  EXPECT_EQ(*csv,
            "run,risk,w,iteration,expected_return,smp_value,bias_mean,"
            "bias_median,bias_p10,bias_p90,bias_max,eum,hypervolume,sparsity,"
            "igd,max_utility_loss,steps,wall_seconds\n" +
                plan->runs[0].name +
                ",neutral,\"[0.5, 0.5]\",0,2.5,,-0.5,-0.5,-0.5,-0.5,-0.5,,,,,,"
                "1000,3\n");
  fs::remove_all(dir);
}

TEST(ShippedConfigs, EveryConfigResolvesAndEverySweepExpands) {
  // configs/*.toml, configs/paper/, configs/quick/ and configs/sweeps/: a
  // sweep (it has a [grid]) must expand and validate every grid point
  // (LoadSweep, what `dsf sweep --list` prints), a run config must resolve
  // (LoadConfigOfOneRun and ResolveRunConfig, what `dsf config` prints).
  // Both commands are run through the binary in cli_test.cc and
  // reliability_test.cc; here, in one process, every shipped file.
  const std::string out =
      (fs::temp_directory_path() /
       ("dsf_shipped_configs_" + std::to_string(::getpid())))
          .string();
  int sweeps = 0, configs = 0;
  for (const char* folder :
       {"configs", "configs/paper", "configs/quick", "configs/sweeps"}) {
    const fs::path dir = fs::path(SourceDir()) / folder;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().extension() != ".toml") continue;
      const std::string path = entry.path().string();
      SCOPED_TRACE(path);
      if (Contains(*ReadFile(path), "\n[grid]")) {
        const auto plan = LoadSweep(path, out);
        EXPECT_TRUE(plan.ok()) << plan.status().message();
        ++sweeps;
      } else {
        const auto config = LoadConfigOfOneRun(path, {}, out);
        ASSERT_TRUE(config.ok()) << config.status().message();
        const auto resolved = ResolveRunConfig(*config);
        EXPECT_TRUE(resolved.ok()) << resolved.status().message();
        ++configs;
      }
    }
  }
  // fig2, fig3, fig4, fig5 and bias in paper/ and quick/, the main job and
  // the tabular example
  EXPECT_GE(sweeps, 12);
  EXPECT_GE(configs, 8);
  EXPECT_FALSE(fs::exists(out)) << "resolving wrote " << out;
}

}  // namespace
}  // namespace dsf
