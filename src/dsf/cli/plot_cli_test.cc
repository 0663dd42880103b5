// `dsf transfer`, `dsf eval` and `dsf plot` through the real binary
// (DSF_BINARY) on tiny Deep Sea Treasure runs: the numbers they print
// against the known front (docs/design.md §4.1) and the run's own eval.csv, the
// PNG they write, and exit code 2 with a message for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/cli/binary_test.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

class PlotCli : public BinaryTest {
 protected:
  // Runs `env dsf args` (args shell-quoted by the caller).
  Outcome Dsf(const std::string& args, const std::string& env = "") {
    return RunDsf(env, args);
  }

  // Trains configs/<name> with overrides into dir_/<folder>; returns the
  // quoted run directory.
  std::string Train(const std::string& name, const std::string& sets,
                    const std::string& folder = "runs") {
    const Outcome o =
        Dsf("train '" + SourceDir() + "/configs/" + name + "' --out '" + dir_ +
            "/" + folder + "' --progress none " + sets);
    EXPECT_EQ(o.code, 0) << o.err;
    const std::string marker = "outputs in ";
    const size_t at = o.out.rfind(marker);
    EXPECT_NE(at, std::string::npos) << o.out;
    if (at == std::string::npos) return "''";
    std::string run = o.out.substr(at + marker.size());
    run = run.substr(0, run.find('\n'));
    return "'" + run + "'";
  }

  void ExpectUserError(const Outcome& o,
                       std::initializer_list<std::string> parts) {
    EXPECT_EQ(o.code, 2) << o.out << o.err;
    EXPECT_EQ(o.err.rfind("error: ", 0), 0u) << o.err;
    for (const std::string& part : parts) {
      EXPECT_NE(o.err.find(part), std::string::npos)
          << "missing '" << part << "' in: " << o.err;
    }
  }
};

// The number after the label of a report row ("  return   3.1936   ...").
double Row(const std::string& out, const std::string& label) {
  const std::string key = "\n  " + label + " ";
  const size_t at = ("\n" + out).find(key);
  if (at == std::string::npos) {
    ADD_FAILURE() << "no row '" << label << "' in:\n" << out;
    return std::numeric_limits<double>::quiet_NaN();
  }
  return std::stod(out.substr(at - 1 + key.size()));
}

// Deep Sea Treasure's optimal value of w at γ = 0.99: the best of the ten
// front points (T·0.99^(n−1), −(1 − 0.99^n)/0.01), all on the CCS.
double DstOptimalValue(double w0, double w1) {
  const int steps[] = {1, 3, 5, 7, 8, 9, 13, 14, 17, 19};
  double best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 10; ++i) {
    const int n = steps[i];
    best =
        std::max(best, w0 * kDeepSeaTreasures[i].value * std::pow(0.99, n - 1) -
                           w1 * (1.0 - std::pow(0.99, n)) / 0.01);
  }
  return best;
}

TEST_F(PlotCli, TransferOfAnExactCcsPrintsTheOptimalReturn) {
  const std::string run =
      Train("dst_sfols_exact.toml", "--set eval.test_tasks=3");
  // (0.5, 0.5): treasure 14.0 in 7 steps, 3.19363; (0.9, 0.1): 23.7 in 19,
  // 16.0423; (0.1, 0.9): 0.7 in 1 step, −0.83
  for (const auto& [w0, w1] : {std::pair{0.5, 0.5}, std::pair{0.9, 0.1},
                               std::pair{0.1, 0.9}, std::pair{0.35, 0.65}}) {
    const Outcome o = Dsf("transfer " + run + " --w " + std::to_string(w0) +
                          "," + std::to_string(w1));
    ASSERT_EQ(o.code, 0) << o.err;
    const double optimum = DstOptimalValue(w0, w1);
    // printed with 4 decimals
    EXPECT_NEAR(Row(o.out, "return"), optimum, 6e-5) << o.out;
    EXPECT_NEAR(Row(o.out, "exact optimum"), optimum, 6e-5) << o.out;
    EXPECT_NEAR(Row(o.out, "bias"), 0.0, 6e-5) << o.out;
    EXPECT_NE(o.out.find("library of 10 policies"), std::string::npos) << o.out;
  }
  EXPECT_NEAR(DstOptimalValue(0.5, 0.5), 3.19363, 1e-5);
}

TEST_F(PlotCli, TransferAndEvalRejectBadInputWithExitCode2) {
  const std::string run =
      Train("dst_sfols_exact.toml",
            "--set eval.test_tasks=2 --set ols.max_iterations=2");
  ExpectUserError(Dsf("transfer '" + dir_ + "/absent' --w 0.5,0.5"),
                  {"absent", "is not a directory"});
  ExpectUserError(Dsf("transfer " + run + " --w 0.2,0.3,0.5"),
                  {"--w", "3 entries", "2 features"});
  ExpectUserError(Dsf("transfer " + run + " --w 1.5,-0.5"),
                  {"--w", "is negative"});
  ExpectUserError(Dsf("transfer " + run + " --w 0.3,0.3"),
                  {"--w", "sum to 0.6", "simplex"});
  ExpectUserError(Dsf("transfer " + run + " --w 0.5,0.5 --risk 'cvar(7)'"),
                  {"--risk", "beta = 7"});
  // a run directory without its checkpoint
  const std::string plain = run.substr(1, run.size() - 2);
  fs::remove(plain + "/checkpoint/state.json");
  ExpectUserError(Dsf("transfer " + run + " --w 0.5,0.5"),
                  {"holds no checkpoint"});
  ExpectUserError(Dsf("eval " + run), {"holds no checkpoint"});
}

TEST_F(PlotCli, EvalReproducesTheLastIterationOfTheRunsEvalCsv) {
  // tabular SF (policy files read back), 3 iterations, 6 test tasks
  const std::string run =
      Train("dst_sfols.toml",
            "--set seed=4 --set train.steps=20000 --set ols.max_iterations=3 "
            "--set eval.test_tasks=6");
  const std::string plain = run.substr(1, run.size() - 2);
  const Outcome o = Dsf("eval " + run + " --out '" + dir_ + "/again.csv'");
  ASSERT_EQ(o.code, 0) << o.err;

  // the rows of iteration 3, digit for digit
  auto eval = ReadFile(plain + "/eval.csv");
  auto again = ReadFile(dir_ + "/again.csv");
  ASSERT_TRUE(eval.ok() && again.ok());
  std::istringstream lines(*eval);
  std::string line, expected;
  std::getline(lines, expected);
  expected += "\n";
  int rows = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("3,", 0) == 0) {
      expected += line + "\n";
      ++rows;
    }
  }
  EXPECT_EQ(rows, 6);
  EXPECT_EQ(*again, expected);

  // the printed expected return and mean bias are the run's last metrics
  auto metrics = ReadFile(plain + "/metrics.csv");
  ASSERT_TRUE(metrics.ok());
  const auto last = [&](const std::string& key) {
    std::istringstream in(*metrics);
    double value = std::numeric_limits<double>::quiet_NaN();
    while (std::getline(in, line)) {
      const std::string tag = "," + key + ",";
      const size_t at = line.find(tag);
      if (at != std::string::npos && line.rfind("3,", 0) == 0) {
        value = std::stod(line.substr(at + tag.size()));
      }
    }
    return value;
  };
  EXPECT_NEAR(Row(o.out, "expected return"), last("eval/expected_return"),
              6e-5);
  EXPECT_NEAR(Row(o.out, "bias mean"), last("eval/bias_mean"), 6e-5);
}

TEST_F(PlotCli, TransferAndEvalOfANativeFqfRun) {
  // DSFDQN with proposed fractions on the native engine (the default; its
  // policy files are kind 8), 2 iterations of 300 steps: `dsf eval` writes
  // the run's last eval.csv rows digit for digit and `dsf transfer` acts
  // with the library under the run's operator and under CVaR
  const std::string l = " --set learner.dsfdqn.";
  const std::string run =
      Train("dst_rdsfols_deep.toml",
            l + "fractions=proposed" + l + "num_quantiles=4" + l +
                "target_quantiles=4" + l + "eval_quantiles=4" + l +
                "proposal.num_fractions=4" + l + "network.hidden=16" + l +
                "batch_size=16" + l + "learning_starts=100" + l +
                "replay.capacity=1000 --set train.steps=300"
                " --set ols.max_iterations=2 --set eval.test_tasks=3");
  const std::string plain = run.substr(1, run.size() - 2);
  auto config = ReadFile(plain + "/config.toml");
  ASSERT_TRUE(config.ok());
  EXPECT_NE(config->find("engine = \"native\""), std::string::npos);
  const Outcome eval = Dsf("eval " + run + " --out '" + dir_ + "/again.csv'");
  ASSERT_EQ(eval.code, 0) << eval.err;
  auto rows = ReadFile(plain + "/eval.csv");
  auto again = ReadFile(dir_ + "/again.csv");
  ASSERT_TRUE(rows.ok() && again.ok());
  std::istringstream lines(*rows);
  std::string line, expected;
  std::getline(lines, expected);
  expected += "\n";
  while (std::getline(lines, line)) {
    if (line.rfind("2,", 0) == 0) expected += line + "\n";
  }
  EXPECT_EQ(std::count(expected.begin(), expected.end(), '\n'), 4);
  EXPECT_EQ(*again, expected);
  for (const char* risk : {"", " --risk 'cvar(0.25)'"}) {
    const Outcome o = Dsf("transfer " + run + " --w 0.5,0.5" + risk);
    ASSERT_EQ(o.code, 0) << o.err;
    EXPECT_TRUE(std::isfinite(Row(o.out, "return"))) << o.out;
  }
}

// Width and height from a PNG's IHDR chunk; {0, 0} if it is not a PNG.
std::pair<uint32_t, uint32_t> PngSize(const std::string& bytes) {
  const std::string signature = "\x89PNG\r\n\x1a\n";
  if (bytes.size() < 24 || bytes.compare(0, 8, signature) != 0 ||
      bytes.compare(12, 4, "IHDR") != 0) {
    return {0, 0};
  }
  const auto be32 = [&](size_t at) {
    uint32_t x = 0;
    for (size_t i = 0; i < 4; ++i) {
      x = (x << 8) | static_cast<unsigned char>(bytes[at + i]);
    }
    return x;
  };
  return {be32(16), be32(20)};
}

// The Python that `dsf plot` uses (its rule: DSF_PYTHON, /usr/bin/python3).
std::string TestPython() {
  const char* chosen = std::getenv("DSF_PYTHON");
  return chosen != nullptr ? chosen : "/usr/bin/python3";
}

TEST_F(PlotCli, PlotOfTwoAlgorithmsTimesTwoSeedsWritesAPngOfTheExpectedSize) {
  const std::string sets =
      "--set train.steps=3000 --set ols.max_iterations=3 "
      "--set wcpi.max_iterations=3 --set eval.test_tasks=4 ";
  for (const char* algorithm : {"sfols", "wcpi"}) {
    for (int seed : {0, 1}) {
      Train("dst_sfols.toml",
            sets + "--set algorithm=" + algorithm +
                " --set seed=" + std::to_string(seed),
            "sweep/runs");
    }
  }
  // the four runs found and grouped: one line per algorithm, two seeds
  // each; for bias the label names the learner too
  const std::pair<const char*, const char*> kinds[] = {
      {"return", "deep_sea_treasure: sfols (2 seeds), wcpi (2 seeds)"},
      {"bias",
       "deep_sea_treasure: sfols · tabular_sf (2 seeds), wcpi · tabular_sf "
       "(2 seeds)"}};
  for (const auto& [kind, groups] : kinds) {
    const std::string png = dir_ + "/" + kind + ".png";
    const Outcome o = Dsf("plot '" + dir_ + "/sweep' --out '" + png +
                          "' --kind " + kind + " --title 'tiny sweep'");
    ASSERT_EQ(o.code, 0) << o.out << o.err;
    EXPECT_NE(
        o.out.find("(960x660 px, kind " + std::string(kind) + ", 4 runs)"),
        std::string::npos)
        << o.out;
    EXPECT_NE(o.out.find(groups), std::string::npos) << o.out;
    auto bytes = ReadFile(png);
    ASSERT_TRUE(bytes.ok()) << png;
    // one subplot of 6.4 x 4.4 inches at 150 dpi (tools/dsf_plot.py)
    EXPECT_EQ(PngSize(*bytes), std::make_pair(960u, 660u));
    EXPECT_GT(bytes->size(), 20000u);  // lines, bands, text: not blank
    EXPECT_EQ(bytes->compare(bytes->size() - 8, 4, "IEND"), 0);
    if (std::string(kind) != "return") continue;
    // and it decodes: [height, width, RGBA]
    const std::string shape = dir_ + "/shape.txt";
    const std::string decode = "'" + TestPython() +
                               "' -c 'import sys, matplotlib.image as m; "
                               "print(m.imread(sys.argv[1]).shape)' '" +
                               png + "' >'" + shape + "'";
    ASSERT_EQ(std::system(decode.c_str()), 0);
    EXPECT_EQ(*ReadFile(shape), "(660, 960, 4)\n");
  }
}

TEST_F(PlotCli, FrontOfDeepSeaTreasureDrawsTheCcsWithTheTrueFront) {
  // the exact learner's whole front: ten CCS vectors on the ten true points
  const std::string run =
      Train("dst_sfols_exact.toml", "--set eval.test_tasks=4");
  const std::string png = dir_ + "/front.png";
  const Outcome o = Dsf("plot " + run + " --out '" + png + "' --kind front");
  ASSERT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_NE(o.out.find("(960x660 px, kind front, 1 runs)"), std::string::npos)
      << o.out;
  EXPECT_NE(o.out.find("10 CCS vectors, true front 10 points"),
            std::string::npos)
      << o.out;
  auto bytes = ReadFile(png);
  ASSERT_TRUE(bytes.ok()) << png;
  // one panel of 6.4 x 4.4 inches at 150 dpi (tools/dsf_plot.py)
  EXPECT_EQ(PngSize(*bytes), std::make_pair(960u, 660u));
  EXPECT_GT(bytes->size(), 20000u);  // points, curves, legend: not blank
  EXPECT_EQ(bytes->compare(bytes->size() - 8, 4, "IEND"), 0);
  // a run without ccs.json (a single-task run) has no front to draw
  fs::create_directories(dir_ + "/single");
  const Outcome single = Dsf(
      "train '" + SourceDir() + "/configs/dst_tabular_sf.toml' --out '" +
      dir_ + "/single' --progress none --set train.steps=10");
  ASSERT_EQ(single.code, 0) << single.err;
  ExpectUserError(Dsf("plot '" + dir_ + "/single' --out '" + dir_ +
                      "/x.png' --kind front"),
                  {"has a CCS", "outer-loop runs"});
}

TEST_F(PlotCli, PlotSaysWhatIsWrong) {
  fs::create_directories(dir_ + "/nothing");
  ExpectUserError(Dsf("plot '" + dir_ + "/nothing' --out '" + dir_ + "/x.png'"),
                  {"holds no run directory"});
  ExpectUserError(Dsf("plot '" + dir_ + "/absent' --out '" + dir_ + "/x.png'"),
                  {"is not a directory"});
  // no interpreter, and one without matplotlib (a package that fails to
  // import stands in for a missing one)
  ExpectUserError(Dsf("plot '" + dir_ + "' --out '" + dir_ + "/x.png'",
                      "DSF_PYTHON=/nonexistent/python3"),
                  {"DSF_PYTHON", "not an executable"});
  fs::create_directories(dir_ + "/fake/matplotlib");
  std::ofstream(dir_ + "/fake/matplotlib/__init__.py")
      << "raise ImportError('no matplotlib here')\n";
  const std::string run =
      Train("dst_sfols_exact.toml",
            "--set eval.test_tasks=2 --set ols.max_iterations=2");
  ExpectUserError(Dsf("plot " + run + " --out '" + dir_ + "/x.png'",
                      "PYTHONPATH='" + dir_ + "/fake'"),
                  {"matplotlib is not installed", "python3-matplotlib"});
}

}  // namespace
}  // namespace dsf
