#include "dsf/experiments/config/config_io.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dsf/core/text_table.h"

namespace dsf {
namespace {

// A config with every field type and two levels of sections.
struct DeepConfig {
  int k = 1;
  void Fields(FieldVisitor& v) {
    v.Field("k", k, {.help = "a nested count", .min = 0.0});
  }
};

struct InnerConfig {
  double lr = 0.3;
  int n = 32;
  std::string loss = "marginal";
  DeepConfig deep;
  void Fields(FieldVisitor& v) {
    v.Field("lr", lr, {.help = "step size", .min = 0.0, .min_exclusive = true,
                       .max = 1.0});
    v.BeginSection("deep", "a nested section");
    deep.Fields(v);
    v.EndSection();
    v.Field("n", n, {.help = "quantiles", .min = 1.0});
    v.Field("loss", loss,
            {.help = "loss terms", .choices = {"marginal", "projected", "both"}});
  }
};

struct TestConfig {
  std::string name;
  int64_t steps = 100;
  double gamma = 0.9;
  bool flag = false;
  std::vector<double> w = {0.5, 0.5};
  InnerConfig inner;
  void Fields(FieldVisitor& v) {
    v.Field("name", name, {.help = "run name"});
    v.Field("steps", steps, {.help = "steps", .min = 0.0});
    v.Field("gamma", gamma, {.help = "discount γ", .min = 0.0, .max = 1.0,
                             .max_exclusive = true});
    v.Field("flag", flag, {.help = "a switch"});
    v.Field("w", w, {.help = "weights", .min = 0.0});
    v.BeginSection("inner", "the inner component");
    inner.Fields(v);
    v.EndSection();
  }
  bool operator==(const TestConfig& o) const {
    return name == o.name && steps == o.steps && gamma == o.gamma &&
           flag == o.flag && w == o.w && inner.lr == o.inner.lr &&
           inner.n == o.inner.n && inner.loss == o.inner.loss &&
           inner.deep.k == o.inner.deep.k;
  }
};

// The error message of reading `text` into a default config ("" when OK).
std::string ReadError(const std::string& text) {
  TestConfig c;
  const Status s = ReadToml(text, "test.toml", FieldsOf(c));
  return s.ok() ? "" : s.message();
}

std::string SetError(const std::string& assignment) {
  TestConfig c;
  const Status s = ApplyOverride(assignment, FieldsOf(c));
  return s.ok() ? "" : s.message();
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(ReadToml, ReadsEveryFieldTypeAndKeepsAbsentKeys) {
  TestConfig c;
  const Status s = ReadToml(R"(
name = "abc"
steps = 5000
flag = true
w = [0.25, 0.75]
[inner]
lr = 0.5
loss = "both"
[inner.deep]
k = 7
)",
                            "t.toml", FieldsOf(c));
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(c.name, "abc");
  EXPECT_EQ(c.steps, 5000);
  EXPECT_DOUBLE_EQ(c.gamma, 0.9);  // absent: default kept
  EXPECT_TRUE(c.flag);
  EXPECT_EQ(c.w, (std::vector<double>{0.25, 0.75}));
  EXPECT_DOUBLE_EQ(c.inner.lr, 0.5);
  EXPECT_EQ(c.inner.n, 32);
  EXPECT_EQ(c.inner.loss, "both");
  EXPECT_EQ(c.inner.deep.k, 7);
}

TEST(ReadToml, AcceptsIntegersForFloatsAndIntegralFloatsForIntegers) {
  TestConfig c;
  ASSERT_TRUE(
      ReadToml("gamma = 0\nsteps = 1e5\nw = [1, 0]\n", "t", FieldsOf(c)).ok());
  EXPECT_DOUBLE_EQ(c.gamma, 0.0);
  EXPECT_EQ(c.steps, 100000);
  EXPECT_EQ(c.w, (std::vector<double>{1.0, 0.0}));
}

TEST(ReadToml, WrongTypeNamesKeyExpectedTypeAndGotType) {
  const std::string e = ReadError("steps = \"many\"\n");
  EXPECT_TRUE(Contains(e, "test.toml:1:9")) << e;
  EXPECT_TRUE(Contains(e, "steps has the wrong type: expected an integer, "
                          "got a string")) << e;
  EXPECT_TRUE(Contains(ReadError("steps = 2.5\n"),
                       "expected an integer, got the float 2.5"));
  EXPECT_TRUE(Contains(ReadError("[inner]\nlr = true\n"),
                       "inner.lr has the wrong type: expected a number, got "
                       "a boolean"));
  EXPECT_TRUE(Contains(ReadError("flag = 1\n"),
                       "flag has the wrong type: expected a boolean, got an "
                       "integer"));
  EXPECT_TRUE(Contains(ReadError("w = 0.5\n"),
                       "w has the wrong type: expected an array of numbers"));
  EXPECT_TRUE(Contains(ReadError("w = [0.5, \"x\"]\n"),
                       "w[1] has the wrong type: expected a number, got a "
                       "string"));
  EXPECT_TRUE(Contains(ReadError("inner = 3\n"),
                       "inner has the wrong type: expected a section "
                       "([inner]), got an integer"));
}

TEST(ReadToml, OutOfRangeNamesKeyAndAllowedRange) {
  EXPECT_TRUE(Contains(ReadError("steps = -5\n"),
                       "steps = -5 is out of range; allowed: >= 0"));
  EXPECT_TRUE(Contains(ReadError("gamma = 1.0\n"),
                       "gamma = 1 is out of range; allowed: [0, 1)"));
  EXPECT_TRUE(Contains(ReadError("[inner]\nlr = 0\n"),
                       "inner.lr = 0 is out of range; allowed: (0, 1]"));
  EXPECT_TRUE(Contains(ReadError("w = [0.5, -0.5]\n"),
                       "w[1] = -0.5 is out of range; allowed: >= 0"));
  EXPECT_TRUE(Contains(ReadError("[inner.deep]\nk = -1\n"),
                       "inner.deep.k = -1 is out of range"));
  EXPECT_TRUE(Contains(ReadError("gamma = nan\n"), "is not a finite number"));
  EXPECT_TRUE(Contains(ReadError("[inner]\nn = 3000000000\n"),
                       "does not fit a 32-bit integer"));
}

TEST(ReadToml, StringOutsideChoicesListsTheChoices) {
  EXPECT_TRUE(Contains(ReadError("[inner]\nloss = \"all\"\n"),
                       "inner.loss = \"all\" is not an allowed value; choose "
                       "one of: marginal, projected, both"));
}

TEST(ReadToml, UnknownKeysAreErrorsAtEveryLevel) {
  const std::string top = ReadError("stepz = 5\n");
  EXPECT_TRUE(Contains(top, "test.toml:1:9: unknown key 'stepz'")) << top;
  EXPECT_TRUE(Contains(top, "valid keys at the top level: name, steps, gamma, "
                            "flag, w, inner")) << top;
  const std::string inner = ReadError("[inner]\nlearning_rate = 0.1\n");
  EXPECT_TRUE(Contains(inner, "unknown key 'inner.learning_rate'")) << inner;
  EXPECT_TRUE(Contains(inner, "valid keys in [inner]: lr, deep, n, loss"))
      << inner;
  const std::string deep = ReadError("[inner.deep]\nkk = 1\n");
  EXPECT_TRUE(Contains(deep, "unknown key 'inner.deep.kk'; valid keys in "
                             "[inner.deep]: k")) << deep;
  EXPECT_TRUE(Contains(ReadError("[outer]\nx = 1\n"), "unknown key 'outer'"));
  EXPECT_TRUE(Contains(ReadError("[inner.other]\n"),
                       "unknown key 'inner.other'"));
}

TEST(ReadToml, SyntaxErrorsGiveSourceLineAndColumn) {
  const std::string e = ReadError("steps = 5\nname = \"unterminated\n");
  EXPECT_TRUE(Contains(e, "test.toml:2:")) << e;
  EXPECT_TRUE(Contains(e, "TOML syntax error")) << e;
}

TEST(ReadTomlFile, MissingFileIsNotFoundAndNamesThePath) {
  TestConfig c;
  const Status s = ReadTomlFile("/nonexistent/dir/x.toml", FieldsOf(c));
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(s.message(), "cannot open config file "
                                    "'/nonexistent/dir/x.toml'"));
}

TEST(ApplyOverride, ParsesTheValueByTheFieldType) {
  TestConfig c;
  const std::vector<std::string> sets = {
      "steps=2000",       "gamma=0.5",         "flag=true",
      "name=my run",      "w=[0.1, 0.9]",      "inner.loss=\"both\"",
      "inner.deep.k=4",   "inner.n = 1e2"};
  const Status s = ApplyOverrides(sets, FieldsOf(c));
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(c.steps, 2000);
  EXPECT_DOUBLE_EQ(c.gamma, 0.5);
  EXPECT_TRUE(c.flag);
  EXPECT_EQ(c.name, "my run");
  EXPECT_EQ(c.w, (std::vector<double>{0.1, 0.9}));
  EXPECT_EQ(c.inner.loss, "both");
  EXPECT_EQ(c.inner.deep.k, 4);
  EXPECT_EQ(c.inner.n, 100);
  ASSERT_TRUE(ApplyOverride("w=0.3,0.7", FieldsOf(c)).ok());
  EXPECT_EQ(c.w, (std::vector<double>{0.3, 0.7}));
}

TEST(ApplyOverride, ValidatesLikeTheFileReader) {
  EXPECT_TRUE(Contains(SetError("steps=-1"),
                       "--set steps=-1: steps = -1 is out of range"));
  EXPECT_TRUE(Contains(SetError("gamma=1.5"), "allowed: [0, 1)"));
  EXPECT_TRUE(Contains(SetError("steps=abc"), "expected an integer, got 'abc'"));
  EXPECT_TRUE(Contains(SetError("steps=2.5"), "expected an integer"));
  EXPECT_TRUE(Contains(SetError("flag=yes"), "expected true or false"));
  EXPECT_TRUE(Contains(SetError("w=[0.5,x]"), "cannot read 'x'"));
  EXPECT_TRUE(Contains(SetError("w=[0.5,-1]"), "w[1] = -1 is out of range"));
  EXPECT_TRUE(Contains(SetError("inner.loss=all"), "choose one of"));
}

TEST(ApplyOverride, UnknownKeysListTheValidKeysOfTheirSection) {
  EXPECT_TRUE(Contains(SetError("stepz=1"),
                       "unknown key 'stepz'; valid keys at the top level: "
                       "name, steps, gamma, flag, w, inner"));
  EXPECT_TRUE(Contains(SetError("inner.lrr=1"),
                       "unknown key 'inner.lrr'; valid keys in [inner]: lr, "
                       "deep, n, loss"));
  EXPECT_TRUE(Contains(SetError("inner.deep.x=1"),
                       "valid keys in [inner.deep]: k"));
  EXPECT_TRUE(Contains(SetError("outer.x=1"), "unknown key 'outer'"));
  EXPECT_TRUE(Contains(SetError("inner=1"), "'inner' is a section, not a key"));
  EXPECT_TRUE(Contains(SetError("steps.x=1"), "'steps' is a key, not a section"));
  EXPECT_TRUE(Contains(SetError("steps"), "must be key=value"));
  EXPECT_TRUE(Contains(SetError("=3"), "must be key=value"));
  EXPECT_TRUE(Contains(SetError("inner..lr=3"), "empty component"));
}

TEST(ValidateFields, RejectsProgrammaticValuesOutsideTheirRange) {
  TestConfig c;
  EXPECT_TRUE(ValidateFields(FieldsOf(c)).ok());
  c.inner.n = 0;
  const Status s = ValidateFields(FieldsOf(c));
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(Contains(s.message(), "inner.n = 0 is out of range"));
}

TEST(WriteToml, RoundTripsEveryValueAndCommentsEachField) {
  TestConfig c;
  c.name = "quote \" and \\ back";
  c.steps = 123456789012;
  c.gamma = 0.1 + 0.2;  // not exactly representable in short decimal
  c.flag = true;
  c.w = {1.0 / 3.0, 2.0 / 3.0, 1e-12};
  c.inner.lr = 1.0;
  c.inner.loss = "projected";
  c.inner.deep.k = 9;
  const std::string text = WriteToml(FieldsOf(c), "resolved config\nline 2");
  EXPECT_TRUE(Contains(text, "# resolved config\n# line 2\n")) << text;
  EXPECT_TRUE(Contains(text, "# discount γ; allowed: [0, 1)\ngamma = "))
      << text;
  EXPECT_TRUE(Contains(text, "# the inner component\n[inner]\n")) << text;
  EXPECT_TRUE(Contains(text, "[inner.deep]\n")) << text;
  TestConfig back;
  back.steps = 0;
  back.inner.n = 5;
  const Status s = ReadToml(text, "written", FieldsOf(back));
  ASSERT_TRUE(s.ok()) << s.message() << "\n" << text;
  back.inner.n = 32;  // unchanged in c; the written text must carry it too
  EXPECT_EQ(back, c);
  TestConfig again;
  ASSERT_TRUE(ReadToml(text, "written", FieldsOf(again)).ok());
  EXPECT_EQ(WriteToml(FieldsOf(again), "resolved config\nline 2"), text);
}

TEST(WriteToml, WritesFieldsVisitedAfterASectionUnderTheirOwnSection) {
  // inner visits n and loss after its deep section: they must stay in
  // [inner], not fall into [inner.deep].
  TestConfig c;
  c.inner.n = 3;
  const std::string text = WriteToml(FieldsOf(c));
  EXPECT_LT(text.find("n = 3"), text.find("[inner.deep]")) << text;
}

TEST(DescribeFields, ListsEveryKeyWithTypeDefaultAllowedAndHelp) {
  TestConfig c;
  const std::string text = DescribeFields(FieldsOf(c));
  EXPECT_TRUE(Contains(text, "key")) << text;
  EXPECT_TRUE(Contains(text, "inner.deep.k")) << text;
  EXPECT_TRUE(Contains(text, "[inner]")) << text;
  for (const std::string line :
       {"steps", "gamma", "flag", "w", "inner.lr", "inner.n", "inner.loss"}) {
    EXPECT_TRUE(Contains(text, "  " + line + " ")) << line << "\n" << text;
  }
  EXPECT_TRUE(Contains(text, "marginal | projected | both")) << text;
  EXPECT_TRUE(Contains(text, "[0, 1)")) << text;
  EXPECT_TRUE(Contains(text, "discount γ")) << text;
}

TEST(TextTable, PadsEveryColumnButTheLastToItsWidestCellPlusTwo) {
  const std::vector<std::vector<std::string>> rows = {
      {"a", "bb", "c"}, {"dddd", "e", ""}, {"f"}};
  EXPECT_EQ(TextTable(rows),
            "  a     bb  c\n"
            "  dddd  e\n"
            "  f\n");
  EXPECT_EQ(TextTable(rows, /*trim_trailing_blanks=*/false),
            "  a     bb  c\n"
            "  dddd  e   \n"
            "  f\n");
}

TEST(ShortNumber, WritesPercentG) {
  EXPECT_EQ(ShortNumber(0.99), "0.99");
  EXPECT_EQ(ShortNumber(1234567.0), "1.23457e+06");
  EXPECT_EQ(ShortNumber(-2.0), "-2");
}

TEST(ChangedKeys, NamesEveryChangedKeyWithBothValuesInFileOrder) {
  const std::string before =
      "# a comment\nseed = 0\nenv = \"four_room\"\n[train]\n# steps\n"
      "steps = 5000\nepsilon = 0.1\n[learner.tabular_sf]\nlr = 0.3\n";
  const std::string after =
      "seed = 7\nenv = \"four_room\"\n[train]\nsteps = 6000\n"
      "epsilon = 0.1\n[learner.tabular_sf]\nlr = 0.5\nlr_power = 1\n";
  EXPECT_EQ(ChangedKeys(before, after),
            (std::vector<std::string>{"seed (0 -> 7)", "train.steps (5000 -> 6000)",
                                      "learner.tabular_sf.lr (0.3 -> 0.5)",
                                      "learner.tabular_sf.lr_power ((absent) -> 1)"}));
  EXPECT_EQ(ChangedKeys(after, before).back(),
            "learner.tabular_sf.lr_power (1 -> (absent))");
  // comments and blank lines alone are no change
  EXPECT_TRUE(ChangedKeys(before, "\n" + before + "# more\n").empty());
}

// A temporary folder of its own for a test.
std::string TestDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("dsf_config_io_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

TEST(ReadConfigText, RefusesWhatIsNotARegularFileBeforeReading) {
  const auto dev = ReadConfigText("/dev/zero", "config file");
  ASSERT_FALSE(dev.ok());
  EXPECT_EQ(dev.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(dev.status().message(),
                       "config file '/dev/zero' is not a regular file"));
  const std::string dir = TestDir("fifo");
  const std::string fifo = dir + "/c.toml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  // no writer: opening it would block, so a return proves it was not opened
  EXPECT_TRUE(Contains(ReadConfigText(fifo, "sweep file").status().message(),
                       "sweep file '" + fifo + "' is not a regular file"));
  EXPECT_TRUE(Contains(ReadConfigText(dir, "config file").status().message(),
                       "is a directory"));
  std::filesystem::remove_all(dir);
}

TEST(ReadConfigText, ReadsUpToTheLimitAndRefusesOneByteMore) {
  const std::string dir = TestDir("size");
  const std::string path = dir + "/c.toml";
  std::ofstream(path, std::ios::binary)
      << std::string(static_cast<size_t>(kMaxConfigFileBytes), '#');
  const auto at_limit = ReadConfigText(path, "config file");
  ASSERT_TRUE(at_limit.ok()) << at_limit.status().message();
  EXPECT_EQ(at_limit->size(), static_cast<size_t>(kMaxConfigFileBytes));
  std::ofstream(path, std::ios::binary | std::ios::app) << "#";
  const auto above = ReadConfigText(path, "config file");
  ASSERT_FALSE(above.ok());
  EXPECT_TRUE(Contains(above.status().message(), "has 1048577 bytes"))
      << above.status().message();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dsf
