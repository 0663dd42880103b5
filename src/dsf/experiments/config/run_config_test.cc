#include "dsf/experiments/config/run_config.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "dsf/experiments/config/config_io.h"

namespace dsf {
namespace {

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

RunConfig Valid() {
  RunConfig c;
  c.env = "four_room";
  c.w = {0.6, 0.3, 0.1};
  return c;
}

std::string SourceDir() {
  const char* dir = std::getenv("DSF_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

TEST(ValidateRunConfig, RequiresEnvAndWeights) {
  RunConfig c;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "env is required"));
  c.env = "four_room";
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "w is required"));
  EXPECT_TRUE(ValidateRunConfig(Valid()).ok());
}

TEST(ValidateRunConfig, AcceptsGammaInUnitIntervalOrTheEnvironmentSentinel) {
  RunConfig c = Valid();
  for (const double gamma : {kEnvGamma, 0.0, 0.5, 0.999}) {
    c.gamma = gamma;
    EXPECT_TRUE(ValidateRunConfig(c).ok()) << gamma;
  }
  c.gamma = -0.5;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(),
                       "gamma = -0.5 is out of range; allowed: [0, 1)"));
  c.gamma = 1.0;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(),
                       "gamma = 1 is out of range"));
}

TEST(ValidateRunConfig, RejectsNegativeCountsAndBadNames) {
  RunConfig c = Valid();
  c.train.steps = -10;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "train.steps = -10"));
  c = Valid();
  c.eval.episodes = 0;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "eval.episodes = 0"));
  c = Valid();
  c.eval.eval_every = -1;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "eval.eval_every = -1"));
  c = Valid();
  c.seed = -3;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "seed = -3"));
  c = Valid();
  c.name = "a/b";
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(),
                       "not a usable directory name"));
  c.name = "..";
  EXPECT_FALSE(ValidateRunConfig(c).ok());
  c.name = "my_run-2.a";
  EXPECT_TRUE(ValidateRunConfig(c).ok());
}

TEST(ValidateTask, ChecksDimensionAndSimplexAgainstTheEnvironment) {
  EnvSpec spec;
  spec.name = "four_room";
  spec.feature_dim = 3;
  RunConfig c = Valid();
  EXPECT_TRUE(ValidateTask(c, spec).ok());
  c.w = {0.5, 0.5};
  EXPECT_TRUE(Contains(ValidateTask(c, spec).message(),
                       "weight vector has 2 entries but the environment has "
                       "3 features"));
  c.w = {0.5, 0.5, 0.5};
  EXPECT_TRUE(Contains(ValidateTask(c, spec).message(), "weights sum to 1.5"));
}

TEST(ValidateRunConfig, OuterLoopsChooseTheirOwnTasks) {
  RunConfig c;
  c.env = "deep_sea_treasure";
  c.algorithm = "sfols";
  EXPECT_TRUE(ValidateRunConfig(c).ok()) << ValidateRunConfig(c).message();
  c.w = {0.5, 0.5};
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(),
                       "applies only to algorithm = \"single\""));
}

TEST(ValidateRunConfig, SfolsAndWcpiNeedTheNeutralRisk) {
  RunConfig c;
  c.env = "deep_sea_treasure";
  c.risk = "cvar(0.25)";
  for (const char* algorithm : {"sfols", "wcpi"}) {
    c.algorithm = algorithm;
    const std::string m = ValidateRunConfig(c).message();
    EXPECT_TRUE(Contains(m, "risk must be \"neutral\"")) << m;
    EXPECT_TRUE(Contains(m, "rdsfols and dgpi_wcpi")) << m;
  }
  for (const char* algorithm : {"rdsfols", "dgpi_wcpi"}) {
    c.algorithm = algorithm;
    EXPECT_TRUE(ValidateRunConfig(c).ok()) << algorithm;
  }
}

TEST(ValidateRunConfig, NamesTheAlgorithmsAndValueSources) {
  RunConfig c;
  c.env = "deep_sea_treasure";
  c.algorithm = "ols";
  const std::string m = ValidateRunConfig(c).message();
  EXPECT_TRUE(Contains(m, "algorithm")) << m;
  EXPECT_TRUE(Contains(m, "single, sfols, rdsfols, wcpi, dgpi_wcpi")) << m;
  c.algorithm = "sfols";
  c.value_source = "oracle";
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "monte_carlo_best"))
      << ValidateRunConfig(c).message();
  c.value_source = "auto";
  c.eval.test_tasks = 0;
  EXPECT_TRUE(Contains(ValidateRunConfig(c).message(), "eval.test_tasks"));
}

TEST(ResolvedValueSource, AutoIsMonteCarloForSfAndPredictedForDsf) {
  EXPECT_EQ(ResolvedValueSource("sfols", "auto"), "monte_carlo");
  EXPECT_EQ(ResolvedValueSource("wcpi", "auto"), "monte_carlo");
  EXPECT_EQ(ResolvedValueSource("rdsfols", "auto"), "predicted");
  EXPECT_EQ(ResolvedValueSource("dgpi_wcpi", "auto"), "predicted");
  EXPECT_EQ(ResolvedValueSource("rdsfols", "monte_carlo"), "monte_carlo");
  EXPECT_EQ(ResolvedValueSource("rdsfols", "monte_carlo_best"),
            "monte_carlo_best");
}

TEST(RunName, DerivesASanitizedDeterministicName) {
  RunConfig c = Valid();
  c.env = "random_mdp(states=20,seed=7)";
  c.learner.kind = "tabular_dsf";
  c.risk = "cvar(0.25)";
  c.seed = 3;
  EXPECT_EQ(RunName(c), "random_mdp_states_20_seed_7__tabular_dsf__cvar_0.25__seed3");
  c.name = "mine";
  EXPECT_EQ(RunName(c), "mine");
  c.name = "";
  c.algorithm = "rdsfols";
  EXPECT_EQ(RunName(c),
            "random_mdp_states_20_seed_7__rdsfols__tabular_dsf_cvar_0.25__seed3");
  EXPECT_EQ(SanitizeName("  a b//c) "), "a_b_c");
}

TEST(LoadRunConfig, ReadsTheMainJobConfigAndAppliesOverrides) {
  const std::vector<std::string> sets = {"train.steps=2000", "seed=4",
                                         "learner.tabular_dsf.lr=0.1"};
  auto c = LoadRunConfig(SourceDir() + "/configs/four_room_dsf.toml", sets);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->env, "four_room");
  EXPECT_EQ(c->learner.kind, "tabular_dsf");
  EXPECT_EQ(c->train.steps, 2000);
  EXPECT_EQ(c->seed, 4);
  EXPECT_DOUBLE_EQ(c->learner.tabular_dsf.lr, 0.1);
}

TEST(LoadRunConfig, RejectsUnknownKeysInLearnerSections) {
  const std::vector<std::string> sets = {"learner.tabular_dsf.quantiles=3"};
  auto c = LoadRunConfig(SourceDir() + "/configs/four_room_dsf.toml", sets);
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(Contains(c.status().message(),
                       "unknown key 'learner.tabular_dsf.quantiles'"))
      << c.status().message();
  EXPECT_TRUE(Contains(c.status().message(), "num_quantiles"));
}

TEST(RunConfigToml, RoundTripsThroughWriteAndRead) {
  RunConfig c = Valid();
  c.name = "x";
  c.seed = 9;
  c.gamma = 0.9;
  c.risk = "cvar(0.25)";
  c.learner.kind = "tabular_dsf";
  c.learner.tabular_dsf.num_quantiles = 16;
  c.train.steps = 1234;
  c.eval.eval_every = 100;
  const std::string text = WriteToml(FieldsOf(c));
  RunConfig back;
  const Status s = ReadToml(text, "written", FieldsOf(back));
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(WriteToml(FieldsOf(back)), text);
  EXPECT_EQ(back.w, c.w);
  EXPECT_EQ(back.learner.tabular_dsf.num_quantiles, 16);
  EXPECT_EQ(back.eval.eval_every, 100);
}

}  // namespace
}  // namespace dsf
