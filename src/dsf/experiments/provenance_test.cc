// Provenance (docs/design.md §9): `dsf --version`'s text, and the
// "provenance" object of summary.json and the comment block of config.toml
// in a small single run and a small outer-loop run.
#include "dsf/experiments/provenance.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("dsf_provenance_test_" + name + "_" +
                        std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir.string();
}

RunOptions Quiet(std::ostream* console) {
  RunOptions options;
  options.progress = ProgressStyle::kNone;
  options.console = console;
  return options;
}

// Every string field of summary.json's "provenance" is present and not
// empty, the version is the project's (CMakeLists.txt), and the threads are
// the run's [threads] settings.
void ExpectProvenance(const nlohmann::json& summary,
                      const TorchThreadsConfig& threads) {
  ASSERT_TRUE(summary.contains("provenance")) << summary.dump(2);
  const nlohmann::json& p = summary.at("provenance");
  for (const char* key : {"version", "git_commit", "compiler", "blas",
                          "blas_core", "cpu_model", "host_name"}) {
    ASSERT_TRUE(p.contains(key)) << key;
    ASSERT_TRUE(p.at(key).is_string()) << key;
    EXPECT_FALSE(p.at(key).get<std::string>().empty()) << key;
  }
  EXPECT_EQ(p.at("version").get<std::string>(), DSF_TEST_VERSION);
  // a commit hash of 40 hex digits, or "unknown" outside a git checkout
  const std::string commit = p.at("git_commit").get<std::string>();
  EXPECT_TRUE(commit == "unknown" || commit.size() == 40u) << commit;
  ASSERT_TRUE(p.contains("git_dirty"));
  EXPECT_EQ(p.at("git_dirty").is_null(), commit == "unknown");
  // dsf links OpenBLAS (nn/CMakeLists.txt); its config string names it
  EXPECT_TRUE(Contains(p.at("blas").get<std::string>(), "OpenBLAS"))
      << p.at("blas");
  EXPECT_GE(p.at("cpu_count").get<int>(), 1);
  const nlohmann::json& t = p.at("threads");
  EXPECT_EQ(t.at("intra_op").get<int>(), threads.intra_op);
  EXPECT_EQ(t.at("openblas").get<int>(), threads.openblas);
  EXPECT_EQ(t.at("openblas_in_effect").get<int>(), threads.openblas);
  EXPECT_TRUE(t.contains("OMP_NUM_THREADS"));
  EXPECT_TRUE(t.contains("OPENBLAS_NUM_THREADS"));
}

// config.toml starts with the provenance comment block and still loads.
void ExpectConfigComment(const std::string& run_dir) {
  const std::string text = *ReadFile(run_dir + "/config.toml");
  EXPECT_TRUE(Contains(text, std::string("# dsf ") + DSF_TEST_VERSION +
                                 ", commit "))
      << text.substr(0, 600);
  for (const char* line : {"\n# compiler: ", "\n# blas: ", "\n# cpu: ",
                           "\n# host: ", "\n# threads: intra_op "}) {
    EXPECT_TRUE(Contains(text, line)) << line;
  }
  RunConfig back;
  const Status read = ReadTomlFile(run_dir + "/config.toml", FieldsOf(back));
  EXPECT_TRUE(read.ok()) << read.message();
}

TEST(Provenance, VersionTextNamesVersionCommitCompilerAndBlas) {
  const std::string text = VersionText();
  EXPECT_EQ(text.rfind(std::string("dsf ") + DSF_TEST_VERSION + "\n", 0), 0u)
      << text;
  EXPECT_TRUE(Contains(text, "\ncommit ")) << text;
  EXPECT_TRUE(Contains(text, "\ncompiler ")) << text;
  EXPECT_TRUE(Contains(text, "\nblas OpenBLAS")) << text;
  EXPECT_NE(text.back(), '\n');
}

TEST(Provenance, SingleRunRecordsItInSummaryAndConfig) {
  const std::string out = TempDir("single");
  RunConfig c;
  c.env = "chain";
  c.w = {0.5, 0.5};
  c.out_dir = out;
  c.learner.kind = "exact";
  c.train.steps = 10;
  c.eval.episodes = 1;
  c.threads.openblas = 1;
  std::ostringstream console;
  auto r = RunOne(c, Quiet(&console));
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectProvenance(nlohmann::json::parse(*ReadFile(r->run_dir + "/summary.json")),
                   c.threads);
  ExpectConfigComment(r->run_dir);
  fs::remove_all(out);
}

TEST(Provenance, OuterRunRecordsItInSummaryAndConfig) {
  const std::string out = TempDir("outer");
  const char* source = std::getenv("DSF_SOURCE_DIR");
  const std::vector<std::string> sets = {
      "out_dir=" + out, "eval.test_tasks=3", "ols.max_iterations=2"};
  auto config = LoadRunConfig(
      std::string(source ? source : ".") + "/configs/dst_sfols_exact.toml",
      sets);
  ASSERT_TRUE(config.ok()) << config.status().message();
  std::ostringstream console;
  auto r = RunOne(*config, Quiet(&console));
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectProvenance(nlohmann::json::parse(*ReadFile(r->run_dir + "/summary.json")),
                   config->threads);
  ExpectConfigComment(r->run_dir);
  fs::remove_all(out);
}

}  // namespace
}  // namespace dsf
