#include "dsf/experiments/outputs.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace dsf {
namespace {

namespace fs = std::filesystem;

// A fresh empty folder for one test.
std::string TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("dsf_outputs_test_" + name + "_" +
                        std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

TEST(WriteFileAtomic, ReplacesTheFileAndLeavesNoTempFile) {
  const std::string dir = TempDir("atomic");
  const std::string path = dir + "/a.txt";
  ASSERT_TRUE(WriteFileAtomic(path, "first\n").ok());
  ASSERT_TRUE(WriteFileAtomic(path, "second\n").ok());
  EXPECT_EQ(*ReadFile(path), "second\n");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  fs::remove_all(dir);
}

TEST(WriteFileAtomic, MissingFolderIsRefusedNamingThePathNotItsTempFile) {
  const Status s = WriteFileAtomic("/nonexistent_dsf_dir/a.txt", "x");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("cannot write '/nonexistent_dsf_dir/a.txt': its "
                             "folder '/nonexistent_dsf_dir' does not exist"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(s.message().find(".tmp."), std::string::npos) << s.message();
}

TEST(WriteFileAtomic, ADirectoryIsRefusedBeforeAnythingIsWritten) {
  const std::string dir = TempDir("atomic_dir");
  const Status s = WriteFileAtomic(dir, "x");
  EXPECT_NE(s.message().find("it is a directory"), std::string::npos)
      << s.message();
  EXPECT_TRUE(std::filesystem::is_empty(dir));  // no temp file left
}

TEST(LineAppender, WritesTheHeaderOnceAndKeepsLinesAcrossReopens) {
  const std::string dir = TempDir("append");
  const std::string path = dir + "/log.csv";
  {
    auto file = LineAppender::Open(path, "a,b");
    ASSERT_TRUE(file.ok());
    ASSERT_TRUE(file->Append("1,2").ok());
  }
  {
    // a restarted writer appends after what the first one wrote
    auto file = LineAppender::Open(path, "a,b");
    ASSERT_TRUE(file.ok());
    ASSERT_TRUE(file->Append("3,4").ok());
    // each line is in the file as soon as Append returns
    EXPECT_EQ(*ReadFile(path), "a,b\n1,2\n3,4\n");
  }
  fs::remove_all(dir);
}

TEST(MetricsWriter, WritesLongFormatRows) {
  const std::string dir = TempDir("metrics");
  const std::string path = dir + "/metrics.csv";
  auto metrics = MetricsWriter::Open(path);
  ASSERT_TRUE(metrics.ok());
  ASSERT_TRUE(metrics->Write(0, 500, "eval/return", 0.25).ok());
  ASSERT_TRUE(metrics->Write(2, 1000, "train/episodes", 12).ok());
  EXPECT_EQ(*ReadFile(path),
            "iteration,step,key,value\n0,500,eval/return,0.25\n"
            "2,1000,train/episodes,12\n");
  fs::remove_all(dir);
}

TEST(FormatCsvNumber, RoundTripsDoubles) {
  for (const double x : {0.1, 1.0 / 3.0, -2.5e-300, 12345678.9}) {
    EXPECT_EQ(std::stod(FormatCsvNumber(x)), x);
  }
  EXPECT_EQ(FormatCsvNumber(2.0), "2");
  EXPECT_EQ(FormatCsvNumber(-std::numeric_limits<double>::infinity()), "-inf");
}

}  // namespace
}  // namespace dsf
