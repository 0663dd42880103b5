#include "dsf/experiments/rollout.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/envs/registry.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// A point on a line pushed by ctrl_0 of one of three two-actuator control
// vectors; φ = [Δx]; terminates at |x| >= 2, truncates after 3 steps.
class PushedPoint : public Environment {
 public:
  explicit PushedPoint(std::vector<std::vector<double>> controls)
      : controls_(std::move(controls)) {
    spec_.name = "pushed_point";
    spec_.obs_dim = 1;
    spec_.num_actions = static_cast<int>(controls_.size());
    spec_.feature_dim = 1;
    spec_.max_steps = 3;
  }
  const EnvSpec& Spec() const override { return spec_; }
  void Reset(Rng&, TimeStep* out) override {
    x_ = 0;
    t_ = 0;
    Write(0, out);
  }
  void Step(int action, TimeStep* out) override {
    x_ += controls_[action][0];
    ++t_;
    Write(controls_[action][0], out);
  }
  std::span<const double> ControlOf(int action) const override {
    return controls_[action];
  }

 private:
  void Write(double dx, TimeStep* out) const {
    out->obs.x = {static_cast<float>(x_)};
    out->phi = {dx};
    out->terminated = std::abs(x_) >= 2;
    out->truncated = !out->terminated && t_ == spec_.max_steps;
  }
  std::vector<std::vector<double>> controls_;
  EnvSpec spec_;
  double x_ = 0;
  int t_ = 0;
};

const std::vector<std::vector<double>> kControls = {
    {-1, 0.5}, {0, 0}, {1, -0.25}};

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string Rollout(const RolloutOptions& options) {
  std::ostringstream out;
  const Status status = WriteRollout(options, out);
  EXPECT_TRUE(status.ok()) << status.message();
  return out.str();
}

RolloutOptions Dst(int64_t steps, const std::string& policy,
                   uint64_t seed = 0) {
  RolloutOptions options;
  options.env = "deep_sea_treasure";
  options.steps = steps;
  options.policy = policy;
  options.seed = seed;
  return options;
}

void ExpectError(const RolloutOptions& options, const std::string& part) {
  std::ostringstream out;
  const Status status = WriteRollout(options, out);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find(part), std::string::npos)
      << "missing '" << part << "' in: " << status.message();
  EXPECT_EQ(out.str(), "") << "nothing is written on a bad request";
}

TEST(Rollout, DeepSeaTreasureDownFromTheStartEndsOnTheFirstTreasure) {
  const std::vector<std::string> lines = Lines(Rollout(Dst(2, "1")));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0],
            "episode,t,action,obs_0,obs_1,phi_0,phi_1,terminated,truncated");
  // reset at (0, 0); down lands on the 0.7 treasure at (1, 0) and terminates
  EXPECT_EQ(lines[1], "0,0,,0,0,,,0,0");
  EXPECT_EQ(lines[2], "0,1,1,1,0,0.7,-1,1,0");
  EXPECT_EQ(lines[3], "1,0,,0,0,,,0,0");
  EXPECT_EQ(lines[4], "1,1,1,1,0,0.7,-1,1,0");
}

TEST(Rollout, TruncatesAtTheTimeLimitAndResets) {
  // up from the start stays put: 100 steps of φ = (0, −1), then truncation
  const std::vector<std::string> lines = Lines(Rollout(Dst(101, "0")));
  ASSERT_EQ(lines.size(), 1u + 1 + 100 + 1 + 1);
  EXPECT_EQ(lines[1], "0,0,,0,0,,,0,0");
  EXPECT_EQ(lines[2], "0,1,0,0,0,0,-1,0,0");
  EXPECT_EQ(lines[100], "0,99,0,0,0,0,-1,0,0");
  EXPECT_EQ(lines[101], "0,100,0,0,0,0,-1,0,1");
  EXPECT_EQ(lines[102], "1,0,,0,0,,,0,0");
  EXPECT_EQ(lines[103], "1,1,0,0,0,0,-1,0,0");
}

TEST(Rollout, ZeroStepsWritesOnlyTheHeader) {
  EXPECT_EQ(Rollout(Dst(0, "random")),
            "episode,t,action,obs_0,obs_1,phi_0,phi_1,terminated,truncated\n");
}

TEST(Rollout, IsDeterministicUnderASeed) {
  const std::string a = Rollout(Dst(400, "random", 5));
  EXPECT_EQ(a, Rollout(Dst(400, "random", 5)));
  EXPECT_NE(a, Rollout(Dst(400, "random", 6)));

  // the random policy plays every action, one row per step plus resets
  std::set<std::string> actions;
  int steps = 0;
  for (const std::string& line : Lines(a)) {
    const size_t first = line.find(',');
    const size_t second = line.find(',', first + 1);
    const size_t third = line.find(',', second + 1);
    const std::string action = line.substr(second + 1, third - second - 1);
    if (line.rfind("episode", 0) == 0 || action.empty()) continue;
    actions.insert(action);
    ++steps;
  }
  EXPECT_EQ(steps, 400);
  EXPECT_EQ(actions, (std::set<std::string>{"0", "1", "2", "3"}));
}

TEST(Rollout, WritesTheControlVectorOfEachAction) {
  PushedPoint env(kControls);
  std::ostringstream out;
  WriteRolloutRows(env, RolloutPolicy{2}, 3, 0, out);
  const std::vector<std::string> lines = Lines(out.str());
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0],
            "episode,t,action,ctrl_0,ctrl_1,obs_0,phi_0,terminated,truncated");
  EXPECT_EQ(lines[1], "0,0,,,,0,,0,0");
  EXPECT_EQ(lines[2], "0,1,2,1,-0.25,1,1,0,0");
  EXPECT_EQ(lines[3], "0,2,2,1,-0.25,2,1,1,0");
  EXPECT_EQ(lines[4], "1,0,,,,0,,0,0");
  EXPECT_EQ(lines[5], "1,1,2,1,-0.25,1,1,0,0");
}

TEST(ParseRolloutPolicy, ZeroIsTheActionWithTheAllZeroControl) {
  PushedPoint env(kControls);
  const StatusOr<RolloutPolicy> zero = ParseRolloutPolicy("zero", env);
  ASSERT_TRUE(zero.ok()) << zero.status().message();
  EXPECT_EQ(zero->action, 1);

  PushedPoint no_zero({{-1, -1}, {1, 1}});
  const StatusOr<RolloutPolicy> none = ParseRolloutPolicy("zero", no_zero);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no action of pushed_point has an "
                                         "all-zero control vector"),
            std::string::npos)
      << none.status().message();
}

TEST(ParseRolloutPolicy, RandomAndIndicesParse) {
  PushedPoint env(kControls);
  EXPECT_EQ(ParseRolloutPolicy("random", env)->action, -1);
  EXPECT_EQ(ParseRolloutPolicy("0", env)->action, 0);
  EXPECT_EQ(ParseRolloutPolicy("2", env)->action, 2);
}

TEST(Rollout, BadRequestsAreErrorsThatSayWhy) {
  ExpectError(Dst(-5, "random"), "steps = -5 is out of range");
  RolloutOptions nowhere = Dst(10, "random");
  nowhere.env = "nowhere";
  ExpectError(nowhere, "unknown environment 'nowhere'");
  ExpectError(Dst(10, "sideways"),
              "unknown policy 'sideways': use random, zero or an action "
              "index in [0, 4)");
  ExpectError(Dst(10, "1x"), "unknown policy '1x'");
  ExpectError(Dst(10, ""), "unknown policy ''");
  ExpectError(Dst(10, "4"),
              "action index 4 is out of range: deep_sea_treasure has actions "
              "[0, 4)");
  ExpectError(Dst(10, "-1"), "action index -1 is out of range");
  ExpectError(Dst(10, "99999999999"), "action index 99999999999 is out of");
  ExpectError(Dst(10, "zero"),
              "policy 'zero' needs actions that are control vectors, and the "
              "4 actions of deep_sea_treasure are not");
}

class RolloutFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("dsf_rollout_test_" + std::to_string(::getpid())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string dir_;
};

TEST_F(RolloutFile, ReplacesTheFileWithTheRows) {
  const std::string path = dir_ + "/rollout.csv";
  ASSERT_TRUE(WriteFileAtomic(path, "old contents\n").ok());
  ASSERT_TRUE(WriteRolloutFile(Dst(2, "1"), path).ok());
  EXPECT_EQ(*ReadFile(path), Rollout(Dst(2, "1")));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), {}), 1)
      << "no temp file is left";
}

TEST_F(RolloutFile, UnwritablePathIsAnErrorNamingIt) {
  const std::string path = dir_ + "/absent/rollout.csv";
  const Status status = WriteRolloutFile(Dst(2, "1"), path);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find(dir_ + "/absent/rollout.csv"),
            std::string::npos)
      << status.message();
  EXPECT_NE(status.message().find("does not exist"), std::string::npos)
      << status.message();
}

TEST_F(RolloutFile, BadOptionsLeaveTheFileAlone) {
  const std::string path = dir_ + "/rollout.csv";
  ASSERT_TRUE(WriteFileAtomic(path, "old contents\n").ok());
  EXPECT_FALSE(WriteRolloutFile(Dst(2, "7"), path).ok());
  EXPECT_EQ(*ReadFile(path), "old contents\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), {}), 1);
}

}  // namespace
}  // namespace dsf
