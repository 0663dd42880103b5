// The fixture of the tests that run the real `dsf` binary (DSF_BINARY, a
// compile definition): a fresh temporary folder per test, and one way to
// run the binary with its output captured.
#ifndef DSF_CLI_BINARY_TEST_H_
#define DSF_CLI_BINARY_TEST_H_

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <string>

#include "dsf/experiments/outputs.h"

namespace dsf {

struct Outcome {
  int code = -1;  // exit status; -1 when killed by a signal (a crash)
  std::string out;
  std::string err;
};

class BinaryTest : public ::testing::Test {
 protected:
  // dir_ = <tmp>/dsf_<suite>_<pid>_<test>, empty.
  void SetUp() override {
    const ::testing::TestInfo* info =
        ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = (std::filesystem::temp_directory_path() /
            ("dsf_" + std::string(info->test_suite_name()) + "_" +
             std::to_string(::getpid()) + "_" + info->name()))
               .string();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs `prefix dsf args` (args shell-quoted by the caller; prefix:
  // environment assignments "NAME=value ..." or a launcher such as mpirun),
  // stdout and stderr captured.
  Outcome RunDsf(const std::string& prefix, const std::string& args) {
    const std::string out = dir_ + "/stdout", err = dir_ + "/stderr";
    const std::string command = prefix + (prefix.empty() ? "" : " ") + "'" +
                                DSF_BINARY + "' " + args + " >'" + out +
                                "' 2>'" + err + "'";
    const int status = std::system(command.c_str());
    Outcome o;
    o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    o.out = ReadFile(out).ok() ? *ReadFile(out) : "";
    o.err = ReadFile(err).ok() ? *ReadFile(err) : "";
    return o;
  }

  // Expects a user error: exit code 2 and a message on stderr that starts
  // with "error: " and contains every part.
  static void ExpectUserError(const Outcome& o,
                              std::initializer_list<std::string> parts) {
    EXPECT_EQ(o.code, 2) << o.err;
    EXPECT_EQ(o.err.rfind("error: ", 0), 0u) << o.err;
    for (const std::string& part : parts) {
      EXPECT_NE(o.err.find(part), std::string::npos)
          << "missing '" << part << "' in: " << o.err;
    }
  }

  std::string dir_;
};

}  // namespace dsf

#endif  // DSF_CLI_BINARY_TEST_H_
