// Runs the real `dsf` binary (DSF_BINARY): every user error exits with 2
// and a message on stderr that starts with "error: " and names the problem;
// a smoke run of the main job config with a tiny budget succeeds.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/cli/binary_test.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

class DsfBinary : public BinaryTest {
 protected:
  // Runs `dsf args` (args already shell-quoted where needed), with `env`
  // assignments ("NAME=value ...") in front.
  Outcome Dsf(const std::string& args, const std::string& env = "") {
    return RunDsf(env, args);
  }

  // Writes a config file into the test folder and returns its quoted path.
  std::string Config(const std::string& text,
                     const std::string& name = "c.toml") {
    std::ofstream(dir_ + "/" + name) << text;
    return "'" + dir_ + "/" + name + "'";
  }

  // A valid config on a small, quick world.
  std::string Valid(const std::string& extra = "") {
    return Config("env = \"deep_sea_treasure\"\nw = [0.5, 0.5]\n" + extra +
                  "[learner]\nkind = \"tabular_sf\"\n[train]\nsteps = 1000\n"
                  "log_every = 500\n");
  }

  std::string Out() const { return "--out '" + dir_ + "/runs'"; }

};

TEST_F(DsfBinary, MissingConfigFileIsAUserError) {
  ExpectUserError(Dsf("train '" + dir_ + "/absent.toml'"),
                  {"cannot open config file", "absent.toml"});
}

TEST_F(DsfBinary, ADirectoryAsConfigIsAUserError) {
  ExpectUserError(Dsf("train '" + dir_ + "'"), {"is a directory"});
}

TEST_F(DsfBinary, MalformedTomlNamesFileLineAndColumn) {
  ExpectUserError(Dsf("train " + Config("env = \"four_room\"\nw = [0.5, 0.5\n",
                                        "bad.toml")),
                  {"bad.toml:", "TOML syntax error"});
}

TEST_F(DsfBinary, UnknownKeyListsTheValidKeysOfItsSection) {
  ExpectUserError(
      Dsf("train " + Config("env = \"deep_sea_treasure\"\nw = [0.5, 0.5]\n"
                            "[train]\nstep = 5\n")),
      {"unknown key 'train.step'",
       "steps, epsilon, epsilon_final, epsilon_decay_steps, log_every"});
  ExpectUserError(Dsf("train " + Valid("colour = \"red\"\n")),
                  {"unknown key 'colour'"});
  ExpectUserError(Dsf("train " + Valid() + " --set learner.tabular_sf.alpha=1"),
                  {"unknown key 'learner.tabular_sf.alpha'", "lr"});
}

// The main job's file is a sweep file; given to train or config it is named
// as one, with the command that runs it (6 runs: sfols and rdsfols × 3
// seeds).
TEST_F(DsfBinary, ASweepFileGivenToTrainPointsAtSweep) {
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr) << "DSF_SOURCE_DIR is set by ctest";
  const std::string main_job =
      std::string(source) + "/configs/main_reacher.toml";
  for (const char* command : {"train", "config"}) {
    ExpectUserError(Dsf(std::string(command) + " '" + main_job + "'"),
                    {"is a sweep file", "[grid] of 6 runs", "dsf sweep "});
  }
}

TEST_F(DsfBinary, NegativeWeightIsRejected) {
  ExpectUserError(
      Dsf("train " + Config("env = \"deep_sea_treasure\"\nw = [-0.5, 1.5]\n")),
      {"w[0] = -0.5 is out of range"});
  ExpectUserError(Dsf("train " + Valid() + " --set 'w=[1.5,-0.5]'"),
                  {"w[1] = -0.5 is out of range"});
}

TEST_F(DsfBinary, WeightOfTheWrongDimensionIsRejected) {
  ExpectUserError(Dsf("train " + Valid() + " --set 'w=[0.2,0.3,0.5]' " + Out()),
                  {"weight vector has 3 entries but the environment has 2 "
                   "features"});
  ExpectUserError(Dsf("train " + Valid() + " --set 'w=[0.2,0.3]' " + Out()),
                  {"weights sum to 0.5"});
}

TEST_F(DsfBinary, UnknownEnvironmentListsTheRegisteredOnes) {
  ExpectUserError(Dsf("train " + Valid() + " --set env=nowhere " + Out()),
                  {"unknown environment 'nowhere'", "four_room"});
}

TEST_F(DsfBinary, UnknownRiskOperatorIsRejected) {
  ExpectUserError(Dsf("train " + Valid("risk = \"panic\"\n") + " " + Out()),
                  {"unknown risk operator 'panic'"});
}

TEST_F(DsfBinary, OutOfRangeOverridesAreRejected) {
  ExpectUserError(Dsf("train " + Valid() + " --set gamma=1.5"),
                  {"gamma = 1.5 is out of range"});
  ExpectUserError(Dsf("train " + Valid() + " --set gamma=-0.5"),
                  {"gamma = -0.5 is out of range"});
  ExpectUserError(Dsf("train " + Valid() + " --set train.epsilon=2"),
                  {"train.epsilon = 2 is out of range", "[0, 1]"});
  ExpectUserError(Dsf("train " + Valid() + " --set learner.kind=dqn"),
                  {"learner.kind = \"dqn\"", "exact, tabular_sf, tabular_dsf"});
}

TEST_F(DsfBinary, NegativeStepCountIsRejected) {
  ExpectUserError(Dsf("train " + Valid() + " --set train.steps=-10"),
                  {"train.steps = -10 is out of range"});
  ExpectUserError(Dsf("train " + Config("env = \"deep_sea_treasure\"\n"
                                        "w = [0.5, 0.5]\n[eval]\n"
                                        "episodes = -1\n")),
                  {"eval.episodes = -1 is out of range"});
}

TEST_F(DsfBinary, WrongTypesNameKeyAndTypes) {
  ExpectUserError(Dsf("train " + Valid() + " --set train.steps=many"),
                  {"expected an integer, got 'many'"});
  ExpectUserError(
      Dsf("train " + Config("env = 3\n")),
      {"env has the wrong type: expected a string, got an integer"});
}

TEST_F(DsfBinary, BadCommandLinesAreUserErrors) {
  ExpectUserError(Dsf(""), {"subcommand"});
  ExpectUserError(Dsf("fly"), {});
  ExpectUserError(Dsf("train"), {"CONFIG", "--resume"});
  ExpectUserError(Dsf("train " + Valid() + " --set trainsteps"),
                  {"must be key=value"});
  ExpectUserError(Dsf("train " + Valid() + " --progress loud"), {"loud"});
}

TEST_F(DsfBinary, ListsEnvironmentsRisksAndLearners) {
  const Outcome envs = Dsf("envs");
  EXPECT_EQ(envs.code, 0) << envs.err;
  for (const char* part : {"four_room", "deep_sea_treasure", "random_mdp",
                           "gamma", "0.95", "states=20"}) {
    EXPECT_NE(envs.out.find(part), std::string::npos) << part << envs.out;
  }
  const Outcome risks = Dsf("risks");
  EXPECT_EQ(risks.code, 0);
  EXPECT_NE(risks.out.find("cvar"), std::string::npos) << risks.out;
  const Outcome learners = Dsf("learners");
  EXPECT_EQ(learners.code, 0);
  EXPECT_NE(learners.out.find("tabular_dsf"), std::string::npos);
}

TEST_F(DsfBinary, HelpDescribesEveryConfigKey) {
  const Outcome help = Dsf("train --help");
  EXPECT_EQ(help.code, 0) << help.err;
  for (const char* part : {"--set", "train.steps", "learner.tabular_dsf.lr",
                           "eval.eval_every", "cvar(beta)"}) {
    EXPECT_NE(help.out.find(part), std::string::npos) << part;
  }
  const Outcome keys = Dsf("config");
  EXPECT_EQ(keys.code, 0);
  EXPECT_NE(keys.out.find("eval.episodes"), std::string::npos);
}

TEST_F(DsfBinary, ConfigPrintsTheResolvedConfig) {
  const Outcome o = Dsf("config " + Valid() + " --set seed=7");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("seed = 7\n"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("gamma = 0.99\n"), std::string::npos) << o.out;
  RunConfig back;
  EXPECT_TRUE(ReadToml(o.out, "stdout", FieldsOf(back)).ok());
}

TEST_F(DsfBinary, SmokeRunOfTheMainJobWritesARunDirectory) {
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr) << "DSF_SOURCE_DIR is set by ctest";
  const std::string config =
      std::string(source) + "/configs/four_room_dsf.toml";
  const Outcome o =
      Dsf("train '" + config + "' --set train.steps=2000 " + Out());
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("bias"), std::string::npos) << o.out;
  const std::string run = dir_ + "/runs/four_room__tabular_dsf__neutral__seed0";

  // config.toml reads back as a valid config of the same run
  auto back = LoadRunConfig(run + "/config.toml", {});
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->train.steps, 2000);
  EXPECT_EQ(back->gamma, 0.95);
  EXPECT_EQ(back->out_dir, dir_ + "/runs");

  // metrics.csv: header, then the final evaluation among the rows
  const std::string metrics = *ReadFile(run + "/metrics.csv");
  EXPECT_EQ(metrics.rfind("iteration,step,key,value\n", 0), 0u) << metrics;
  for (const char* key : {"0,2000,eval/return,", "0,2000,eval/predicted,",
                          "0,2000,eval/bias,", "0,2000,eval/return_2,"}) {
    EXPECT_NE(metrics.find(key), std::string::npos) << key << "\n" << metrics;
  }
  EXPECT_FALSE(ReadFile(run + "/log.txt")->empty());

  // the same run again needs --overwrite
  const Outcome again =
      Dsf("train '" + config + "' --set train.steps=2000 " + Out());
  ExpectUserError(again, {"--overwrite"});
}

TEST_F(DsfBinary, UnknownAlgorithmListsTheAlgorithms) {
  ExpectUserError(
      Dsf("train " + Config("env = \"deep_sea_treasure\"\n"
                            "algorithm = \"ols\"\n")),
      {"algorithm = \"ols\"", "single, sfols, rdsfols, wcpi, dgpi_wcpi"});
}

TEST_F(DsfBinary, SfolsWithARiskOperatorIsRejected) {
  ExpectUserError(
      Dsf("train " + Config("env = \"deep_sea_treasure\"\n"
                            "algorithm = \"sfols\"\nrisk = \"cvar(0.25)\"\n")),
      {"risk must be \"neutral\"", "rdsfols"});
}

TEST_F(DsfBinary, ResumeNeedsAnOuterRunWithACheckpoint) {
  // not a run directory
  ExpectUserError(Dsf("train --resume '" + dir_ + "'"), {"no config.toml"});
  // a single-task run has no checkpoint
  ASSERT_EQ(Dsf("train " + Valid() + " --set name=single " + Out()).code, 0);
  ExpectUserError(Dsf("train --resume '" + dir_ + "/runs/single'"),
                  {"single-task run"});
  // an outer run whose checkpoint is gone
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string config =
      std::string(source) + "/configs/dst_sfols_exact.toml";
  ASSERT_EQ(Dsf("train '" + config + "' --set name=outer " + Out()).code, 0);
  fs::remove_all(dir_ + "/runs/outer/checkpoint");
  ExpectUserError(Dsf("train --resume '" + dir_ + "/runs/outer'"),
                  {"holds no checkpoint"});
  // --resume takes nothing else
  ExpectUserError(Dsf("train '" + config + "' --resume '" + dir_ + "'"),
                  {"--resume RUN_DIR takes no CONFIG"});
}

// The step rows of a rollout CSV: those whose third field (the action) is
// not empty, so the header and the reset rows are left out.
int RolloutStepRows(const std::string& csv) {
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  int steps = 0;
  while (std::getline(lines, line)) {
    const size_t second = line.find(',', line.find(',') + 1);
    if (line.at(second + 1) != ',') ++steps;
  }
  return steps;
}

TEST_F(DsfBinary, RolloutWritesOneRowPerStepToStdoutOrAFile) {
  // down from the start lands on the 0.7 treasure and terminates
  const std::string expected =
      "episode,t,action,obs_0,obs_1,phi_0,phi_1,terminated,truncated\n"
      "0,0,,0,0,,,0,0\n"
      "0,1,1,1,0,0.7,-1,1,0\n"
      "1,0,,0,0,,,0,0\n"
      "1,1,1,1,0,0.7,-1,1,0\n";
  const Outcome o = Dsf("rollout deep_sea_treasure --steps 2 --policy 1");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out, expected);
  EXPECT_EQ(o.err, "");

  const std::string path = dir_ + "/rollout.csv";
  const Outcome f =
      Dsf("rollout deep_sea_treasure --steps 2 --policy 1 --out " + path);
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_EQ(f.out, "");
  EXPECT_EQ(*ReadFile(path), expected);
}

TEST_F(DsfBinary, RolloutDefaultsToAThousandRandomStepsAndIsSeeded) {
  const Outcome a = Dsf("rollout deep_sea_treasure");
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(RolloutStepRows(a.out), 1000);
  EXPECT_EQ(Dsf("rollout deep_sea_treasure --seed 0 --policy random").out,
            a.out);
  const Outcome b = Dsf("rollout 'random_mdp(seed=3)' --seed 7 --steps 300");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(RolloutStepRows(b.out), 300);
  EXPECT_EQ(Dsf("rollout 'random_mdp(seed=3)' --seed 7 --steps 300").out,
            b.out);
  EXPECT_NE(Dsf("rollout 'random_mdp(seed=3)' --seed 8 --steps 300").out,
            b.out);
}

TEST_F(DsfBinary, RolloutOfAMujocoEnvironmentWritesItsControls) {
  // reacher: action 4 of the {−1, 0, 1}² grid is (0, 0); 50-step episodes
  const Outcome o = Dsf("rollout reacher --steps 51 --policy zero");
  ASSERT_EQ(o.code, 0) << o.err;
  std::istringstream lines(o.out);
  std::vector<std::string> rows;
  for (std::string line; std::getline(lines, line);) rows.push_back(line);
  ASSERT_EQ(rows.size(), 1u + 1 + 50 + 1 + 1);
  EXPECT_EQ(rows[0],
            "episode,t,action,ctrl_0,ctrl_1,obs_0,obs_1,obs_2,obs_3,obs_4,"
            "obs_5,phi_0,phi_1,phi_2,phi_3,terminated,truncated");
  EXPECT_EQ(rows[1].rfind("0,0,,,,", 0), 0u) << rows[1];
  EXPECT_EQ(rows[2].rfind("0,1,4,0,0,", 0), 0u) << rows[2];
  EXPECT_EQ(rows[51].rfind("0,50,4,0,0,", 0), 0u) << rows[51];
  EXPECT_EQ(rows[51].substr(rows[51].size() - 4), ",0,1") << rows[51];
  EXPECT_EQ(rows[52].rfind("1,0,,,,", 0), 0u) << rows[52];

  ExpectUserError(Dsf("rollout 'hopper(levels=4)' --policy zero"),
                  {"no action of hopper(levels=4) has an all-zero control"});
  ExpectUserError(Dsf("rollout swimmer --policy 49"),
                  {"action index 49 is out of range", "[0, 49)"});
}

TEST_F(DsfBinary, RolloutErrorsSayWhatIsWrong) {
  ExpectUserError(Dsf("rollout nowhere"),
                  {"unknown environment 'nowhere'", "deep_sea_treasure"});
  ExpectUserError(Dsf("rollout 'random_mdp(colour=3)'"),
                  {"unknown parameter 'colour'"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --policy sideways"),
                  {"unknown policy 'sideways'", "random, zero or an action"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --policy 4"),
                  {"action index 4 is out of range", "[0, 4)"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --policy zero"),
                  {"policy 'zero' needs actions that are control vectors"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --steps -5"),
                  {"steps = -5 is out of range"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --steps many"), {"--steps"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --seed -1"), {"--seed"});
  ExpectUserError(Dsf("rollout"), {"ENV is required"});
  ExpectUserError(
      Dsf("rollout deep_sea_treasure --out '" + dir_ + "/absent/r.csv'"),
      {"rollout file", "cannot write '" + dir_ + "/absent/r.csv'",
       "its folder '" + dir_ + "/absent' does not exist"});
  ExpectUserError(Dsf("rollout deep_sea_treasure --out '" + dir_ + "'"),
                  {"cannot write '" + dir_ + "'", "is a directory"});
}

// metrics.csv without the rows that time the run.
std::string UntimedMetrics(const std::string& path) {
  std::istringstream lines(*ReadFile(path));
  std::string line, kept;
  while (std::getline(lines, line)) {
    if (line.find("steps_per_second") != std::string::npos ||
        line.find("train/seconds") != std::string::npos ||
        line.find("time/wall_seconds") != std::string::npos) {
      continue;
    }
    kept += line + "\n";
  }
  return kept;
}

TEST_F(DsfBinary, RunKilledInAnIterationResumesToTheSameResults) {
  // tabular SF on DST: training draws random numbers, so an exact match
  // needs the per-iteration streams to be rebuilt correctly on resume; the
  // second run adds what carries state across iterations besides the
  // policies: the replay buffer, library members updated in place, the
  // warm start from them, the replay's sweeps and new priorities at each
  // task's start, the ε decay and GPI-LS's priority episodes
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string l = " --set learner.tabular_sf.";
  for (const std::string extra :
       {std::string(),
        l + "target_action=gpi" + l + "update_library=true" + l +
            "warm_start=gpi" + l + "replay.per_step=2" + l +
            "replay.capacity=5000" + l + "replay.sweeps=1" + l +
            "replay.reprioritize=true --set ols.priority=gpi"
            " --set train.epsilon_final=0.05"
            " --set train.epsilon_decay_steps=10000"}) {
    SCOPED_TRACE(extra);
    const std::string run =
        "train '" + std::string(source) +
        "/configs/dst_sfols.toml' "
        "--set train.steps=20000 --set ols.max_iterations=6 "
        "--set eval.test_tasks=8 --set name=r --progress none" +
        extra + " ";
    const std::string tag = extra.empty() ? "" : "_reference";
    ASSERT_EQ(Dsf(run + "--out '" + dir_ + "/whole" + tag + "'").code, 0);

    // killed in iteration 3, after half of its eval.csv rows
    const Outcome killed = Dsf(run + "--out '" + dir_ + "/resumed" + tag + "'",
                               "DSF_TEST_KILL_IN_ITERATION=3");
    // the shell reports a child killed by SIGKILL as 128 + 9
    EXPECT_TRUE(killed.code == 128 + 9 || killed.code == -1)
        << "expected death by SIGKILL, got " << killed.code << ": "
        << killed.err;
    const std::string resumed = dir_ + "/resumed" + tag + "/r";
    EXPECT_NE(ReadFile(resumed + "/eval.csv")->find("\n3,"),
              std::string::npos)
        << "the kill should leave rows of iteration 3 behind";
    const Outcome again =
        Dsf("train --resume '" + resumed + "' --progress none");
    ASSERT_EQ(again.code, 0) << again.err;
    EXPECT_NE(again.out.find("resumed after iteration 2"), std::string::npos)
        << again.out;

    const std::string whole = dir_ + "/whole" + tag + "/r";
    EXPECT_EQ(*ReadFile(resumed + "/ccs.json"),
              *ReadFile(whole + "/ccs.json"));
    EXPECT_EQ(*ReadFile(resumed + "/eval.csv"),
              *ReadFile(whole + "/eval.csv"));
    EXPECT_EQ(UntimedMetrics(resumed + "/metrics.csv"),
              UntimedMetrics(whole + "/metrics.csv"));
  }
}

TEST_F(DsfBinary, ExactRunResumesBySolvingItsPoliciesAgain) {
  // the exact learner's library members are not stored (each is solved
  // again from its w on resume), and the resumed run still ends the same
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  const std::string run = "train '" + std::string(source) +
                          "/configs/dst_sfols_exact.toml' "
                          "--set eval.test_tasks=8 --set name=r "
                          "--progress none ";
  ASSERT_EQ(Dsf(run + "--out '" + dir_ + "/whole'").code, 0);
  const Outcome killed =
      Dsf(run + "--out '" + dir_ + "/resumed'", "DSF_TEST_KILL_IN_ITERATION=5");
  EXPECT_TRUE(killed.code == 128 + 9 || killed.code == -1) << killed.err;
  const std::string resumed = dir_ + "/resumed/r";
  EXPECT_FALSE(std::filesystem::exists(resumed + "/checkpoint/policy_0.bin"));
  const Outcome again = Dsf("train --resume '" + resumed + "' --progress none");
  ASSERT_EQ(again.code, 0) << again.err;
  const std::string whole = dir_ + "/whole/r";
  EXPECT_EQ(*ReadFile(resumed + "/ccs.json"), *ReadFile(whole + "/ccs.json"));
  EXPECT_EQ(*ReadFile(resumed + "/eval.csv"), *ReadFile(whole + "/eval.csv"));
}

TEST_F(DsfBinary, DeepRunsResumeFromTheLearnerStateToTheSameResults) {
  // The deep learners keep state across tasks (the shared replay buffer,
  // the task counter that seeds each new network): the checkpoint carries
  // it as checkpoint/learner_<k>.bin, and a run killed in iteration 2
  // resumes to the same files as an uninterrupted run, bit for bit.
  const char* source = std::getenv("DSF_SOURCE_DIR");
  ASSERT_NE(source, nullptr);
  for (const std::string kind : {"sfdqn", "dsfdqn"}) {
    SCOPED_TRACE(kind);
    const std::string l = " --set learner." + kind + ".";
    const std::string run =
        "train '" + std::string(source) + "/configs/dst_sfols.toml'" +
        " --set algorithm=" + (kind == "sfdqn" ? "sfols" : "rdsfols") +
        " --set learner.kind=" + kind + l + "network.hidden=16" + l +
        "batch_size=16" + l + "learning_starts=32" + l +
        "replay.capacity=2000" + l + "target_every=50" +
        (kind == "dsfdqn" ? l + "num_quantiles=4" + l + "target_quantiles=4" +
                                l + "eval_quantiles=4"
                          : std::string()) +
        " --set train.steps=200 --set ols.max_iterations=4"
        " --set eval.test_tasks=4 --set eval.episodes=1 --set name=r"
        " --progress none ";
    const std::string whole_dir = dir_ + "/whole_" + kind;
    const std::string resumed_dir = dir_ + "/resumed_" + kind;
    const Outcome first = Dsf(run + "--out '" + whole_dir + "'");
    ASSERT_EQ(first.code, 0) << first.err;
    // (OLS empties its queue after iteration 2 here)
    const Outcome killed = Dsf(run + "--out '" + resumed_dir + "'",
                               "DSF_TEST_KILL_IN_ITERATION=2");
    EXPECT_TRUE(killed.code == 128 + 9 || killed.code == -1) << killed.err;
    const std::string resumed = resumed_dir + "/r";
    EXPECT_TRUE(
        std::filesystem::exists(resumed + "/checkpoint/learner_1.bin"));
    const Outcome again =
        Dsf("train --resume '" + resumed + "' --progress none");
    ASSERT_EQ(again.code, 0) << again.err;
    EXPECT_NE(again.out.find("resumed after iteration 1"), std::string::npos)
        << again.out;
    // the state of iteration 2 replaced that of iteration 1
    EXPECT_TRUE(
        std::filesystem::exists(resumed + "/checkpoint/learner_2.bin"));
    EXPECT_FALSE(
        std::filesystem::exists(resumed + "/checkpoint/learner_1.bin"));
    const std::string whole = whole_dir + "/r";
    EXPECT_EQ(*ReadFile(resumed + "/ccs.json"),
              *ReadFile(whole + "/ccs.json"));
    EXPECT_EQ(*ReadFile(resumed + "/eval.csv"),
              *ReadFile(whole + "/eval.csv"));
  }
}

}  // namespace
}  // namespace dsf
