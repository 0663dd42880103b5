// The reliability guarantees of the `dsf` binary (README, "What dsf
// guarantees"), each through the real binary: a run directory is locked,
// resuming a finished run changes nothing, checkpoint files are verified,
// a config edited before --resume is refused, nothing large is allocated
// before the memory limit is checked, config files that are not regular or
// too large are refused before reading, and the command line refuses empty
// values and unknown words by name.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "dsf/cli/binary_test.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// Every file under dir (lock files included) with its bytes.
std::map<std::string, std::string> Snapshot(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) {
      files[fs::relative(entry.path(), dir).string()] =
          *ReadFile(entry.path().string());
    }
  }
  return files;
}

// Flips one bit of a file, in place.
void FlipBit(const std::string& path, size_t byte, int bit) {
  std::string bytes = *ReadFile(path);
  ASSERT_LT(byte, bytes.size()) << path;
  bytes[byte] = static_cast<char>(bytes[byte] ^ (1 << bit));
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

std::string Source() {
  const char* source = std::getenv("DSF_SOURCE_DIR");
  return source != nullptr ? source : "";
}

class Reliability : public BinaryTest {
 protected:
  void SetUp() override {
    BinaryTest::SetUp();
    ASSERT_FALSE(Source().empty()) << "DSF_SOURCE_DIR is set by ctest";
  }

  // Tabular SFOLS on Deep Sea Treasure, a few seconds: policy files in the
  // checkpoint, name r, under dir_/<folder>.
  std::string TabularRun(const std::string& folder,
                         const std::string& extra = "") {
    return "train '" + Source() +
           "/configs/dst_sfols.toml' --set train.steps=5000 "
           "--set ols.max_iterations=3 --set eval.test_tasks=4 "
           "--set name=r --progress none --out '" +
           dir_ + "/" + folder + "' " + extra;
  }

  // A small SFDQN outer run: a learner file (replay buffer) per iteration.
  std::string DeepRun(const std::string& folder) {
    const std::string l = " --set learner.sfdqn.";
    return "train '" + Source() + "/configs/dst_sfols.toml'" +
           " --set learner.kind=sfdqn" + l + "network.hidden=16" + l +
           "batch_size=16" + l + "learning_starts=32" + l +
           "replay.capacity=2000" + l + "target_every=50" +
           " --set train.steps=200 --set ols.max_iterations=4"
           " --set eval.test_tasks=4 --set eval.episodes=1 --set name=r"
           " --progress none --out '" +
           dir_ + "/" + folder + "'";
  }

  static bool KilledBySigkill(const Outcome& o) {
    return o.code == 128 + 9 || o.code == -1;
  }
};

// An exclusive flock held by this test process: to the binary it is
// "another process", and its PID is ours.
class HeldLock {
 public:
  explicit HeldLock(const std::string& dir)
      : fd_(::open((dir + "/lock").c_str(), O_RDWR | O_CREAT, 0644)) {
    EXPECT_GE(fd_, 0);
    EXPECT_EQ(::flock(fd_, LOCK_EX | LOCK_NB), 0);
  }
  ~HeldLock() { ::close(fd_); }

 private:
  int fd_;
};

TEST_F(Reliability, ALockedRunDirectoryIsRefusedAndNamesTheHolder) {
  // a run killed in iteration 2 leaves a checkpoint to resume
  const Outcome killed = RunDsf("DSF_TEST_KILL_IN_ITERATION=2", TabularRun("a"));
  ASSERT_TRUE(KilledBySigkill(killed)) << killed.code << killed.err;
  const std::string run = dir_ + "/a/r";
  ASSERT_TRUE(fs::exists(run + "/lock"));
  const auto before = Snapshot(run);
  {
    HeldLock held(run);
    const std::string pid = "process " + std::to_string(::getpid());
    ExpectUserError(RunDsf("", "train --resume '" + run + "'"),
                  {"run directory '" + run + "' is in use by " + pid});
    ExpectUserError(RunDsf("", TabularRun("a", "--overwrite")),
                  {"is in use by " + pid});
    EXPECT_EQ(Snapshot(run), before) << "a refused process changed the run";
  }
  // the lock of the killed first process did not block, and ours is gone
  const Outcome resumed = RunDsf("", "train --resume '" + run + "'");
  EXPECT_EQ(resumed.code, 0) << resumed.err;
}

TEST_F(Reliability, TwoResumesAtOnceRunTheRestOnce) {
  // Two real processes start together on one killed run: the first to
  // take the lock resumes it, the other is refused while it runs (or, if
  // it came only after the end, finds the run complete). Either way
  // eval.csv has every row once, as the uninterrupted run's (without the
  // lock both appended: 270,001 lines against 150,001 at a larger
  // budget).
  const std::string budget = "--set train.steps=300000";
  const Outcome killed =
      RunDsf("DSF_TEST_KILL_IN_ITERATION=1", TabularRun("b", budget));
  ASSERT_TRUE(KilledBySigkill(killed)) << killed.err;
  const std::string run = dir_ + "/b/r";
  const std::string both =
      "( '" + std::string(DSF_BINARY) + "' train --resume '" + run +
      "' >'" + dir_ + "/1.out' 2>&1; echo $? >'" + dir_ + "/1.rc' ) & ( '" +
      DSF_BINARY + "' train --resume '" + run + "' >'" + dir_ +
      "/2.out' 2>&1; echo $? >'" + dir_ + "/2.rc' ) & wait";
  ASSERT_EQ(std::system(both.c_str()), 0);
  const std::string out1 = *ReadFile(dir_ + "/1.out"),
                    out2 = *ReadFile(dir_ + "/2.out");
  EXPECT_EQ(*ReadFile(dir_ + "/1.rc") + *ReadFile(dir_ + "/2.rc"),
            out1.find("is in use") != std::string::npos ? "2\n0\n"
            : out2.find("is in use") != std::string::npos ? "0\n2\n"
                                                           : "0\n0\n")
      << out1 << out2;
  const int resumed = (out1.find("resumed after") != std::string::npos) +
                      (out2.find("resumed after") != std::string::npos);
  EXPECT_EQ(resumed, 1) << out1 << out2;
  ASSERT_EQ(RunDsf("", TabularRun("whole", budget)).code, 0);
  EXPECT_EQ(*ReadFile(run + "/eval.csv"), *ReadFile(dir_ + "/whole/r/eval.csv"));
}

TEST_F(Reliability, ALockedSweepDirectoryIsRefused) {
  const std::string sweep = dir_ + "/s.toml";
  std::ofstream(sweep) << "base = '" + Source() +
                              "/configs/dst_sfols.toml'\n"
                              "[train]\nsteps = 2000\n[ols]\n"
                              "max_iterations = 2\n[eval]\ntest_tasks = 2\n"
                              "[grid]\nseed = [0, 1]\n";
  fs::create_directories(dir_ + "/out/s");
  HeldLock held(dir_ + "/out/s");
  const Outcome o =
      RunDsf("", "sweep '" + sweep + "' --out '" + dir_ + "/out'");
  ExpectUserError(o, {"sweep directory", "is in use by process " +
                                           std::to_string(::getpid())});
  EXPECT_FALSE(fs::exists(dir_ + "/out/s/summary.csv"));
}

TEST_F(Reliability, TwoSweepsAtOnceRunEachRunOnce) {
  // Without the sweep lock both processes ran all four runs ("0 failed").
  // Now the second is refused while the first runs (or, if it came after
  // the end, finds every run finished): each run is launched once.
  const std::string sweep =
      "sweep '" + Source() + "/configs/sweeps/dst_tabular.toml' --out '" +
      dir_ + "/out' --progress none";
  const std::string both =
      "( '" + std::string(DSF_BINARY) + "' " + sweep + " >'" + dir_ +
      "/1.out' 2>&1; echo $? >'" + dir_ + "/1.rc' ) & ( '" + DSF_BINARY +
      "' " + sweep + " >'" + dir_ + "/2.out' 2>&1; echo $? >'" + dir_ +
      "/2.rc' ) & wait";
  ASSERT_EQ(std::system(both.c_str()), 0);
  const std::string outs =
      *ReadFile(dir_ + "/1.out") + *ReadFile(dir_ + "/2.out");
  const std::string codes = *ReadFile(dir_ + "/1.rc") + *ReadFile(dir_ + "/2.rc");
  EXPECT_TRUE(codes == "0\n2\n" || codes == "2\n0\n" || codes == "0\n0\n")
      << codes << outs;
  if (codes != "0\n0\n") {
    EXPECT_NE(outs.find("sweep directory"), std::string::npos) << outs;
    EXPECT_NE(outs.find("is in use by process"), std::string::npos) << outs;
  }
  int launches = 0, runs = 0;
  for (const auto& entry : fs::directory_iterator(dir_ + "/out/dst_tabular")) {
    const std::string log = entry.path().string() + "/console.log";
    if (!fs::exists(log)) continue;
    ++runs;
    const std::string text = *ReadFile(log);
    for (size_t at = text.find("[sweep] launch:"); at != std::string::npos;
         at = text.find("[sweep] launch:", at + 1)) {
      ++launches;
    }
  }
  EXPECT_EQ(runs, 4);
  EXPECT_EQ(launches, 4) << outs;
}

TEST_F(Reliability, ResumingAFinishedRunChangesNothing) {
  ASSERT_EQ(RunDsf("", TabularRun("c")).code, 0);
  const std::string run = dir_ + "/c/r";
  const auto before = Snapshot(run);
  const Outcome o = RunDsf("", "train --resume '" + run + "'");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("is complete"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("nothing changed"), std::string::npos) << o.out;
  EXPECT_EQ(Snapshot(run), before);
}

TEST_F(Reliability, AResumeAfterTheLastIterationKeepsTheExpectedReturn) {
  // A run killed after its last checkpoint and before summary.json: the
  // resumed run finds no task left and writes the summary with the last
  // iteration's expected return (it wrote 0 before the checkpoint carried
  // it). Made from a finished run: no summary, the flag cleared.
  ASSERT_EQ(RunDsf("", TabularRun("d")).code, 0);
  const std::string run = dir_ + "/d/r";
  const std::string summary = *ReadFile(run + "/summary.json");
  ASSERT_EQ(summary.find("\"expected_return\": 0.0"), std::string::npos);
  fs::remove(run + "/summary.json");
  auto checkpoint = ReadCheckpoint(run);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  ASSERT_TRUE(checkpoint->finished);
  checkpoint->finished = false;
  ASSERT_TRUE(WriteCheckpoint(run, *checkpoint).ok());
  const Outcome o = RunDsf("", "train --resume '" + run + "'");
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string resumed = *ReadFile(run + "/summary.json");
  // equal but for the wall time of this session
  const auto field = [](const std::string& json, const std::string& key) {
    const size_t at = json.find("\"" + key + "\"");
    return json.substr(at, json.find('\n', at) - at);
  };
  EXPECT_EQ(field(resumed, "expected_return"), field(summary, "expected_return"));
  EXPECT_EQ(field(resumed, "iterations"), field(summary, "iterations"));
}

TEST_F(Reliability, AFlippedBitInAnyCheckpointFileIsRefused) {
  ASSERT_EQ(RunDsf("", TabularRun("f")).code, 0);
  const std::string run = dir_ + "/f/r";
  ASSERT_TRUE(fs::exists(run + "/checkpoint/policy_0.bin"));
  for (const char* name : {"policy_0.bin", "state.json"}) {
    const std::string file = name;
    SCOPED_TRACE(file);
    const std::string copy = dir_ + "/copy_" + file;
    fs::copy(run, copy, fs::copy_options::recursive);
    const std::string path = copy + "/checkpoint/" + file;
    // a bit in the middle of the file: a table entry, a number in the JSON
    FlipBit(path, fs::file_size(path) / 2, 0);
    for (const std::string& command :
         {"eval '" + copy + "'", "transfer '" + copy + "' --w 0.5,0.5"}) {
      SCOPED_TRACE(command);
      const Outcome o = RunDsf("", command);
      EXPECT_EQ(o.code, 2) << o.out << o.err;
      EXPECT_TRUE(o.err.find("checksum mismatch") != std::string::npos ||
                  o.err.find("malformed checkpoint") != std::string::npos)
          << o.err;
      EXPECT_NE(o.err.find(file), std::string::npos) << o.err;
    }
  }
  // the untouched run still evaluates
  EXPECT_EQ(RunDsf("", "eval '" + run + "'").code, 0);
}

TEST_F(Reliability, AFlippedBitInALearnerFileStopsTheResume) {
  const Outcome killed =
      RunDsf("DSF_TEST_KILL_IN_ITERATION=2", DeepRun("g"));
  ASSERT_TRUE(KilledBySigkill(killed)) << killed.err;
  const std::string run = dir_ + "/g/r";
  const std::string learner = run + "/checkpoint/learner_1.bin";
  ASSERT_TRUE(fs::exists(learner));
  FlipBit(learner, fs::file_size(learner) / 2, 3);
  const auto before = Snapshot(run);
  ExpectUserError(RunDsf("", "train --resume '" + run + "'"),
                {"learner_1.bin", "checksum mismatch", "--overwrite"});
  EXPECT_EQ(Snapshot(run), before);
}

TEST_F(Reliability, AConfigEditedBeforeResumeIsRefusedByKey) {
  const Outcome killed = RunDsf("DSF_TEST_KILL_IN_ITERATION=2", TabularRun("h"));
  ASSERT_TRUE(KilledBySigkill(killed)) << killed.err;
  const std::string run = dir_ + "/h/r";
  std::string config = *ReadFile(run + "/config.toml");
  const size_t seed = config.find("\nseed = 0\n");
  ASSERT_NE(seed, std::string::npos) << config;
  config.replace(seed, 10, "\nseed = 7\n");
  const size_t steps = config.find("steps = 5000");
  ASSERT_NE(steps, std::string::npos);
  config.replace(steps, 12, "steps = 6000");
  std::ofstream(run + "/config.toml", std::ios::trunc) << config;
  const auto before = Snapshot(run);
  ExpectUserError(RunDsf("", "train --resume '" + run + "'"),
                {"config.toml was changed after the run started",
                 "seed (0 -> 7)", "train.steps (5000 -> 6000)"});
  ExpectUserError(RunDsf("", "eval '" + run + "'"), {"seed (0 -> 7)"});
  EXPECT_EQ(Snapshot(run), before);
}

TEST_F(Reliability, ConfigAllocatesNothingAndTrainChecksTheMemoryLimit) {
  const std::string base = "'" + Source() + "/configs/paper/base.toml'";
  const std::string huge = " --set learner.sfdqn.replay.capacity=1000000000";
  // above the default limit: refused with the sizes, by config and train
  for (const char* name : {"config", "train"}) {
    const std::string command = name;
    SCOPED_TRACE(command);
    const auto start = std::chrono::steady_clock::now();
    const Outcome o = RunDsf("", command + " " + base + huge + " --out '" +
                                     dir_ + "/runs'");
    const double seconds = std::chrono::duration<double>(
                               std::chrono::steady_clock::now() - start)
                               .count();
    ExpectUserError(o, {"replay buffer", "1e+09 transitions", "GiB",
                      "memory_limit_gib"});
    EXPECT_LT(seconds, 30.0) << "refusing must not allocate first";
  }
  EXPECT_FALSE(fs::exists(dir_ + "/runs"));
  // below a raised limit, `config` still allocates nothing: it runs under
  // a 3 GiB address-space limit although the buffer would take ~64 GiB
  const Outcome o = RunDsf("ulimit -v 3145728;",
                           "config " + base + huge +
                               " --set memory_limit_gib=100");
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("capacity = 1000000000"), std::string::npos);
}

TEST_F(Reliability, ConfigFilesThatAreNotRegularOrTooLargeAreRefused) {
  const auto quick = [&](const std::string& path,
                         std::initializer_list<std::string> parts) {
    SCOPED_TRACE(path);
    const auto start = std::chrono::steady_clock::now();
    ExpectUserError(RunDsf("", "config '" + path + "'"), parts);
    EXPECT_LT(std::chrono::duration<double>(
                  std::chrono::steady_clock::now() - start)
                  .count(),
              30.0);
  };
  quick("/dev/zero", {"/dev/zero", "not a regular file"});
  const std::string fifo = dir_ + "/fifo.toml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  quick(fifo, {"fifo.toml", "not a regular file"});
  const std::string big = dir_ + "/big.toml";
  std::ofstream(big) << "w = [" << std::string(2 << 20, ' ') << "0.5]\n";
  quick(big, {"big.toml", "bytes", "1048576"});
  // a sweep file too
  ExpectUserError(RunDsf("", "sweep /dev/zero"), {"sweep file", "not a regular"});
}

TEST_F(Reliability, AHugeValueIsQuotedInPartOnly) {
  // a 0.9 MB w, under the size limit: the message that quotes it is cut
  std::string w = "w = [";
  for (int i = 0; i < 150000; ++i) w += "0.1, ";
  const std::string path = dir_ + "/w.toml";
  std::ofstream(path) << "env = \"deep_sea_treasure\"\n" << w << "0.1]\n";
  const Outcome o = RunDsf("", "config '" + path + "'");
  EXPECT_EQ(o.code, 2) << o.err.substr(0, 500);
  EXPECT_LT(o.err.size(), 2500u);
  EXPECT_NE(o.err.find("characters left out"), std::string::npos)
      << o.err.substr(0, 500);
}

TEST_F(Reliability, ASweepGridKeyWrittenTwiceIsRefused) {
  const std::string sweep = dir_ + "/twice.toml";
  std::ofstream(sweep) << "base = '" + Source() +
                              "/configs/dst_sfols.toml'\n"
                              "[grid]\n\"train.steps\" = [100, 200]\n"
                              "train.steps = [300]\n";
  const Outcome o = RunDsf("", "sweep '" + sweep + "' --list");
  ExpectUserError(o, {"twice.toml:4", "grid.train.steps", "given twice",
                    "line 3"});
}

TEST_F(Reliability, PlotOfAMetricsFileWithBinaryBytesNamesFileAndLine) {
  ASSERT_EQ(RunDsf("", TabularRun("p")).code, 0);
  const std::string run = dir_ + "/p/r";
  {
    std::ofstream metrics(run + "/metrics.csv", std::ios::app | std::ios::binary);
    metrics << "1,2,eval/expected_return,\xff\xfe\x01\n";
  }
  const Outcome o = RunDsf("", "plot '" + run + "' --out '" + dir_ + "/p.png'");
  ExpectUserError(o, {"metrics.csv:", "not UTF-8"});
  EXPECT_EQ(o.err.find("Traceback"), std::string::npos) << o.err;
}

TEST_F(Reliability, EmptyOutIsRefused) {
  const std::string config = "'" + Source() + "/configs/dst_sfols.toml'";
  ExpectUserError(RunDsf("", "train " + config + " --out ''"),
                {"--out", "empty value"});
  ExpectUserError(RunDsf("", "config " + config + " --out ''"), {"--out"});
  ExpectUserError(RunDsf("", "sweep '" + Source() +
                               "/configs/sweeps/dst_tabular.toml' --out ''"),
                {"--out", "empty value"});
  ExpectUserError(RunDsf("", "rollout deep_sea_treasure --out ''"),
                {"--out", "a file name"});
  EXPECT_FALSE(fs::exists("runs/deep_sea_treasure__sfols__tabular_sf_neutral__seed0/lock"));
}

TEST_F(Reliability, UnknownCommandsAndIntegerRangesAreNamed) {
  ExpectUserError(RunDsf("", "frobnicate"),
                {"unknown command 'frobnicate'", "train", "sweep", "plot"});
  const Outcome jobs = RunDsf(
      "", "sweep '" + Source() + "/configs/sweeps/dst_tabular.toml' --jobs 0");
  ExpectUserError(jobs, {"--jobs", "0", "2147483647"});
  EXPECT_EQ(jobs.err.find("1797693"), std::string::npos) << jobs.err;
  EXPECT_EQ(jobs.err.find("0.000000"), std::string::npos) << jobs.err;
  const Outcome episodes = RunDsf("", "eval '" + dir_ + "' --episodes -3");
  ExpectUserError(episodes, {"--episodes", "-3", "2147483647"});
  EXPECT_EQ(episodes.err.find("1797693"), std::string::npos) << episodes.err;
}

}  // namespace
}  // namespace dsf
