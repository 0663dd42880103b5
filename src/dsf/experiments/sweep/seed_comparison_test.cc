#include "dsf/experiments/sweep/seed_comparison.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Student t quantiles from the standard tables (e.g. NIST/SEMATECH
// e-Handbook 1.3.6.7.2), to the digits printed there and beyond (R's
// qt(0.975, df) for the last digits).
TEST(StudentTQuantile, MatchesTheTables) {
  const std::pair<int, double> two_sided_95[] = {
      {1, 12.7062047}, {2, 4.30265273},  {3, 3.18244631},  {4, 2.77644511},
      {5, 2.57058184}, {10, 2.22813885}, {30, 2.04227246}, {1000, 1.96233908}};
  for (const auto& [dof, t] : two_sided_95) {
    EXPECT_NEAR(StudentTQuantile(0.975, dof), t, 1e-7) << dof << " dof";
  }
  EXPECT_NEAR(StudentTQuantile(0.95, 2), 2.91998558, 1e-7);
  EXPECT_NEAR(StudentTQuantile(0.995, 3), 5.84090931, 1e-7);
  // symmetric about 0
  EXPECT_NEAR(StudentTQuantile(0.025, 2), -4.30265273, 1e-7);
  EXPECT_EQ(StudentTQuantile(0.5, 7), 0.0);
  // 1 dof is the Cauchy distribution: tan(pi (p - 1/2))
  EXPECT_NEAR(StudentTQuantile(0.9, 1), std::tan(M_PI * 0.4), 1e-8);
}

TEST(MeanAndStd, IsTheSampleStandardDeviation) {
  const std::vector<double> xs = {1.0, 2.0, 6.0};
  const MeanStd s = MeanAndStd(xs);
  EXPECT_EQ(s.n, 3);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  // squares 4 + 1 + 9 = 14 over n - 1 = 2
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(7.0));
  const std::vector<double> one = {2.5};
  EXPECT_EQ(MeanAndStd(one).std, 0.0);
}

TEST(MeanTInterval, ThreeDifferencesByHand) {
  // mean 3, std sqrt(7), t(0.975, 2) = 4.302653: 3 ± 4.302653 sqrt(7/3)
  const std::vector<double> d = {1.0, 2.0, 6.0};
  const TInterval ci = MeanTInterval(d);
  EXPECT_NEAR(ci.t, 4.30265273, 1e-7);
  EXPECT_NEAR(ci.low, -3.5724106, 1e-6);
  EXPECT_NEAR(ci.high, 9.5724106, 1e-6);
  // two differences: 1 dof, t = 12.7062; mean 1.5, std sqrt(0.5)
  const std::vector<double> two = {1.0, 2.0};
  const TInterval ci2 = MeanTInterval(two);
  EXPECT_NEAR(ci2.high - 1.5, 12.7062047 * std::sqrt(0.5) / std::sqrt(2.0),
              1e-6);
}

// A summary.csv of a 2 × 3 grid (algorithm × seed), three iterations; the
// sfols run of seed 2 stopped after iteration 2 (its queue was empty).
constexpr const char* kSummary =
    "run,algorithm,seed,iteration,expected_return,smp_value,bias_mean,"
    "bias_median,bias_p10,bias_p90,bias_max,eum,hypervolume,sparsity,igd,"
    "max_utility_loss,steps,wall_seconds\n"
    "s0,sfols,0,1,1.0,0.5,-2.0,,,,,,,,,,10,1\n"
    "s0,sfols,0,2,2.0,1.5,-1.5,,,,,,,,,,20,2\n"
    "s0,sfols,0,3,3.0,2.5,-1.0,,,,,,,,,,30,3\n"
    "s1,sfols,1,1,1.2,0.7,-2.2,,,,,,,,,,10,1\n"
    "s1,sfols,1,2,2.2,1.7,-1.7,,,,,,,,,,20,2\n"
    "s1,sfols,1,3,3.2,2.7,-1.2,,,,,,,,,,30,3\n"
    "s2,sfols,2,1,1.4,0.9,-2.4,,,,,,,,,,10,1\n"
    "s2,sfols,2,2,2.4,1.9,-1.4,,,,,,,,,,20,2\n"
    "r0,rdsfols,0,1,1.1,0.6,-1.0,,,,,,,,,,10,1\n"
    "r0,rdsfols,0,2,2.1,1.6,-0.5,,,,,,,,,,20,2\n"
    "r0,rdsfols,0,3,3.1,2.6,0.0,,,,,,,,,,30,3\n"
    "r1,rdsfols,1,1,1.1,0.6,-1.0,,,,,,,,,,10,1\n"
    "r1,rdsfols,1,2,2.1,1.6,-0.5,,,,,,,,,,20,2\n"
    "r1,rdsfols,1,3,3.4,2.6,-0.1,,,,,,,,,,30,3\n"
    "r2,rdsfols,2,1,1.1,0.6,-1.0,,,,,,,,,,10,1\n"
    "r2,rdsfols,2,2,2.1,1.6,-0.5,,,,,,,,,,20,2\n"
    "r2,rdsfols,2,3,3.0,2.6,-0.2,,,,,,,,,,30,3\n";

const std::vector<SweepGridKey> kGrid = {
    {.key = "algorithm", .values = {"sfols", "rdsfols"}},
    {.key = "seed", .values = {"0", "1", "2"}}};

class CompareSeedsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("dsf_seed_comparison_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& text) {
    const std::string path = (dir_ / "summary.csv").string();
    EXPECT_TRUE(WriteFileAtomic(path, text).ok());
    return path;
  }
  fs::path dir_;
};

TEST_F(CompareSeedsTest, MeansOverSeedsAndPairedDifferencesByHand) {
  const auto c = CompareSeeds(Write(kSummary), kGrid);
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->keys, std::vector<std::string>{"algorithm"});
  ASSERT_EQ(c->groups.size(), 2u);
  const SeedGroup& sfols = c->groups[0];
  EXPECT_EQ(sfols.values, std::vector<std::string>{"sfols"});
  EXPECT_EQ(sfols.seeds, (std::vector<std::string>{"0", "1", "2"}));
  ASSERT_EQ(sfols.iterations.size(), 3u);
  // iteration 1, expected return {1.0, 1.2, 1.4}: mean 1.2, std 0.2
  EXPECT_EQ(sfols.iterations[0].metrics[0].n, 3);
  EXPECT_NEAR(sfols.iterations[0].metrics[0].mean, 1.2, 1e-12);
  EXPECT_NEAR(sfols.iterations[0].metrics[0].std, 0.2, 1e-12);
  // iteration 3: seed 2's iteration 2 carried on, {3.0, 3.2, 2.4}: mean
  // 2.866667, squares 0.346667 / 2, std 0.416333
  const SeedIteration& third = sfols.iterations[2];
  EXPECT_EQ(third.iteration, 3);
  EXPECT_EQ(third.metrics[0].n, 3);
  EXPECT_NEAR(third.metrics[0].mean, 8.6 / 3, 1e-12);
  EXPECT_NEAR(third.metrics[0].std, std::sqrt(0.346666666666667 / 2), 1e-9);
  // mean bias {-1.0, -1.2, -1.4}
  EXPECT_NEAR(third.metrics[2].mean, -1.2, 1e-12);
  EXPECT_NEAR(third.metrics[2].std, 0.2, 1e-12);
  // rdsfols' equal rows: std 0
  EXPECT_EQ(c->groups[1].iterations[0].metrics[1].std, 0.0);

  // rdsfols − sfols at each seed's last row, seed 2 against sfols'
  // iteration 2: expected return {0.1, 0.2, 0.6}, mean bias {1.0, 1.1, 1.2}
  ASSERT_EQ(c->differences.size(), 2u);
  const SeedDifference& ret = c->differences[0];
  EXPECT_EQ(ret.metric, "expected_return");
  EXPECT_EQ(ret.a, "sfols");
  EXPECT_EQ(ret.b, "rdsfols");
  EXPECT_EQ(ret.seeds, (std::vector<std::string>{"0", "1", "2"}));
  ASSERT_EQ(ret.values.size(), 3u);
  EXPECT_NEAR(ret.values[2], 0.6, 1e-12);
  ASSERT_TRUE(ret.has_interval);
  // mean 0.3, std sqrt(0.07): 0.3 ± 4.302653 sqrt(0.07 / 3)
  EXPECT_NEAR(ret.interval.low, -0.35724106, 1e-7);
  EXPECT_NEAR(ret.interval.high, 0.95724106, 1e-7);
  const SeedDifference& bias = c->differences[1];
  EXPECT_EQ(bias.metric, "bias_mean");
  // mean 1.1, std 0.1: 1.1 ± 4.302653 · 0.1 / sqrt(3)
  EXPECT_NEAR(bias.interval.low, 0.85158623, 1e-7);
  EXPECT_NEAR(bias.interval.high, 1.34841377, 1e-7);
  EXPECT_NEAR(bias.mean_a, -1.2, 1e-12);
  EXPECT_NEAR(bias.mean_b, -0.1, 1e-12);

  const std::string text = SeedComparisonText(*c);
  EXPECT_TRUE(Contains(
      text, "sfols      3          3      2.867 ± 0.42     2.367 ± 0.42"))
      << text;
  EXPECT_TRUE(Contains(text,
                       "rdsfols − sfols at the final iteration, paired by "
                       "seed (3 pairs: seeds 0, 1, 2); 95% CI: Student t, 2 "
                       "dof (t = 4.303)"))
      << text;
  EXPECT_TRUE(Contains(text,
                       "expected return  +0.3  [-0.357, +0.957]  the "
                       "interval includes 0: no difference shown at this "
                       "budget"))
      << text;
  EXPECT_TRUE(Contains(text,
                       "mean bias        +1.1  [+0.852, +1.35]   the "
                       "interval excludes 0: rdsfols's mean bias is higher "
                       "than sfols's (both underestimate; rdsfols less)"))
      << text;

  // the same numbers in comparison.json
  const auto json = nlohmann::json::parse(SeedComparisonJson(*c));
  EXPECT_EQ(json["groups"][0]["keys"]["algorithm"], "sfols");
  EXPECT_NEAR(json["groups"][0]["iterations"][2]["expected_return"]["std"]
                  .get<double>(),
              std::sqrt(0.346666666666667 / 2), 1e-9);
  const auto& d = json["differences"][1];
  EXPECT_EQ(d["metric"], "bias_mean");
  EXPECT_EQ(d["difference"], "rdsfols - sfols");
  EXPECT_NEAR(d["ci95"]["low"].get<double>(), 0.85158623, 1e-7);
  EXPECT_NEAR(d["ci95"]["t"].get<double>(), 4.30265273, 1e-7);
  EXPECT_EQ(d["ci95"]["dof"], 2);
  EXPECT_EQ(d["ci95"]["excludes_zero"], true);
  EXPECT_EQ(json["differences"][0]["ci95"]["excludes_zero"], false);
}

TEST_F(CompareSeedsTest, OneSeedHasMeansButNoInterval) {
  const std::string one_seed =
      "run,algorithm,seed,iteration,expected_return,smp_value,bias_mean\n"
      "s0,sfols,0,1,1.0,0.5,-2.0\n"
      "r0,rdsfols,0,1,1.5,,-1.0\n";
  const auto c = CompareSeeds(
      Write(one_seed), {{.key = "algorithm", .values = {"sfols", "rdsfols"}},
                        {.key = "seed", .values = {"0"}}});
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->differences.size(), 2u);
  EXPECT_FALSE(c->differences[0].has_interval);
  EXPECT_DOUBLE_EQ(c->differences[0].differences.mean, 0.5);
  // an empty cell has no value: no SMP value for rdsfols
  EXPECT_EQ(c->groups[1].iterations[0].metrics[1].n, 0);
  const std::string text = SeedComparisonText(*c);
  EXPECT_TRUE(Contains(text, "paired by seed (1 pair: seed 0)\n")) << text;
  EXPECT_TRUE(Contains(text, "one seed pair: no interval")) << text;
}

TEST_F(CompareSeedsTest, BadFilesAreRefusedWithWhereAndWhat) {
  EXPECT_FALSE(HasSeedKey({{.key = "algorithm", .values = {"sfols"}}}));
  const auto no_seed =
      CompareSeeds(Write(kSummary), {{.key = "algorithm", .values = {"a"}}});
  EXPECT_FALSE(no_seed.ok());
  EXPECT_TRUE(Contains(no_seed.status().message(), "no 'seed' key"));

  const auto missing = CompareSeeds(
      Write("run,algorithm,seed,iteration,expected_return\n"), kGrid);
  ASSERT_FALSE(missing.ok());
  EXPECT_TRUE(Contains(missing.status().message(), "no column 'smp_value'"))
      << missing.status().message();

  const auto bad = CompareSeeds(
      Write("run,algorithm,seed,iteration,expected_return,smp_value,"
            "bias_mean\ns0,sfols,0,1,1.0,x1,-2.0\n"),
      kGrid);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(Contains(bad.status().message(),
                       "summary.csv:2: 'smp_value' is 'x1', not a number"))
      << bad.status().message();
}

}  // namespace
}  // namespace dsf
