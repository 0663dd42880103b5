#include "dsf/experiments/checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <fstream>
#include <string>

#include "dsf/agents/tabular_sf.h"
#include "dsf/core/crc32c.h"
#include "dsf/envs/registry.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outputs.h"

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
  c.policy_checksums = {"0123abcd", ""};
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

TEST(Checkpoint, RoundTripsChecksumsConfigAndTheFinishedFlag) {
  const std::string dir = TempDir("v2");
  OuterCheckpoint c;
  c.policy_files = {"policy_0.bin"};
  c.policy_checksums = {"e3069283"};
  c.policy_tasks = {{0.5, 0.5}};
  c.learner_file = "learner_1.bin";
  c.learner_checksum = "8a9136aa";
  c.config = "seed = 3\n[train]\nsteps = 10\n";
  c.finished = true;
  c.expected_return = 4.191383930138157;
  ASSERT_TRUE(WriteCheckpoint(dir, c).ok());
  auto back = ReadCheckpoint(dir);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->version, 2);
  EXPECT_EQ(back->policy_checksums, c.policy_checksums);
  EXPECT_EQ(back->learner_checksum, "8a9136aa");
  EXPECT_EQ(back->config, c.config);
  EXPECT_TRUE(back->finished);
  EXPECT_EQ(back->expected_return, c.expected_return);  // bit-exact
  fs::remove_all(dir);
}

// Every single changed byte of state.json is refused: a parse error, or a
// parsed file whose CRC-32C is not the one it records.
TEST(Checkpoint, AnyChangedByteOfStateJsonIsRefused) {
  const std::string dir = TempDir("flip");
  OuterCheckpoint c;
  c.iteration = 2;
  c.policy_files = {"policy_0.bin"};
  c.policy_checksums = {"e3069283"};
  c.policy_tasks = {{0.25, 0.75}};
  c.phi_min = {0.0, -1.0};
  c.phi_max = {23.7, -1.0};
  ASSERT_TRUE(WriteCheckpoint(dir, c).ok());
  const std::string path = dir + "/checkpoint/state.json";
  const std::string clean = *ReadFile(path);
  int refused = 0;
  for (size_t i = 0; i < clean.size(); ++i) {
    std::string changed = clean;
    changed[i] = changed[i] == '7' ? '8' : '7';  // a digit, or not a digit
    ASSERT_TRUE(WriteFileAtomic(path, changed).ok());
    const auto back = ReadCheckpoint(dir);
    refused += !back.ok();
    if (back.ok()) {
      ADD_FAILURE() << "byte " << i << " ('" << clean[i] << "') accepted";
    }
  }
  EXPECT_EQ(refused, static_cast<int>(clean.size()));
  fs::remove_all(dir);
}

TEST(Checkpoint, AVersion1StateIsReadUnverified) {
  // as dsf wrote it before checksums (no checksum keys at all)
  const std::string dir = TempDir("v1");
  fs::create_directories(dir + "/checkpoint");
  std::ofstream(dir + "/checkpoint/state.json")
      << R"({"version": 1, "iteration": 1, "total_steps": 5, )"
      << R"("wall_seconds": 0.5, "phi_seen": false, "phi_min": [], )"
      << R"("phi_max": [], "policy_files": ["policy_0.bin"], )"
      << R"("policy_tasks": [[1.0, 0.0]], "learner_file": "", )"
      << R"("file_bytes": {"eval.csv": 1, "metrics.csv": 2, "log.txt": 3}})";
  auto back = ReadCheckpoint(dir);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->version, 1);
  EXPECT_EQ(back->policy_checksums, std::vector<std::string>{""});
  EXPECT_TRUE(back->config.empty());
  EXPECT_FALSE(back->finished);
  fs::remove_all(dir);
}

TEST(ReadVerifiedFile, RefusesOtherBytesAndNamesBothChecksums) {
  const std::string dir = TempDir("verified");
  const std::string path = dir + "/policy_0.bin";
  ASSERT_TRUE(WriteFileAtomic(path, "123456789").ok());
  EXPECT_TRUE(ReadVerifiedFile(path, "e3069283").ok());  // RFC 3720 check
  EXPECT_TRUE(ReadVerifiedFile(path, "").ok());          // unverified
  ASSERT_TRUE(WriteFileAtomic(path, "123456788").ok());
  const auto bad = ReadVerifiedFile(path, "e3069283");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("checksum mismatch"), std::string::npos);
  EXPECT_NE(bad.status().message().find(Crc32cHex("123456788")),
            std::string::npos);
  EXPECT_NE(bad.status().message().find("records e3069283"), std::string::npos);
  fs::remove_all(dir);
}

TEST(CheckPolicyFits, RefusesAPolicyOfAnotherEnvironmentShape) {
  auto env = MakeEnvironment("deep_sea_treasure");
  ASSERT_TRUE(env.ok());
  const EnvSpec& spec = (*env)->Spec();
  ASSERT_EQ(spec.num_states, 72);  // its exact model (deep_sea_treasure.h)
  const TabularSfPolicy fits(72, spec.num_actions, 2, {0.5, 0.5}, 0.0);
  EXPECT_TRUE(CheckPolicyFits(fits, spec, 0, "p").ok());
  // a policy file whose header claims 88 states
  const TabularSfPolicy states(88, spec.num_actions, 2, {0.5, 0.5}, 0.0);
  const Status s = CheckPolicyFits(states, spec, 0, "policy_0.bin");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("policy_0.bin: the policy has 88 states but "
                             "environment \"deep_sea_treasure\" has 72"),
            std::string::npos)
      << s.message();
  const TabularSfPolicy actions(72, spec.num_actions + 1, 2, {0.5, 0.5}, 0.0);
  EXPECT_NE(CheckPolicyFits(actions, spec, 0, "p").message().find("actions"),
            std::string::npos);
  const TabularSfPolicy features(72, spec.num_actions, 3, {0.2, 0.3, 0.5}, 0.0);
  EXPECT_NE(CheckPolicyFits(features, spec, 0, "p").message().find("features"),
            std::string::npos);
  // an SF policy where the run's learner makes 32 quantiles (tabular_dsf)
  const Status q = CheckPolicyFits(fits, spec, 32, "policy_1.bin");
  EXPECT_NE(q.message().find("policy_1.bin: the policy has 0 quantiles per "
                             "feature but the run's learner makes policies "
                             "with 32"),
            std::string::npos)
      << q.message();
}

// The recorded config of a run against the one it resumes with: a changed
// value is refused and named, a key missing from the record (a setting
// added to dsf after the run started) compares at its default, and a
// recorded key this dsf does not know is refused.
TEST(CheckConfigUnchanged, AKeyAddedSinceTheRunStartedCountsAtItsDefault) {
  RunConfig config;
  config.env = "deep_sea_treasure";
  config.algorithm = "sfols";
  config.seed = 3;
  OuterCheckpoint checkpoint;
  checkpoint.config = WriteToml(FieldsOf(config));
  EXPECT_TRUE(CheckConfigUnchanged("c.toml", checkpoint, config).ok());

  // the record without its line "seed = 3" reads seed at its default, 0
  const std::string seed_line = "seed = 3\n";
  const size_t at = checkpoint.config.find(seed_line);
  ASSERT_NE(at, std::string::npos);
  OuterCheckpoint without = checkpoint;
  without.config.erase(at, seed_line.size());
  const Status seeded = CheckConfigUnchanged("c.toml", without, config);
  EXPECT_EQ(seeded.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(seeded.message().find("seed (0 -> 3)"), std::string::npos)
      << seeded.message();
  RunConfig at_default = config;
  at_default.seed = 0;
  EXPECT_TRUE(CheckConfigUnchanged("c.toml", without, at_default).ok());

  config.seed = 4;
  const Status changed = CheckConfigUnchanged("c.toml", checkpoint, config);
  EXPECT_NE(changed.message().find("seed (3 -> 4)"), std::string::npos)
      << changed.message();

  OuterCheckpoint unknown = checkpoint;
  unknown.config += "retired_setting = 1\n";
  const Status refused = CheckConfigUnchanged("c.toml", unknown, config);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.message().find("retired_setting"), std::string::npos)
      << refused.message();
}

TEST(CcsJson, HoldsVectorsAndWeights) {
  EXPECT_EQ(CcsJson({{1.5, -1.0}, {0.7, -1.0}}, {{1.0, 0.0}, {0.0, 1.0}}),
            "{\n  \"vectors\": [\n    [1.5,-1.0],\n    [0.7,-1.0]\n  ],\n"
            "  \"weights\": [\n    [1.0,0.0],\n    [0.0,1.0]\n  ]\n}\n");
  EXPECT_EQ(CcsJson({}, {}), "{\n  \"vectors\": [],\n  \"weights\": []\n}\n");
}

}  // namespace
}  // namespace dsf
