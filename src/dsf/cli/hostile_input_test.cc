// Hostile input through the real `dsf` binary (DSF_BINARY): one
// case per kind of bad input or fault, each expecting exit code 2 (a user
// error), a message on stderr that starts with "error: " and names the
// problem (the key, the value, the file), and every file of two finished
// runs trained once for the whole suite byte for byte as it was. A fault
// that damages a run is done to a copy of it in the test's own folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <string>

#include "dsf/cli/binary_test.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// Everything under a folder: each path relative to the folder → the bytes
// of a file, "<folder>" for a folder, "<other>" for anything else.
using Snapshot = std::map<std::string, std::string>;

Snapshot TakeSnapshot(const std::string& root) {
  Snapshot entries;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const std::string path = fs::relative(entry.path(), root).string();
    if (entry.is_symlink() ||
        !(entry.is_regular_file() || entry.is_directory())) {
      entries[path] = "<other>";
    } else if (entry.is_directory()) {
      entries[path] = "<folder>";
    } else {
      auto bytes = ReadFile(entry.path().string());
      entries[path] = bytes.ok() ? *bytes : "<unreadable>";
    }
  }
  return entries;
}

// The paths added, removed or changed from `before` to `after`; empty
// when they are the same.
std::string Changes(const Snapshot& before, const Snapshot& after) {
  std::string changes;
  for (const auto& [path, bytes] : before) {
    const auto it = after.find(path);
    if (it == after.end()) {
      changes += "removed " + path + "\n";
    } else if (it->second != bytes) {
      changes += "changed " + path + "\n";
    }
  }
  for (const auto& [path, bytes] : after) {
    if (before.count(path) == 0) changes += "added " + path + "\n";
  }
  return changes;
}

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

std::string Quote(const std::string& text) { return "'" + text + "'"; }

// A single-task run on Deep Sea Treasure that trains in milliseconds.
constexpr const char* kValid =
    "env = \"deep_sea_treasure\"\nw = [0.5, 0.5]\n"
    "[learner]\nkind = \"tabular_sf\"\n"
    "[train]\nsteps = 1000\nlog_every = 500\n";

class HostileInput : public BinaryTest {
 protected:
  // Trains the runs every case leaves alone, once: an outer-loop run
  // (SFOLS with tabular SFs, 3 iterations) and a single-task run.
  static void SetUpTestSuite() {
    root_ = (fs::temp_directory_path() /
             ("dsf_HostileInput_" + std::to_string(::getpid()) + "_runs"))
                .string();
    fs::remove_all(root_);
    fs::create_directories(root_);
    outer_ = root_ + "/outer";
    single_ = root_ + "/single";
    std::ofstream(root_ + "/single.toml") << kValid;
    const std::string dsf = Quote(DSF_BINARY);
    const std::string log = " >" + Quote(root_ + "/train.log") + " 2>&1";
    const std::string outer =
        dsf + " train " + Quote(SourceDir() + "/configs/dst_sfols.toml") +
        " --set name=outer --set train.steps=3000 --set ols.max_iterations=3" +
        " --set eval.test_tasks=4 --progress none --out " + Quote(root_) + log;
    const std::string single = dsf + " train " + Quote(root_ + "/single.toml") +
                               " --set name=single --progress none --out " +
                               Quote(root_) + log;
    if (std::system(outer.c_str()) != 0 || std::system(single.c_str()) != 0) {
      setup_error_ =
          "training the suite's runs failed: " +
          (ReadFile(root_ + "/train.log").ok() ? *ReadFile(root_ + "/train.log")
                                               : std::string("(no log)"));
    }
    fs::remove(root_ + "/train.log");
    snapshot_ = TakeSnapshot(root_);
  }

  static void TearDownTestSuite() { fs::remove_all(root_); }

  void SetUp() override {
    BinaryTest::SetUp();
    ASSERT_EQ(setup_error_, "");
    ASSERT_TRUE(fs::exists(outer_ + "/checkpoint/state.json"));
    ASSERT_TRUE(fs::exists(single_ + "/config.toml"));
  }

  // Runs `dsf args` (args shell-quoted by the caller) and expects exit
  // `code`, no crash or hang, a message that starts with "error: " and
  // holds every part, and the suite's runs unchanged.
  void ExpectRefused(const std::string& args,
                     std::initializer_list<std::string> parts, int code = 2) {
    SCOPED_TRACE("dsf " + args);
    // timeout exits with 124 after the limit and with 128 + N when dsf
    // dies of signal N
    const Outcome o = RunDsf("timeout 60", args);
    EXPECT_NE(o.code, 124) << "still running after 60 s";
    EXPECT_TRUE(o.code >= 0 && o.code < 128)
        << "killed by signal " << o.code - 128 << ": " << o.err;
    EXPECT_EQ(o.code, code) << o.out.substr(0, 2000) << o.err;
    EXPECT_EQ(o.err.rfind("error: ", 0), 0u) << o.err;
    for (const std::string& part : parts) {
      EXPECT_NE(o.err.find(part), std::string::npos)
          << "missing '" << part << "' in: " << o.err;
    }
    EXPECT_EQ(Changes(snapshot_, TakeSnapshot(root_)), "");
  }

  // Writes `text` to dir_/name and returns its path.
  std::string File(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }

  // `train FILE --out dir_/runs --progress none`, FILE holding `text`.
  std::string Train(const std::string& text, const std::string& extra = "") {
    return "train " + Quote(File("c.toml", text)) + " --out " +
           Quote(dir_ + "/runs") + " --progress none" +
           (extra.empty() ? "" : " " + extra);
  }

  // `sweep FILE --list --out dir_/sweeps`, FILE holding `text` after a
  // base line that names a valid single-task config.
  std::string Sweep(const std::string& text) {
    File("base.toml", kValid);
    return "sweep " + Quote(File("s.toml", "base = \"base.toml\"\n" + text)) +
           " --list --out " + Quote(dir_ + "/sweeps");
  }

  // A copy of a suite run in the test's folder, to damage.
  std::string Copy(const std::string& run) {
    const std::string copy = dir_ + "/" + fs::path(run).filename().string();
    fs::copy(run, copy, fs::copy_options::recursive);
    return copy;
  }

  static inline std::string root_, outer_, single_, setup_error_;
  static inline Snapshot snapshot_;
};

// -------- the command line

TEST_F(HostileInput, UnknownTrainOption) {
  ExpectRefused(Train(kValid, "--frobnicate"), {"--frobnicate"});
}

TEST_F(HostileInput, TrainWithoutConfig) {
  ExpectRefused("train", {"needs a CONFIG file", "--resume"});
}

TEST_F(HostileInput, TransferWithoutTask) {
  ExpectRefused("transfer " + Quote(outer_), {"--w is required"});
}

TEST_F(HostileInput, TransferSeedIsNotANumber) {
  ExpectRefused("transfer " + Quote(outer_) + " --w 0.5,0.5 --seed abc",
                {"--seed", "abc"});
}

TEST_F(HostileInput, PlotOfAnUnknownKind) {
  ExpectRefused("plot " + Quote(outer_) + " --out " + Quote(dir_ + "/f.png") +
                    " --kind pie",
                {"pie"});
}

// -------- config files

TEST_F(HostileInput, ConfigFileDoesNotExist) {
  ExpectRefused("train " + Quote(dir_ + "/absent.toml"),
                {"cannot open config file", "absent.toml"});
}

TEST_F(HostileInput, ConfigFileIsADirectory) {
  ExpectRefused("train " + Quote(dir_), {"is a directory", dir_});
}

TEST_F(HostileInput, ConfigFileIsBinaryGarbage) {
  // the start of an ELF header: NULs and bytes that are not UTF-8
  constexpr char kBytes[] =
      "\x7f"
      "ELF\x02\x01\x01\0\0\xff\xfe\x80\x81\n";
  const std::string path =
      File("garbage.toml", std::string(kBytes, sizeof(kBytes) - 1));
  ExpectRefused("train " + Quote(path), {"garbage.toml:", "TOML syntax error"});
}

TEST_F(HostileInput, ConfigFileIsEmpty) {
  ExpectRefused("train " + Quote(File("empty.toml", "")) + " --out " +
                    Quote(dir_ + "/runs"),
                {"empty.toml", "env is required"});
}

TEST_F(HostileInput, TomlArrayLeftOpen) {
  ExpectRefused(Train("env = \"deep_sea_treasure\"\nw = [0.5, 0.5\n"),
                {"c.toml:", "TOML syntax error"});
}

TEST_F(HostileInput, UnknownTopLevelKey) {
  ExpectRefused(Train("colour = \"red\"\n" + std::string(kValid)),
                {"unknown key 'colour'", "at the top level"});
}

TEST_F(HostileInput, UnknownKeyInASection) {
  ExpectRefused(Train(std::string(kValid) + "step = 5\n"),
                {"unknown key 'train.step'", "steps"});
}

TEST_F(HostileInput, NumberWhereAStringBelongs) {
  ExpectRefused(Train("env = 3\n"),
                {"env has the wrong type: expected a string, got an integer"});
}

TEST_F(HostileInput, FractionWhereAnIntegerBelongs) {
  ExpectRefused(Train("env = \"deep_sea_treasure\"\nw = [0.5, 0.5]\n"
                      "[train]\nsteps = 2.5\n"),
                {"train.steps has the wrong type", "2.5"});
}

TEST_F(HostileInput, StringWhereTheWeightsBelong) {
  ExpectRefused(Train("env = \"deep_sea_treasure\"\nw = \"half\"\n"),
                {"w has the wrong type"});
}

TEST_F(HostileInput, GammaAboveOne) {
  ExpectRefused(Train(kValid, "--set gamma=1.5"),
                {"gamma = 1.5 is out of range"});
}

TEST_F(HostileInput, NegativeStepCount) {
  ExpectRefused(Train(kValid, "--set train.steps=-10"),
                {"train.steps = -10 is out of range"});
}

TEST_F(HostileInput, GammaIsNan) {
  ExpectRefused(Train("gamma = nan\n" + std::string(kValid)),
                {"gamma = nan is not a finite number"});
}

TEST_F(HostileInput, WeightsOfTheWrongDimension) {
  ExpectRefused(Train(kValid, "--set 'w=[0.2,0.3,0.5]'"),
                {"weight vector has 3 entries but the environment has 2 "
                 "features"});
}

TEST_F(HostileInput, WeightsNotSummingToOne) {
  ExpectRefused(Train(kValid, "--set 'w=[0.2,0.3]'"), {"weights sum to 0.5"});
}

TEST_F(HostileInput, NegativeWeight) {
  ExpectRefused(Train(kValid, "--set 'w=[1.5,-0.5]'"),
                {"w[1] = -0.5 is out of range"});
}

TEST_F(HostileInput, WeightsOnAnOuterLoop) {
  ExpectRefused(Train(std::string("algorithm = \"sfols\"\n") + kValid),
                {"applies only to algorithm = \"single\"", "remove w"});
}

TEST_F(HostileInput, RunNameThatLeavesTheOutputFolder) {
  ExpectRefused(Train(kValid, "--set name=../escaped"),
                {"name = \"../escaped\" is not a usable directory name"});
}

TEST_F(HostileInput, UnknownEnvironment) {
  ExpectRefused(Train(kValid, "--set env=nowhere"),
                {"unknown environment 'nowhere'", "four_room"});
}

TEST_F(HostileInput, UnknownRiskOperator) {
  ExpectRefused(Train(kValid, "--set risk=panic"),
                {"unknown risk operator 'panic'"});
}

TEST_F(HostileInput, UnknownAlgorithm) {
  ExpectRefused(Train(kValid, "--set algorithm=ols"),
                {"algorithm = \"ols\"", "sfols"});
}

TEST_F(HostileInput, UnknownEnvironmentParameter) {
  ExpectRefused(Train(kValid, "--set 'env=deep_sea_treasure(foo=1)'"),
                {"unknown parameter 'foo'"});
}

TEST_F(HostileInput, EnvironmentParameterOutOfRange) {
  ExpectRefused(Train(kValid, "--set 'env=hopper(levels=0)'"),
                {"levels must be at least 2 (got 0)"});
}

TEST_F(HostileInput, RiskParameterOutOfRange) {
  ExpectRefused(Train(kValid, "--set 'risk=cvar(2)'"),
                {"risk operator 'cvar'", "beta = 2 is outside (0, 1]"});
}

TEST_F(HostileInput, RiskOperatorOnAnExpectedValueAlgorithm) {
  ExpectRefused(Train("env = \"deep_sea_treasure\"\nalgorithm = \"sfols\"\n"
                      "risk = \"cvar(0.25)\"\n"),
                {"risk must be \"neutral\"", "rdsfols"});
}

TEST_F(HostileInput, OverrideWithoutValue) {
  ExpectRefused(Train(kValid, "--set train.steps"), {"must be key=value"});
}

TEST_F(HostileInput, OverrideOfAnUnknownKey) {
  ExpectRefused(Train(kValid, "--set nosuch.key=1"), {"unknown key 'nosuch'"});
}

// -------- existing runs

TEST_F(HostileInput, TrainIntoAFinishedOuterRunWithoutOverwrite) {
  ExpectRefused("train " + Quote(outer_ + "/config.toml") + " --progress none",
                {"already holds a run", "--overwrite"});
}

TEST_F(HostileInput, ResumeOfAFolderThatIsNoRun) {
  ExpectRefused("train --resume " + Quote(dir_), {"no config.toml"});
}

TEST_F(HostileInput, ResumeOfASingleTaskRun) {
  ExpectRefused("train --resume " + Quote(single_), {"single-task run"});
}

TEST_F(HostileInput, ResumeWithOverrides) {
  ExpectRefused("train --resume " + Quote(outer_) + " --set seed=1",
                {"--resume RUN_DIR takes no CONFIG, --set"});
}

TEST_F(HostileInput, ResumeOfARunWithoutCheckpoint) {
  const std::string run = Copy(outer_);
  fs::remove_all(run + "/checkpoint");
  ExpectRefused("train --resume " + Quote(run), {"holds no checkpoint"});
}

TEST_F(HostileInput, TransferOfAMissingRun) {
  ExpectRefused("transfer " + Quote(dir_ + "/absent") + " --w 0.5,0.5",
                {"is not a directory", "absent"});
}

TEST_F(HostileInput, TransferOfASingleTaskRun) {
  ExpectRefused("transfer " + Quote(single_) + " --w 0.5,0.5",
                {"single-task run"});
}

TEST_F(HostileInput, TransferToATaskOfTheWrongDimension) {
  ExpectRefused("transfer " + Quote(outer_) + " --w 0.2,0.3,0.5",
                {"--w", "3 entries but the environment has 2 features"});
}

TEST_F(HostileInput, TransferToANegativeWeight) {
  ExpectRefused("transfer " + Quote(outer_) + " --w 1.5,-0.5",
                {"--w", "weight 1 is negative"});
}

TEST_F(HostileInput, TransferToWeightsThatAreNotNumbers) {
  ExpectRefused("transfer " + Quote(outer_) + " --w half,half",
                {"--w", "cannot read 'half'"});
}

TEST_F(HostileInput, TransferWithAnUnknownRiskOperator) {
  ExpectRefused("transfer " + Quote(outer_) + " --w 0.5,0.5 --risk panic",
                {"--risk", "unknown risk operator 'panic'"});
}

TEST_F(HostileInput, TransferWithARiskOfAnExpectedValueLibrary) {
  ExpectRefused(
      "transfer " + Quote(outer_) + " --w 0.5,0.5 --risk 'cvar(0.25)'",
      {"holds SF policies", "tabular_sf"});
}

TEST_F(HostileInput, EvalOfARunWithoutConfig) {
  const std::string run = Copy(outer_);
  fs::remove(run + "/config.toml");
  ExpectRefused("eval " + Quote(run), {"no config.toml"});
}

TEST_F(HostileInput, EvalOfARunWithoutCheckpoint) {
  const std::string run = Copy(outer_);
  fs::remove_all(run + "/checkpoint");
  ExpectRefused("eval " + Quote(run), {"holds no checkpoint"});
}

TEST_F(HostileInput, EvalOfATruncatedCheckpoint) {
  const std::string run = Copy(outer_);
  const std::string state = *ReadFile(run + "/checkpoint/state.json");
  std::ofstream(run + "/checkpoint/state.json")
      << state.substr(0, state.size() / 2);
  ExpectRefused("eval " + Quote(run), {"state.json", "malformed checkpoint"});
}

TEST_F(HostileInput, EvalOfACheckpointWithoutItsKeys) {
  const std::string run = Copy(outer_);
  std::ofstream(run + "/checkpoint/state.json") << "{\"version\": 1}\n";
  ExpectRefused("eval " + Quote(run),
                {"state.json", "malformed checkpoint", "iteration"});
}

TEST_F(HostileInput, EvalOfACheckpointOfAnotherVersion) {
  const std::string run = Copy(outer_);
  std::ofstream(run + "/checkpoint/state.json") << "{\"version\": 999}\n";
  ExpectRefused("eval " + Quote(run), {"unsupported checkpoint version 999"});
}

TEST_F(HostileInput, EvalOfACheckpointThatIsADirectory) {
  const std::string run = Copy(outer_);
  fs::remove(run + "/checkpoint/state.json");
  fs::create_directory(run + "/checkpoint/state.json");
  ExpectRefused("eval " + Quote(run), {"state.json", "is a directory"});
}

TEST_F(HostileInput, EvalOfARunWithAMissingPolicyFile) {
  const std::string run = Copy(outer_);
  ASSERT_TRUE(fs::remove(run + "/checkpoint/policy_0.bin"));
  ExpectRefused("eval " + Quote(run), {"cannot open", "policy_0.bin"});
}

TEST_F(HostileInput, EvalOfARunWithATruncatedPolicyFile) {
  const std::string run = Copy(outer_);
  const std::string path = run + "/checkpoint/policy_0.bin";
  const std::string bytes = *ReadFile(path);
  std::ofstream(path, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  ExpectRefused("eval " + Quote(run), {"policy_0.bin"});
}

TEST_F(HostileInput, EvalRowsIntoAMissingFolder) {
  ExpectRefused(
      "eval " + Quote(outer_) + " --out " + Quote(dir_ + "/absent/rows.csv"),
      {"cannot write", "absent/rows.csv", "does not exist"});
}

// -------- rollout

TEST_F(HostileInput, RolloutOfNegativeSteps) {
  ExpectRefused("rollout deep_sea_treasure --steps -5",
                {"steps = -5 is out of range"});
}

// CLI11 alone took a number past an int64 (clamped: the rollout then ran
// for practically ever); every integer option checks its text first.
TEST_F(HostileInput, RolloutOfMoreStepsThanAnInt64Holds) {
  for (const char* steps :
       {"9223372036854775808", "18446744073709551617", "99999999999999999999"}) {
    ExpectRefused(std::string("rollout deep_sea_treasure --steps ") + steps,
                  {"--steps", steps, "out of range"});
  }
  ExpectRefused("rollout deep_sea_treasure --seed 99999999999999999999",
                {"--seed", "out of range"});
}

TEST_F(HostileInput, RolloutWithAnUnknownPolicy) {
  ExpectRefused("rollout deep_sea_treasure --policy sideways",
                {"unknown policy 'sideways'"});
}

TEST_F(HostileInput, RolloutWithAnActionOutOfRange) {
  ExpectRefused("rollout deep_sea_treasure --policy 4",
                {"action index 4 is out of range", "[0, 4)"});
}

TEST_F(HostileInput, RolloutIntoAMissingFolder) {
  ExpectRefused(
      "rollout deep_sea_treasure --out " + Quote(dir_ + "/absent/r.csv"),
      {"rollout file", "absent/r.csv", "does not exist"});
}

// -------- sweep

TEST_F(HostileInput, SweepFileDoesNotExist) {
  ExpectRefused("sweep " + Quote(dir_ + "/absent.toml"),
                {"cannot open sweep file", "absent.toml"});
}

TEST_F(HostileInput, BaseConfigDoesNotExist) {
  ExpectRefused("sweep " +
                    Quote(File("s.toml",
                               "base = \"absent.toml\"\n"
                               "[grid]\nseed = [0, 1]\n")) +
                    " --list --out " + Quote(dir_ + "/sweeps"),
                {"base", "cannot open config file", "absent.toml"});
}

TEST_F(HostileInput, SweepWithoutAGrid) {
  ExpectRefused(Sweep(""), {"a sweep needs a [grid] table"});
}

TEST_F(HostileInput, GridKeyWithAnEmptyList) {
  ExpectRefused(Sweep("[grid]\nseed = []\n"),
                {"grid key 'seed'", "has an empty list"});
}

TEST_F(HostileInput, UnknownGridKey) {
  ExpectRefused(Sweep("[grid]\ncolour = [1, 2]\n"),
                {"grid key 'colour'", "unknown key 'colour'"});
}

TEST_F(HostileInput, GridValueOfTheWrongType) {
  ExpectRefused(Sweep("[grid]\n\"train.steps\" = [\"many\"]\n"),
                {"grid key 'train.steps'", "many"});
}

TEST_F(HostileInput, GridOverTheRunName) {
  ExpectRefused(Sweep("[grid]\nname = [\"a\", \"b\"]\n"),
                {"grid key 'name'", "cannot be swept"});
}

// -------- plot

TEST_F(HostileInput, PlotOfAMissingFolder) {
  ExpectRefused(
      "plot " + Quote(dir_ + "/absent") + " --out " + Quote(dir_ + "/f.png"),
      {"is not a directory", "absent"});
}

TEST_F(HostileInput, PlotOfAFolderWithoutRuns) {
  fs::create_directories(dir_ + "/empty");
  ExpectRefused(
      "plot " + Quote(dir_ + "/empty") + " --out " + Quote(dir_ + "/f.png"),
      {"holds no run directory", "empty"});
}

TEST_F(HostileInput, PlotOfASingleTaskRunOnly) {
  ExpectRefused("plot " + Quote(single_) + " --out " + Quote(dir_ + "/f.png"),
                {"has per-iteration evaluations"});
}

}  // namespace
}  // namespace dsf
