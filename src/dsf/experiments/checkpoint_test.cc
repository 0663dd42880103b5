#include "dsf/experiments/checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

namespace dsf {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() /
      ("dsf_checkpoint_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

TEST(Checkpoint, RoundTripsOlsStateIncludingInfinitePriorities) {
  const std::string dir = TempDir("ols");
  OuterCheckpoint c;
  c.iteration = 3;
  c.total_steps = 600000;
  c.wall_seconds = 1.25;
  OlsState s;
  s.iteration = 3;
  s.vectors = {{0.1, -1.0 / 3.0}, {19.777976146367074, -17.383137616441335}};
  s.weights = {{0.0, 1.0}, {1.0, 0.0}};
  s.visited = s.weights;
  s.visited_values = {-1.0 / 3.0, 19.777976146367074};
  s.queue = {{{0.3, 0.7}, std::numeric_limits<double>::infinity()},
             {{0.5, 0.5}, 1e-3}};
  s.pending = std::vector<double>{0.25, 0.75};
  c.ols = s;
  c.phi_seen = true;
  c.phi_min = {0.0, -1.0};
  c.phi_max = {23.7, -1.0};
  c.policy_files = {"policy_0.bin", ""};
  c.policy_tasks = {{1.0, 0.0}, {0.25, 0.75}};
  c.eval_bytes = 10;
  c.metrics_bytes = 20;
  c.log_bytes = 30;
  ASSERT_TRUE(WriteCheckpoint(dir, c).ok());

  auto back = ReadCheckpoint(dir);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->iteration, 3);
  EXPECT_EQ(back->total_steps, 600000);
  ASSERT_TRUE(back->ols.has_value());
  EXPECT_FALSE(back->wcpi.has_value());
  EXPECT_EQ(back->ols->vectors, s.vectors);  // bit-exact doubles
  EXPECT_EQ(back->ols->visited_values, s.visited_values);
  ASSERT_EQ(back->ols->queue.size(), 2u);
  EXPECT_TRUE(std::isinf(back->ols->queue[0].priority));
  EXPECT_EQ(back->ols->queue[1].w, s.queue[1].w);
  EXPECT_EQ(back->ols->pending, s.pending);
  EXPECT_EQ(back->phi_max, c.phi_max);
  EXPECT_EQ(back->policy_files, c.policy_files);
  EXPECT_EQ(back->policy_tasks, c.policy_tasks);
  EXPECT_EQ(back->log_bytes, 30);
  fs::remove_all(dir);
}

TEST(Checkpoint, RoundTripsWcpiState) {
  const std::string dir = TempDir("wcpi");
  OuterCheckpoint c;
  WcpiState s;
  s.iteration = 2;
  s.vectors = {{1.0, 2.0}, {2.0, 1.0}};
  s.weights = {{0.3, 0.7}, {0.5, 0.5}};
  s.worst_case_values = {1.7, 1.5};
  s.done = true;
  c.wcpi = s;
  ASSERT_TRUE(WriteCheckpoint(dir, c).ok());
  auto back = ReadCheckpoint(dir);
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_TRUE(back->wcpi.has_value());
  EXPECT_EQ(back->wcpi->worst_case_values, s.worst_case_values);
  EXPECT_TRUE(back->wcpi->done);
  EXPECT_FALSE(back->wcpi->pending.has_value());
  fs::remove_all(dir);
}

TEST(Checkpoint, MissingStateIsNotFoundAndSaysSo) {
  const std::string dir = TempDir("missing");
  auto back = ReadCheckpoint(dir);
  ASSERT_FALSE(back.ok());
  EXPECT_EQ(back.status().code(), StatusCode::kNotFound);
  EXPECT_NE(back.status().message().find("holds no checkpoint"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(CcsJson, HoldsVectorsAndWeights) {
  EXPECT_EQ(CcsJson({{1.5, -1.0}, {0.7, -1.0}}, {{1.0, 0.0}, {0.0, 1.0}}),
            "{\n  \"vectors\": [\n    [1.5,-1.0],\n    [0.7,-1.0]\n  ],\n"
            "  \"weights\": [\n    [1.0,0.0],\n    [0.0,1.0]\n  ]\n}\n");
  EXPECT_EQ(CcsJson({}, {}), "{\n  \"vectors\": [],\n  \"weights\": []\n}\n");
}

}  // namespace
}  // namespace dsf
