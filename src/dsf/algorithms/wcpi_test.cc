#include "dsf/algorithms/wcpi.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"

namespace dsf {
namespace {

using Vec = std::vector<double>;

void ExpectNear(const Vec& a, const Vec& b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], tol) << i;
}

// The value vector of the optimal deterministic policy for w at the start
// of Deep Sea Treasure.
Vec DeepSeaValue(const TabularModel& model, const Vec& w) {
  const OptimalSolution sol = SolveOptimal(model, w, kDeepSeaTreasureGamma);
  return InitialPsi(model,
                    TabularPolicy::Deterministic(sol.policy, model.num_actions),
                    sol.psi);
}

// Runs WCPI on Deep Sea Treasure to the end; returns the weights asked for.
std::vector<Vec> RunToEnd(Wcpi& wcpi, const TabularModel& model) {
  std::vector<Vec> asked;
  while (std::optional<Vec> w = wcpi.NextWeight()) {
    asked.push_back(*w);
    const Status status = wcpi.AddPolicy(*w, DeepSeaValue(model, *w));
    EXPECT_TRUE(status.ok()) << status.message();
    if (!status.ok()) break;
  }
  return asked;
}

TEST(Wcpi, FirstWeightIsTheConstructorsDirichletDraw) {
  Rng rng(3), same(3);
  Wcpi wcpi(3, WcpiConfig(), rng);
  const Vec expected = SampleDirichlet1(3, same);
  EXPECT_EQ(wcpi.NextWeight(), expected);
  EXPECT_EQ(wcpi.NextWeight(), expected);  // asked again before the report
  EXPECT_FALSE(wcpi.Done());
}

TEST(Wcpi, NextWeightIsTheHandComputedWorstCase) {
  Rng rng(1);
  Wcpi wcpi(2, WcpiConfig(), rng);
  // v1 = (2, 0): max_j v_jᵀw = 2·w0 is least at w̄ = (0, 1), value 0.
  ASSERT_TRUE(wcpi.AddPolicy(*wcpi.NextWeight(), Vec{2, 0}).ok());
  ExpectNear(*wcpi.NextWeight(), {0, 1}, 1e-9);
  EXPECT_NEAR(wcpi.state().worst_case_values.back(), 0.0, 1e-9);

  // v2 = (0, 1): max(2·w0, w1) is least where 2·w0 = 1 − w0: w̄ = (1/3,
  // 2/3), value 2/3.
  ASSERT_TRUE(wcpi.AddPolicy(Vec{0, 1}, Vec{0, 1}).ok());
  ExpectNear(*wcpi.NextWeight(), {1.0 / 3, 2.0 / 3}, 1e-9);
  EXPECT_NEAR(wcpi.state().worst_case_values.back(), 2.0 / 3, 1e-9);
  EXPECT_FALSE(wcpi.Done());

  // v3 = (0.5, 0.5) is worth 1/2 < 2/3 at w̄: no improvement, stop.
  ASSERT_TRUE(wcpi.AddPolicy(*wcpi.NextWeight(), Vec{0.5, 0.5}).ok());
  EXPECT_NEAR(wcpi.state().worst_case_values.back(), 2.0 / 3, 1e-9);
  EXPECT_TRUE(wcpi.Done());
  EXPECT_FALSE(wcpi.NextWeight().has_value());
  const Status late = wcpi.AddPolicy(Vec{0.5, 0.5}, Vec{1, 1});
  EXPECT_EQ(late.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(wcpi.state().iteration, 3);
}

TEST(Wcpi, StopsWhenTheWorstCaseWeightRepeats) {
  WcpiConfig config;
  config.improvement_tol = 0;  // isolate the repeat rule
  Rng rng(2);
  Wcpi wcpi(2, config, rng);
  ASSERT_TRUE(wcpi.AddPolicy(*wcpi.NextWeight(), Vec{1, 0}).ok());
  ExpectNear(*wcpi.NextWeight(), {0, 1}, 1e-9);
  // max(w0, w0 − w1) = w0: w̄ = (0, 1) again, which was just trained.
  ASSERT_TRUE(wcpi.AddPolicy(Vec{0, 1}, Vec{1, -1}).ok());
  EXPECT_TRUE(wcpi.Done());
  EXPECT_FALSE(wcpi.NextWeight().has_value());
}

TEST(Wcpi, StopsAtMaxIterations) {
  WcpiConfig config;
  config.max_iterations = 1;
  Rng rng(4);
  Wcpi wcpi(2, config, rng);
  ASSERT_TRUE(wcpi.AddPolicy(*wcpi.NextWeight(), Vec{1, 0}).ok());
  EXPECT_TRUE(wcpi.Done());
  EXPECT_EQ(wcpi.state().iteration, 1);
}

TEST(Wcpi, RejectsReportsThatDoNotMatchThePendingWeight) {
  Rng rng(5);
  Wcpi wcpi(2, WcpiConfig(), rng);
  const Vec w = *wcpi.NextWeight();
  EXPECT_EQ(wcpi.AddPolicy(Vec{w[0] + 0.1, w[1] - 0.1}, Vec{1, 0}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(wcpi.AddPolicy(w, Vec{1, 0, 0}).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(wcpi.state().iteration, 0);
}

TEST(Wcpi, DeepSeaTreasureWorstCaseBeatsEverySinglePolicy) {
  const std::shared_ptr<const TabularModel> model = MakeDeepSeaTreasureModel();
  // A seed whose first task cares mostly about treasure, so the first policy
  // is slow and the worst case (time, w = (0, 1)) has room to improve.
  uint64_t seed = 0;
  for (Rng probe(seed); SampleDirichlet1(2, probe)[0] < 0.9;
       probe = Rng(seed)) {
    ++seed;
  }
  Rng rng(seed);
  Wcpi wcpi(2, WcpiConfig(), rng);
  RunToEnd(wcpi, *model);
  const WcpiState& s = wcpi.state();
  ASSERT_TRUE(wcpi.Done());
  ASSERT_GE(s.vectors.size(), 2u);
  EXPECT_LT(s.worst_case_values.front(), s.worst_case_values.back() - 1.0);

  // The worst case of one vector over the simplex is its smallest entry;
  // the set's worst case is at least the best of those (minimax).
  double best_single = -INFINITY;
  for (const Vec& v : s.vectors) {
    best_single = std::max(best_single, *std::min_element(v.begin(), v.end()));
  }
  const double final_value = s.worst_case_values.back();
  EXPECT_GE(final_value, best_single - 1e-9);
  // Worst-case values never decrease as policies are added.
  for (size_t k = 1; k < s.worst_case_values.size(); ++k) {
    EXPECT_GE(s.worst_case_values[k], s.worst_case_values[k - 1] - 1e-9);
  }
  // And no set of optimal policies does better than all of them together:
  // the worst case of the ten discounted front points.
  std::vector<Vec> front;
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    const int n = t.row + t.col;
    const double g = kDeepSeaTreasureGamma;
    front.push_back(
        {t.value * std::pow(g, n - 1), -(1.0 - std::pow(g, n)) / (1.0 - g)});
  }
  StatusOr<WorstCase> all = WorstCaseWeight(front, 2);
  ASSERT_TRUE(all.ok()) << all.status().message();
  EXPECT_LE(final_value, all->value + 1e-6);
}

TEST(Wcpi, IsDeterministicUnderASeedAndResumesIdentically) {
  const std::shared_ptr<const TabularModel> model = MakeDeepSeaTreasureModel();
  Rng a(21), b(21);
  Wcpi first(2, WcpiConfig(), a);
  Wcpi second(2, WcpiConfig(), b);
  const std::vector<Vec> asked = RunToEnd(first, *model);
  EXPECT_EQ(RunToEnd(second, *model), asked);
  EXPECT_EQ(first.state().worst_case_values, second.state().worst_case_values);
  ASSERT_GE(asked.size(), 2u);

  // A checkpoint after the first policy, restored into a fresh Wcpi.
  Rng c(21);
  Wcpi partial(2, WcpiConfig(), c);
  const Vec w = *partial.NextWeight();
  ASSERT_TRUE(partial.AddPolicy(w, DeepSeaValue(*model, w)).ok());
  Wcpi resumed(2, WcpiConfig(), partial.state());
  std::vector<Vec> rest = RunToEnd(resumed, *model);
  rest.insert(rest.begin(), w);
  EXPECT_EQ(rest, asked);
  EXPECT_EQ(resumed.state().vectors, first.state().vectors);
  EXPECT_EQ(resumed.state().done, first.state().done);
}

TEST(WcpiConfig, ListsItsFieldsWithRanges) {
  WcpiConfig config;
  EXPECT_TRUE(ValidateFields([&](FieldVisitor& v) { config.Fields(v); }).ok());
  config.repeat_tol = -1;
  const Status bad = ValidateFields([&](FieldVisitor& v) { config.Fields(v); });
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("repeat_tol"), std::string::npos);
}

}  // namespace
}  // namespace dsf
