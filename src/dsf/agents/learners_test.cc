#include "dsf/agents/learners.h"

#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// Records every field's key path and info.
class Recorder final : public FieldVisitor {
 public:
  void Field(std::string_view key, double& value,
             const FieldInfo& info) override {
    Add(key, info);
  }
  void Field(std::string_view key, int& value, const FieldInfo& info) override {
    Add(key, info);
  }
  void Field(std::string_view key, int64_t& value,
             const FieldInfo& info) override {
    Add(key, info);
  }
  void Field(std::string_view key, bool& value,
             const FieldInfo& info) override {
    Add(key, info);
  }
  void Field(std::string_view key, std::string& value,
             const FieldInfo& info) override {
    Add(key, info);
  }
  void Field(std::string_view key, std::vector<double>& value,
             const FieldInfo& info) override {
    Add(key, info);
  }
  void BeginSection(std::string_view name, std::string_view help) override {
    sections_.emplace_back(name);
  }
  void EndSection() override { sections_.pop_back(); }
  std::map<std::string, FieldInfo> fields;

 private:
  void Add(std::string_view key, const FieldInfo& info) {
    std::string path;
    for (const std::string& s : sections_) path += s + ".";
    fields[path + std::string(key)] = info;
  }
  std::vector<std::string> sections_;
};

const RiskOperator& Neutral() {
  static const auto op = std::move(MakeRiskOperator("neutral").value());
  return *op;
}

// Reacher's shape: obs 6, 9 actions, 4 features, no states.
EnvSpec ContinuousSpec() {
  EnvSpec spec;
  spec.name = "reacher";
  spec.obs_dim = 6;
  spec.num_actions = 9;
  spec.feature_dim = 4;
  return spec;
}

TEST(LearnerConfig, ListsEveryFieldWithHelpAndRanges) {
  LearnerConfig config;
  Recorder recorder;
  config.Fields(recorder);
  // A sample from every section (the deep sections hold ~45 more keys).
  const std::vector<std::string> expected = {
      "kind",
      "exact.tol",
      "tabular_sf.lr",
      "tabular_sf.lr_power",
      "tabular_sf.init",
      "tabular_dsf.num_quantiles",
      "tabular_dsf.lr",
      "tabular_dsf.lr_power",
      "tabular_dsf.kappa",
      "tabular_dsf.loss",
      "tabular_dsf.init",
      "sfdqn.network.hidden",
      "sfdqn.lr",
      "sfdqn.target_every",
      "sfdqn.replay.capacity",
      "sfdqn.huber",
      "dsfdqn.network.num_cosines",
      "dsfdqn.fractions",
      "dsfdqn.eval_quantiles",
      "dsfdqn.proposal.lr",
      "dsfdqn.replay.prioritized"};
  for (const std::string& key : expected) {
    ASSERT_TRUE(recorder.fields.count(key)) << key;
  }
  // Every field, listed or not, has a help line.
  for (const auto& [key, info] : recorder.fields) {
    EXPECT_FALSE(info.help.empty()) << key;
  }
  EXPECT_EQ(recorder.fields["kind"].choices,
            (std::vector<std::string>{"exact", "tabular_sf", "tabular_dsf",
                                      "sfdqn", "dsfdqn", "auto"}));
  EXPECT_EQ(recorder.fields["tabular_dsf.loss"].choices,
            (std::vector<std::string>{"marginal", "projected", "both"}));
  EXPECT_EQ(*recorder.fields["tabular_sf.lr"].min, 0.0);
  EXPECT_TRUE(recorder.fields["tabular_sf.lr"].min_exclusive);
  EXPECT_EQ(*recorder.fields["tabular_sf.lr_power"].max, 1.0);
}

TEST(ListLearners, NamesEachKindOnceAndFlagsTheDistributionalOne) {
  const std::vector<LearnerInfo> kinds = ListLearners();
  ASSERT_EQ(kinds.size(), 5u);
  EXPECT_EQ(kinds[0].kind, "exact");
  EXPECT_FALSE(kinds[1].distributional);
  EXPECT_TRUE(kinds[2].distributional);
  EXPECT_EQ(kinds[3].kind, "sfdqn");
  EXPECT_FALSE(kinds[3].distributional);
  EXPECT_EQ(kinds[4].kind, "dsfdqn");
  EXPECT_TRUE(kinds[4].distributional);
  for (const auto& k : kinds) EXPECT_FALSE(k.help.empty());
}

TEST(MakeLearner, MakesEveryKindOnATabularEnvironment) {
  auto env = MakeDeepSeaTreasure();
  for (const std::string kind : {"exact", "tabular_sf", "tabular_dsf"}) {
    LearnerConfig config;
    config.kind = kind;
    auto learner = MakeLearner(config, env->Spec(), env->Model(), Neutral());
    ASSERT_TRUE(learner.ok()) << kind << ": " << learner.status().message();
    EXPECT_EQ((*learner)->LearnsFromExperience(), kind != "exact");
  }
}

TEST(MakeLearner, AutoKindIsResolvedByTheRunNotHere) {
  auto env = MakeDeepSeaTreasure();
  LearnerConfig config;
  config.kind = "auto";
  auto learner = MakeLearner(config, env->Spec(), env->Model(), Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("resolves it from its algorithm"),
            std::string::npos)
      << learner.status().message();
}

TEST(MakeLearner, UnknownKindListsTheKinds) {
  LearnerConfig config;
  config.kind = "tabular_qr";
  auto env = MakeDeepSeaTreasure();
  auto learner = MakeLearner(config, env->Spec(), env->Model(), Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_EQ(learner.status().code(), StatusCode::kNotFound);
  EXPECT_NE(learner.status().message().find("tabular_qr"), std::string::npos);
  EXPECT_NE(learner.status().message().find("exact, tabular_sf, tabular_dsf"),
            std::string::npos)
      << learner.status().message();
}

TEST(MakeLearner, TabularKindsRefuseAnEnvironmentWithoutStates) {
  for (const std::string kind : {"tabular_sf", "tabular_dsf", "exact"}) {
    LearnerConfig config;
    config.kind = kind;
    auto learner = MakeLearner(config, ContinuousSpec(), nullptr, Neutral());
    ASSERT_FALSE(learner.ok()) << kind;
    EXPECT_EQ(learner.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(learner.status().message().find("reacher"), std::string::npos)
        << learner.status().message();
  }
}

TEST(MakeLearner, ExactRefusesAnEnvironmentWithoutAModel) {
  auto env = MakeDeepSeaTreasure();
  LearnerConfig config;
  config.kind = "exact";
  auto learner = MakeLearner(config, env->Spec(), nullptr, Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("has none"), std::string::npos)
      << learner.status().message();
}

TEST(MakeLearner, OutOfRangeValuesNameTheField) {
  auto env = MakeDeepSeaTreasure();
  LearnerConfig config;
  config.tabular_sf.lr = 0.0;
  auto learner = MakeLearner(config, env->Spec(), env->Model(), Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_EQ(learner.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(learner.status().message().find("tabular_sf.lr"),
            std::string::npos)
      << learner.status().message();

  LearnerConfig dsf;
  dsf.kind = "tabular_dsf";
  dsf.tabular_dsf.loss = "huber";
  learner = MakeLearner(dsf, env->Spec(), env->Model(), Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("marginal, projected, both"),
            std::string::npos)
      << learner.status().message();

  dsf.tabular_dsf.loss = "both";
  dsf.tabular_dsf.num_quantiles = 0;
  learner = MakeLearner(dsf, env->Spec(), env->Model(), Neutral());
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("num_quantiles"),
            std::string::npos);
}

TEST(EstimateLearnerFootprint, CountsReplayAndNetworksByHand) {
  LearnerConfig c;
  c.kind = "sfdqn";
  c.sfdqn.network.hidden = 64;
  c.sfdqn.network.hidden_layers = 2;
  c.sfdqn.train.replay.capacity = 1000;
  // ψ network 6 -> 64 -> 64 -> 36: (6·64 + 64) + (64·64 + 64) + (64·36 + 36)
  // = 448 + 4160 + 2340 = 6948 floats, held 5 times (online, target,
  // gradient, two Adam moments) = 138,960 bytes; replay: 1000 transitions
  // of (2·6 + 4) floats + an int32 action + a terminated byte = 69,000.
  const LearnerFootprint f = EstimateLearnerFootprint(c, ContinuousSpec());
  EXPECT_EQ(f.bytes, 138960.0 + 69000.0);
  EXPECT_NE(f.parts.find("replay buffer"), std::string::npos) << f.parts;
  // prioritized: a tree of 2·1024 sums and 2·1024 minima (doubles) more
  c.sfdqn.train.replay.prioritized = true;
  EXPECT_EQ(EstimateLearnerFootprint(c, ContinuousSpec()).bytes,
            138960.0 + 69000.0 + 4.0 * 1024 * 8);
  // the native engine with GPI targets: 9 floats and a byte per slot more
  c.sfdqn.engine = "native";
  c.sfdqn.train.target_action = "gpi";
  const LearnerFootprint native = EstimateLearnerFootprint(c, ContinuousSpec());
  EXPECT_EQ(native.bytes, 138960.0 + 69000.0 + 4.0 * 1024 * 8 + 1000.0 * 37);
  EXPECT_NE(native.parts.find("GPI target cache"), std::string::npos)
      << native.parts;
}

TEST(EstimateLearnerFootprint, CountsTablesByHand) {
  EnvSpec spec = ContinuousSpec();
  spec.num_states = 100;
  LearnerConfig c;
  c.kind = "tabular_dsf";
  c.tabular_dsf.num_quantiles = 8;
  // 100·9·4·8 = 28,800 doubles + 900 int64 visit counts
  EXPECT_EQ(EstimateLearnerFootprint(c, spec).bytes, 28800.0 * 8 + 900 * 8);
}

TEST(EstimateLearnerFootprint, CountsTheTabularDsfReplayAndLibraryValues) {
  EnvSpec spec = ContinuousSpec();
  spec.num_states = 100;
  LearnerConfig c;
  c.kind = "tabular_dsf";
  c.tabular_dsf.num_quantiles = 8;
  c.tabular_dsf.target_action = "gpi";
  c.tabular_dsf.replay.per_step = 5;
  c.tabular_dsf.replay.capacity = 1000;
  // the table above; the DGPI values 900 doubles + 900 visit counts; the
  // replay 1000 · (3 int32 + 1 byte + 4 doubles) + the sum tree's levels
  // of 1000, 128, 16 and 8 doubles
  EXPECT_EQ(EstimateLearnerFootprint(c, spec).bytes,
            28800.0 * 8 + 900 * 8 + 900.0 * 8 + 900 * 8 +
                1000.0 * (12 + 1 + 32) + (1000.0 + 128 + 16 + 8) * 8);
}

TEST(ValidateLearner, TabularDsfUpdateLibraryNeedsAConstantStepSize) {
  EnvSpec spec = ContinuousSpec();
  spec.num_states = 100;
  LearnerConfig c;
  c.kind = "tabular_dsf";
  c.tabular_dsf.update_library = true;
  c.tabular_dsf.lr_power = 0.6;
  const Status s = ValidateLearner(c, spec, nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("needs learner.tabular_dsf.lr_power = 0"),
            std::string::npos)
      << s.message();
  c.tabular_dsf.lr_power = 0.0;
  EXPECT_TRUE(ValidateLearner(c, spec, nullptr).ok());
}

TEST(ValidateLearner, ReprioritizeNeedsAPrioritizedReplay) {
  EnvSpec spec = ContinuousSpec();
  spec.num_states = 100;
  for (const std::string kind : {"tabular_sf", "tabular_dsf"}) {
    LearnerConfig c;
    c.kind = kind;
    TabularReplayConfig& replay =
        kind == "tabular_sf" ? c.tabular_sf.replay : c.tabular_dsf.replay;
    replay.per_step = 5;
    replay.prioritized = false;
    replay.reprioritize = true;
    const Status s = ValidateLearner(c, spec, nullptr);
    ASSERT_FALSE(s.ok()) << kind;
    EXPECT_NE(s.message().find("learner." + kind +
                               ".replay.reprioritize = true"),
              std::string::npos)
        << s.message();
    replay.prioritized = true;
    EXPECT_TRUE(ValidateLearner(c, spec, nullptr).ok()) << kind;
  }
}

TEST(ValidateLearner, RefusesAFootprintAboveTheLimitNamingItsParts) {
  LearnerConfig c;
  c.kind = "sfdqn";
  c.sfdqn.train.replay.capacity = 1000000000;  // 69 GB at this shape
  const Status s = ValidateLearner(c, ContinuousSpec(), nullptr);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("replay buffer 64.3 GiB (1e+09 transitions)"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("above the memory limit of 8 GiB"),
            std::string::npos)
      << s.message();
  EXPECT_TRUE(ValidateLearner(c, ContinuousSpec(), nullptr, 100.0 * (1 << 30)).ok());
}

}  // namespace
}  // namespace dsf
