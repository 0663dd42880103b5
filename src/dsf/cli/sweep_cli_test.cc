// `dsf sweep` through the real binary (DSF_BINARY) on the 4-run tabular
// sweep configs/sweeps/dst_tabular.toml: it completes with summary.csv
// complete, a re-run starts nothing, a failed run is reported while the
// others finish, a killed sweep finishes only the missing runs, and under
// `mpirun -np 2` (DSF_MPIEXEC, defined when the build found MPI) every run
// is done once and summary.csv equals the one-process sweep's.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsf/cli/binary_test.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// The example sweep's runs, in plan order (run i goes to MPI rank i % 2).
const std::vector<std::string> kRuns = {
    "deep_sea_treasure__sfols__tabular_sf_neutral__seed0",
    "deep_sea_treasure__sfols__tabular_sf_neutral__seed1",
    "deep_sea_treasure__wcpi__tabular_sf_neutral__seed0",
    "deep_sea_treasure__wcpi__tabular_sf_neutral__seed1"};

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

int CountOf(const std::string& text, const std::string& part) {
  int n = 0;
  for (size_t at = text.find(part); at != std::string::npos;
       at = text.find(part, at + 1)) {
    ++n;
  }
  return n;
}

std::string Text(const std::string& path) {
  auto text = ReadFile(path);
  return text.ok() ? *text : "";
}

// summary.csv without its last column (wall_seconds, the only timing).
std::string WithoutWallTime(const std::string& csv) {
  std::istringstream in(csv);
  std::string out;
  for (std::string line; std::getline(in, line);) {
    out += line.substr(0, line.rfind(',')) + "\n";
  }
  return out;
}

#ifndef DSF_MPIEXEC
// A build without MPI skips the MPI tests only where MPI is absent: with
// mpirun installed (tools/setup.sh installs OpenMPI, as CI does) the build
// should have found it, so the test fails instead of passing silently.
void NoMpiInThisBuild() {
  if (std::system("command -v mpirun >/dev/null 2>&1") == 0) {
    ADD_FAILURE() << "mpirun is installed but this build has no MPI: install "
                     "libopenmpi-dev (tools/setup.sh does) and reconfigure";
  }
}
#endif

class SweepBinary : public BinaryTest {
 protected:
  void SetUp() override {
    BinaryTest::SetUp();
    const char* source = std::getenv("DSF_SOURCE_DIR");
    sweep_ =
        std::string(source ? source : ".") + "/configs/sweeps/dst_tabular.toml";
  }

  // Runs `prefix dsf args` (prefix: environment assignments or a
  // launcher), stdout and stderr captured.
  Outcome Run(const std::string& prefix, const std::string& args) {
    return RunDsf(prefix, args);
  }
  // `dsf sweep` of the example into `out` (a folder under the test's).
  Outcome Sweep(const std::string& out, const std::string& extra = "",
                const std::string& prefix = "") {
    return Run(prefix, "sweep '" + sweep_ + "' --out '" + dir_ + "/" + out +
                           "' " + extra);
  }
#ifdef DSF_MPIEXEC
  Outcome MpiSweep(const std::string& out, const std::string& mpi_extra = "") {
    return Sweep(out, "",
                 std::string("'") + DSF_MPIEXEC +
                     "' --allow-run-as-root --oversubscribe -np 2 " +
                     mpi_extra);
  }
#endif

  std::string RunDir(const std::string& out, const std::string& run) const {
    return dir_ + "/" + out + "/dst_tabular/" + run;
  }
  std::string Csv(const std::string& out) const {
    return Text(dir_ + "/" + out + "/dst_tabular/summary.csv");
  }
  bool Finished(const std::string& out, const std::string& run) const {
    return fs::exists(RunDir(out, run) + "/summary.json");
  }
  // Times the sweep started a child for the run (one header line each).
  int Launches(const std::string& out, const std::string& run) const {
    return CountOf(Text(RunDir(out, run) + "/console.log"), "[sweep] launch:");
  }
  fs::file_time_type SummaryTime(const std::string& out,
                                 const std::string& run) const {
    return fs::last_write_time(RunDir(out, run) + "/summary.json");
  }

  // Every run finished, each launched `launches` times at most, and
  // summary.csv holding one row per iteration of each.
  void ExpectComplete(const std::string& out) {
    const std::string csv = Csv(out);
    ASSERT_FALSE(csv.empty());
    EXPECT_EQ(csv.substr(0, csv.find('\n')),
              "run,algorithm,seed,iteration,expected_return,smp_value,"
              "bias_mean,bias_median,bias_p10,bias_p90,bias_max,eum,"
              "hypervolume,sparsity,igd,max_utility_loss,steps,wall_seconds");
    int rows = 0;
    for (const std::string& run : kRuns) {
      ASSERT_TRUE(Finished(out, run)) << run;
      // iterations from the run's own summary.json
      const std::string summary = Text(RunDir(out, run) + "/summary.json");
      const size_t at = summary.find("\"iterations\": ");
      ASSERT_NE(at, std::string::npos) << summary;
      const int iterations = std::atoi(summary.c_str() + at + 14);
      EXPECT_GE(iterations, 1);
      EXPECT_LE(iterations, 3);  // max_iterations of the sweep file
      EXPECT_EQ(CountOf(csv, "\n" + run + ","), iterations) << run << csv;
      for (int k = 1; k <= iterations; ++k) {
        // algorithm and seed columns, then the iteration
        const std::string algorithm = Contains(run, "wcpi") ? "wcpi" : "sfols";
        const std::string seed = run.substr(run.size() - 1);
        EXPECT_TRUE(Contains(csv, "\n" + run + "," + algorithm + "," + seed +
                                      "," + std::to_string(k) + ","))
            << run << " iteration " << k << "\n"
            << csv;
      }
      rows += iterations;
    }
    EXPECT_EQ(CountOf(csv, "\n"), rows + 1);
    // Deep Sea Treasure's front is known, so every row has all five MORL
    // metrics (columns 11-15)
    std::istringstream lines(csv);
    std::string line;
    std::getline(lines, line);
    while (std::getline(lines, line)) {
      std::vector<std::string> cells;
      std::istringstream in(line);
      for (std::string cell; std::getline(in, cell, ',');) {
        cells.push_back(cell);
      }
      ASSERT_EQ(cells.size(), 18u) << line;
      for (int c = 11; c <= 15; ++c) EXPECT_FALSE(cells[c].empty()) << line;
    }
  }

  // The summary over seeds that `dsf sweep` printed, and comparison.json
  // beside summary.csv: every algorithm × iteration of summary.csv with
  // its 2 seeds, and wcpi − sfols at each seed's last row of summary.csv,
  // its 95% t interval with 1 dof (t = 12.71).
  void ExpectSeedSummary(const std::string& out, const std::string& printed) {
    EXPECT_TRUE(Contains(printed,
                         "  over seeds: mean ± std (sample std, n − 1)"))
        << printed;
    EXPECT_TRUE(Contains(printed,
                         "  algorithm  iteration  seeds  expected return"))
        << printed;
    EXPECT_TRUE(Contains(printed,
                         "  wcpi − sfols at the final iteration, paired by "
                         "seed (2 pairs: seeds 0, 1); 95% CI: Student t, 1 "
                         "dof (t = 12.71)"))
        << printed;
    EXPECT_TRUE(Contains(printed, "    expected return  ")) << printed;
    EXPECT_TRUE(Contains(printed, "    mean bias  ")) << printed;
    EXPECT_TRUE(Contains(printed, "comparison.json")) << printed;

    // each run's last row of summary.csv: expected return (column 4) and
    // mean bias (column 6)
    std::map<std::string, std::pair<double, double>> last;
    std::istringstream lines(Csv(out));
    std::string line;
    std::getline(lines, line);
    while (std::getline(lines, line)) {
      std::vector<std::string> cells;
      std::istringstream in(line);
      for (std::string cell; std::getline(in, cell, ',');) {
        cells.push_back(cell);
      }
      last[cells[0]] = {std::stod(cells[4]), std::stod(cells[6])};
    }
    const std::string json_text =
        Text(dir_ + "/" + out + "/dst_tabular/comparison.json");
    ASSERT_FALSE(json_text.empty());
    const auto json = nlohmann::json::parse(json_text);
    ASSERT_EQ(json["groups"].size(), 2u);
    EXPECT_EQ(json["groups"][1]["keys"]["algorithm"], "wcpi");
    EXPECT_EQ(json["groups"][0]["seeds"].size(), 2u);
    ASSERT_EQ(json["differences"].size(), 2u);
    for (int m = 0; m < 2; ++m) {
      const auto& d = json["differences"][m];
      EXPECT_EQ(d["metric"], m == 0 ? "expected_return" : "bias_mean");
      EXPECT_EQ(d["difference"], "wcpi - sfols");
      ASSERT_EQ(d["values"].size(), 2u);
      for (int seed = 0; seed < 2; ++seed) {
        const auto of = [&](int run) {
          const auto& [ret, bias] = last[kRuns[run]];
          return m == 0 ? ret : bias;
        };
        // kRuns: sfols seed 0, 1, then wcpi seed 0, 1
        EXPECT_NEAR(d["values"][seed].get<double>(), of(2 + seed) - of(seed),
                    1e-9)
            << d;
      }
      // mean ± 12.7062 · |d0 − d1| / 2 (std |d0 − d1| / √2, over √2)
      const double d0 = d["values"][0], d1 = d["values"][1];
      const double half = 12.7062047 * std::fabs(d0 - d1) / 2.0;
      EXPECT_NEAR(d["ci95"]["low"].get<double>(), (d0 + d1) / 2 - half, 1e-6);
      EXPECT_NEAR(d["ci95"]["high"].get<double>(), (d0 + d1) / 2 + half,
                  1e-6);
      EXPECT_EQ(d["ci95"]["dof"], 1);
    }
  }

  // `dsf train` of the sweep's base with a tiny budget into the sweep
  // directory under `out`: a run directory of another config than the
  // sweep's (kRuns[0], or another with `sets`).
  Outcome TrainSmallRun(const std::string& out, const std::string& sets = "") {
    const char* source = std::getenv("DSF_SOURCE_DIR");
    return Run("", "train '" + std::string(source ? source : ".") +
                       "/configs/dst_sfols.toml' --set train.steps=10 --set "
                       "ols.max_iterations=1 --set eval.test_tasks=1 " +
                       sets + " --out '" + dir_ + "/" + out +
                       "/dst_tabular' --progress none");
  }

  // The one-process sweep of the example, two runs at a time.
  std::string Reference() {
    const Outcome o = Sweep("reference", "--jobs 2");
    EXPECT_EQ(o.code, 0) << o.out << o.err;
    return Csv("reference");
  }

  std::string sweep_;
};

TEST_F(SweepBinary, FourRunSweepCompletesAndARerunStartsNothing) {
  const Outcome first = Sweep("a", "--jobs 2");
  ASSERT_EQ(first.code, 0) << first.out << first.err;
  ExpectComplete("a");
  for (const std::string& run : kRuns) {
    EXPECT_EQ(Launches("a", run), 1) << run;
    EXPECT_TRUE(Contains(first.out, "start  " + run)) << first.out;
    EXPECT_TRUE(Contains(first.out, "done   " + run)) << first.out;
    // with the child's wall and CPU time
    EXPECT_TRUE(Contains(first.out.substr(first.out.find("done   " + run)),
                         " s, CPU "))
        << first.out;
    // the child's console output is in its run directory
    EXPECT_TRUE(
        Contains(Text(RunDir("a", run) + "/console.log"), "run " + run + ": "));
  }
  EXPECT_TRUE(Contains(first.out, "4/4 done, ETA")) << first.out;
  EXPECT_TRUE(Contains(first.out, " wall, the runs' CPU ")) << first.out;
  EXPECT_TRUE(Contains(first.out, "0 finished before, 4 to run, 2 at a time"))
      << first.out;
  ExpectSeedSummary("a", first.out);

  std::map<std::string, fs::file_time_type> times;
  for (const std::string& run : kRuns) times[run] = SummaryTime("a", run);
  const std::string csv = Csv("a");
  const Outcome again = Sweep("a");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_TRUE(Contains(again.out, "4 finished before, 0 to run")) << again.out;
  EXPECT_FALSE(Contains(again.out, "start ")) << again.out;
  for (const std::string& run : kRuns) {
    EXPECT_EQ(Launches("a", run), 1) << run;
    EXPECT_EQ(SummaryTime("a", run), times[run]) << run;
  }
  EXPECT_EQ(Csv("a"), csv);
}

TEST_F(SweepBinary, AFailedRunIsReportedAndTheOthersFinish) {
  // kRuns[1]'s child dies (SIGKILL) in its first iteration
  const Outcome o =
      Sweep("a", "--jobs 2", "DSF_TEST_SWEEP_KILL_RUN=" + kRuns[1]);
  EXPECT_EQ(o.code, 1) << o.out << o.err;
  EXPECT_TRUE(Contains(o.out, "FAILED " + kRuns[1] + ": killed by signal 9"))
      << o.out;
  // the report shows the end of its log: the iteration it died in
  EXPECT_TRUE(Contains(o.out, "iteration 1/3")) << o.out;
  EXPECT_TRUE(Contains(o.err, "error: 1 run(s) of the sweep failed")) << o.err;
  for (const std::string& run : kRuns) {
    EXPECT_EQ(Finished("a", run), run != kRuns[1]) << run;
  }
  // summary.csv holds the finished runs only
  EXPECT_EQ(CountOf(Csv("a"), "\n" + kRuns[1] + ","), 0);
  EXPECT_GE(CountOf(Csv("a"), "\n" + kRuns[0] + ","), 1);

  // without the hook the failed run resumes from its checkpoint, alone
  const Outcome again = Sweep("a", "--jobs 2");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_TRUE(Contains(again.out, "3 finished before, 1 to run")) << again.out;
  EXPECT_TRUE(Contains(again.out, "resume " + kRuns[1])) << again.out;
  ExpectComplete("a");
  for (const std::string& run : kRuns) {
    EXPECT_EQ(Launches("a", run), run == kRuns[1] ? 2 : 1) << run;
  }
  // resumed, the run's numbers are those of an uninterrupted sweep
  EXPECT_EQ(WithoutWallTime(Csv("a")), WithoutWallTime(Reference()));
}

TEST_F(SweepBinary, AKilledSweepFinishesOnlyTheMissingRuns) {
  // the sweep kills itself (SIGKILL) once two runs have finished
  const Outcome killed = Sweep("a", "", "DSF_TEST_SWEEP_STOP_AFTER=2");
  EXPECT_NE(killed.code, 0) << killed.out;
  EXPECT_TRUE(Finished("a", kRuns[0]));
  EXPECT_TRUE(Finished("a", kRuns[1]));
  EXPECT_FALSE(fs::exists(RunDir("a", kRuns[2])));
  EXPECT_FALSE(fs::exists(RunDir("a", kRuns[3])));
  const auto t0 = SummaryTime("a", kRuns[0]), t1 = SummaryTime("a", kRuns[1]);

  const Outcome again = Sweep("a", "--jobs 2");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_TRUE(Contains(again.out, "2 finished before, 2 to run")) << again.out;
  ExpectComplete("a");
  for (const std::string& run : kRuns) EXPECT_EQ(Launches("a", run), 1) << run;
  EXPECT_EQ(SummaryTime("a", kRuns[0]), t0);
  EXPECT_EQ(SummaryTime("a", kRuns[1]), t1);
}

TEST_F(SweepBinary, MpiRanksShareTheRunsAndMatchTheOneProcessSweep) {
#ifndef DSF_MPIEXEC
  NoMpiInThisBuild();
  GTEST_SKIP() << "this build has no MPI and no mpirun is installed";
#else
  const Outcome o = MpiSweep("mpi");
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  ExpectComplete("mpi");
  for (size_t i = 0; i < kRuns.size(); ++i) {
    EXPECT_EQ(Launches("mpi", kRuns[i]), 1) << kRuns[i];
    // run i on rank i % 2, as a line of that rank says
    EXPECT_TRUE(Contains(o.out, "[sweep rank " + std::to_string(i % 2) +
                                    "/2] start  " + kRuns[i]))
        << o.out;
  }
  EXPECT_TRUE(Contains(o.out,
                       "[sweep rank 0/2] sweep dst_tabular: 2 runs on "
                       "this rank"))
      << o.out;
  EXPECT_EQ(WithoutWallTime(Csv("mpi")), WithoutWallTime(Reference()));
#endif
}

TEST_F(SweepBinary, AKilledMpiSweepFinishesOnlyTheMissingRuns) {
#ifndef DSF_MPIEXEC
  NoMpiInThisBuild();
  GTEST_SKIP() << "this build has no MPI and no mpirun is installed";
#else
  // killed (each rank kills itself after its first finished run), then run
  // again: the runs finished before are not started again
  const Outcome killed = MpiSweep("killed", "-x DSF_TEST_SWEEP_STOP_AFTER=1");
  EXPECT_NE(killed.code, 0) << killed.out;
  std::map<std::string, fs::file_time_type> before;
  for (const std::string& run : kRuns) {
    if (Finished("killed", run)) before[run] = SummaryTime("killed", run);
  }
  EXPECT_GE(before.size(), 1u);
  EXPECT_LT(before.size(), kRuns.size());
  const Outcome again = MpiSweep("killed");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  ExpectComplete("killed");
  for (const auto& [run, time] : before) {
    EXPECT_EQ(Launches("killed", run), 1) << run;
    EXPECT_EQ(SummaryTime("killed", run), time) << run;
  }
#endif
}

TEST_F(SweepBinary, AStaleRunDirectoryStopsEveryMpiRankBeforeAnyRun) {
#ifndef DSF_MPIEXEC
  NoMpiInThisBuild();
  GTEST_SKIP() << "this build has no MPI and no mpirun is installed";
#else
  // kRuns[1] (rank 1's) made by another config: rank 0 must not wait for
  // rank 1 at the end, nor run its own share
  ASSERT_EQ(TrainSmallRun("a", "--set seed=1").code, 0);
  const Outcome o = MpiSweep("a");
  EXPECT_NE(o.code, 0) << o.out;
  EXPECT_EQ(CountOf(o.err, "holds a run of a different config"), 2) << o.err;
  for (const std::string& run : {kRuns[0], kRuns[2], kRuns[3]}) {
    EXPECT_FALSE(fs::exists(RunDir("a", run))) << run;
  }
#endif
}

TEST_F(SweepBinary, ListPrintsTheRunsWithoutRunningThem) {
  const Outcome o = Sweep("a", "--list");
  ASSERT_EQ(o.code, 0) << o.err;
  std::string expected;
  for (const std::string& run : kRuns) expected += run + "\n";
  EXPECT_EQ(o.out, expected + "4 runs in " + dir_ + "/a/dst_tabular\n");
  EXPECT_FALSE(fs::exists(dir_ + "/a"));
}

TEST_F(SweepBinary, UserErrorsExitWithTwoAndSayWhatIsWrong) {
  const auto expect_user_error = [](const Outcome& o,
                                    std::initializer_list<std::string> parts) {
    EXPECT_EQ(o.code, 2) << o.out << o.err;
    EXPECT_EQ(o.err.rfind("error: ", 0), 0u) << o.err;
    for (const std::string& part : parts) {
      EXPECT_TRUE(Contains(o.err, part))
          << "missing '" << part << "' in " << o.err;
    }
  };
  expect_user_error(Run("", "sweep '" + dir_ + "/absent.toml'"),
                    {"cannot open sweep file", "absent.toml"});
  expect_user_error(Run("", "sweep"), {"FILE"});
  expect_user_error(Sweep("a", "--jobs 0"), {"jobs"});
  const std::string bad = dir_ + "/bad.toml";
  ASSERT_TRUE(WriteFileAtomic(bad,
                              "env = \"deep_sea_treasure\"\n"
                              "algorithm = \"sfols\"\n"
                              "[grid]\nrisk = [\"cvar(0.25)\"]\n")
                  .ok());
  expect_user_error(Run("", "sweep '" + bad + "' --out '" + dir_ + "'"),
                    {"grid point 1 (risk=cvar(0.25))", "neutral"});
  EXPECT_FALSE(fs::exists(dir_ + "/bad"));  // nothing ran

  // a run directory of the same name left by another config: `dsf train`
  // of the sweep's base with a smaller budget
  const Outcome trained = TrainSmallRun("a");
  ASSERT_EQ(trained.code, 0) << trained.err;
  ASSERT_TRUE(fs::exists(RunDir("a", kRuns[0]) + "/config.toml"));
  expect_user_error(Sweep("a"), {"holds a run of a different config",
                                 "train.steps (10 -> 2000)"});
  EXPECT_FALSE(fs::exists(RunDir("a", kRuns[1])));  // nothing started
}

}  // namespace
}  // namespace dsf
