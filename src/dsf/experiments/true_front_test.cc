// The exact CCS of a tabular environment as the true front of an
// exact-learner run (true_front.h), checked against the chain's hand-solved
// CCS {(1, 0), (0, γ²)} (envs/tabular/chain.h); a front found before is
// reused only for the same environment and γ; true_front.json round trips.
#include "dsf/experiments/true_front.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/run_setup.h"

namespace dsf {
namespace {

// dst_sfols_exact.toml on chain(states=3), resolved (γ = 0.9; its
// normalized spec is "chain": 3 states is the default).
Components ChainComponents(std::vector<std::string> sets = {}) {
  const char* source = std::getenv("DSF_SOURCE_DIR");
  sets.push_back("env=chain(states=3)");
  auto config = LoadRunConfig(
      std::string(source ? source : ".") + "/configs/dst_sfols_exact.toml",
      sets);
  EXPECT_TRUE(config.ok()) << config.status().message();
  auto components = MakeComponents(*config);
  EXPECT_TRUE(components.ok()) << components.status().message();
  return std::move(components).value();
}

const std::vector<std::vector<double>> kChainCcs = {{1.0, 0.0}, {0.0, 0.81}};

TEST(TrueFront, ChainExactCcsIsFoundWithProgressAfterEverySolve) {
  const Components c = ChainComponents();
  std::vector<std::pair<int, int>> calls;  // (solves, vectors)
  const auto front = KnownTrueFront(
      c.resolved, *c.env, nullptr,
      [&](int solves, int vectors) { calls.emplace_back(solves, vectors); });
  ASSERT_TRUE(front.ok()) << front.status().message();
  ASSERT_TRUE(front->has_value());
  EXPECT_EQ((*front)->source, "exact_ccs");
  EXPECT_EQ((*front)->env, "chain");
  EXPECT_EQ((*front)->gamma, 0.9);
  ASSERT_EQ((*front)->vectors.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    for (size_t j = 0; j < 2; ++j) {
      EXPECT_NEAR((*front)->vectors[i][j], kChainCcs[i][j], 1e-9);
    }
  }
  // the two corners, then the interior corner weight that adds nothing
  ASSERT_GE(calls.size(), 2u);
  for (size_t i = 0; i < calls.size(); ++i) {
    EXPECT_EQ(calls[i].first, static_cast<int>(i) + 1);
  }
  EXPECT_EQ(calls.back().second, 2);
}

TEST(TrueFront, AFrontFoundBeforeIsReusedOnlyForTheSameEnvAndGamma) {
  const Components c = ChainComponents();
  // a marker front no solve would give
  const TrueFront marked{.vectors = {{7.0, 7.0}},
                         .source = "exact_ccs",
                         .env = "chain",
                         .gamma = 0.9};
  int solves = 0;
  const auto count = [&](int, int) { ++solves; };
  const auto reused = KnownTrueFront(c.resolved, *c.env, &marked, count);
  ASSERT_TRUE(reused.ok() && reused->has_value());
  EXPECT_EQ((*reused)->vectors, marked.vectors);
  EXPECT_EQ(solves, 0);

  // another γ, another environment or another source is solved again
  TrueFront other_gamma = marked, other_env = marked, other_source = marked;
  other_gamma.gamma = 0.8;
  other_env.env = "chain(states=4)";
  other_source.source = "deep_sea_treasure_front";
  for (const TrueFront* other : {&other_gamma, &other_env, &other_source}) {
    const int before = solves;
    const auto again = KnownTrueFront(c.resolved, *c.env, other, count);
    ASSERT_TRUE(again.ok() && again->has_value());
    EXPECT_EQ((*again)->vectors.size(), 2u);
    EXPECT_GT(solves, before);
  }
}

TEST(TrueFront, JsonRoundTripsAndBadJsonIsRefused) {
  const TrueFront front{.vectors = {{1.0, 0.0}, {0.1, 0.81}},
                        .source = "exact_ccs",
                        .env = "chain(states=3)",
                        .gamma = 0.9};
  const auto parsed = ParseTrueFrontJson(TrueFrontJson(front));
  ASSERT_TRUE(parsed.ok()) << parsed.status().message();
  EXPECT_EQ(parsed->vectors, front.vectors);
  EXPECT_EQ(parsed->source, front.source);
  EXPECT_EQ(parsed->env, front.env);
  EXPECT_EQ(parsed->gamma, front.gamma);
  for (const char* bad :
       {"", "[1, 2]", "{\"source\": \"exact_ccs\"}",
        "{\"source\": \"exact_ccs\", \"env\": \"chain\", \"gamma\": 0.9, "
        "\"vectors\": [[1, \"x\"]]}",
        "{\"source\": \"exact_ccs\", \"vectors\": [[1, 0]]}"}) {
    EXPECT_FALSE(ParseTrueFrontJson(bad).ok()) << bad;
  }
}

}  // namespace
}  // namespace dsf
