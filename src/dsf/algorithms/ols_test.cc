#include "dsf/algorithms/ols.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"

namespace dsf {
namespace {

using Vec = std::vector<double>;

double MaxNorm(const Vec& a, const Vec& b) {
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

bool ContainsNear(const std::vector<Vec>& set, const Vec& x, double tol) {
  for (const Vec& y : set) {
    if (MaxNorm(x, y) <= tol) return true;
  }
  return false;
}

// The exact inner solver: the value vector of the optimal deterministic
// policy for w at the start of Deep Sea Treasure.
class DeepSeaOracle {
 public:
  DeepSeaOracle() : model_(MakeDeepSeaTreasureModel()) {}
  Vec operator()(const Vec& w) const {
    const OptimalSolution sol = SolveOptimal(*model_, w, kDeepSeaTreasureGamma);
    return InitialPsi(
        *model_, TabularPolicy::Deterministic(sol.policy, model_->num_actions),
        sol.psi);
  }

 private:
  std::shared_ptr<const TabularModel> model_;
};

// The box of DST value vectors: φ_0 ∈ [0, 23.7], φ_1 ∈ [−1, 0], over 1 − γ.
const Vec kDstLo = {0.0, -1.0 / (1.0 - kDeepSeaTreasureGamma)};
const Vec kDstHi = {23.7 / (1.0 - kDeepSeaTreasureGamma), 0.0};

// The discounted Pareto front: treasure k at Manhattan distance n = row +
// col is reached in n steps, worth (T·γ^(n−1), −(1−γ^n)/(1−γ)).
std::vector<Vec> DeepSeaFront() {
  const double g = kDeepSeaTreasureGamma;
  std::vector<Vec> front;
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    const int n = t.row + t.col;
    front.push_back(
        {t.value * std::pow(g, n - 1), -(1.0 - std::pow(g, n)) / (1.0 - g)});
  }
  return front;
}

// Runs OLS to the end; returns the weights it asked for, in order.
std::vector<Vec> RunToEnd(Ols& ols, const DeepSeaOracle& oracle) {
  std::vector<Vec> asked;
  while (std::optional<Vec> w = ols.NextWeight()) {
    asked.push_back(*w);
    StatusOr<bool> added = ols.AddPolicy(*w, oracle(*w));
    EXPECT_TRUE(added.ok()) << added.status().message();
    if (!added.ok()) break;
  }
  return asked;
}

TEST(Ols, FindsTheWholeDeepSeaTreasureFrontWithTheExactOracle) {
  OlsConfig config;
  config.max_iterations = 100;
  Ols ols(2, config, kDstLo, kDstHi);
  const DeepSeaOracle oracle;
  const std::vector<Vec> asked = RunToEnd(ols, oracle);

  const OlsState& s = ols.state();
  EXPECT_TRUE(ols.Done());
  EXPECT_TRUE(s.queue.empty());
  EXPECT_LT(s.iteration, config.max_iterations);
  EXPECT_EQ(static_cast<size_t>(s.iteration), asked.size());
  // Every front point is in the CCS and the CCS holds nothing else.
  const std::vector<Vec> front = DeepSeaFront();
  for (const Vec& f : front) {
    EXPECT_TRUE(ContainsNear(s.vectors, f, 1e-6))
        << "missing front point (" << f[0] << ", " << f[1] << ")";
  }
  EXPECT_EQ(s.vectors.size(), front.size());
  // The first two tasks are the simplex corners, in index order.
  ASSERT_GE(asked.size(), 2u);
  EXPECT_EQ(asked[0], (Vec{1, 0}));
  EXPECT_EQ(asked[1], (Vec{0, 1}));
}

TEST(Ols, QueuesTheCornerWeightsOfUnitVectorsWithOptimisticPriorities) {
  // Three features, value box [0, 1]^3, and the oracle answers e_i at e_i.
  Ols ols(3, OlsConfig(), {0, 0, 0}, {1, 1, 1});
  for (int i = 0; i < 3; ++i) {
    std::optional<Vec> w = ols.NextWeight();
    ASSERT_TRUE(w.has_value());
    Vec e(3, 0.0);
    e[i] = 1.0;
    EXPECT_EQ(*w, e) << "corner " << i;
    StatusOr<bool> added = ols.AddPolicy(*w, e);
    ASSERT_TRUE(added.ok()) << added.status().message();
    EXPECT_TRUE(*added);
    if (i == 1) {
      // After e0, e1: e2 (dropped by line 10 since e1 ties there) is back
      // with Δ = 1 − 0, and the edge midpoint with Δ = 1 − 1/2.
      ASSERT_EQ(ols.state().queue.size(), 2u);
      const auto& q = ols.state().queue;
      for (const QueuedWeight& qw : q) {
        if (MaxNorm(qw.w, {0, 0, 1}) < 1e-9) {
          EXPECT_NEAR(qw.priority, 1.0, 1e-9);
        } else {
          EXPECT_LT(MaxNorm(qw.w, {0.5, 0.5, 0}), 1e-9);
          EXPECT_NEAR(qw.priority, 0.5, 1e-9);
        }
      }
    }
  }

  // max(w0, w1, w2) has corners at the three edge midpoints (Δ = 1 − 1/2)
  // and the centroid (Δ = 1 − 1/3); the simplex corners are visited.
  const std::vector<QueuedWeight>& queue = ols.state().queue;
  ASSERT_EQ(queue.size(), 4u);
  const std::vector<std::pair<Vec, double>> expected = {
      {{0.5, 0.5, 0}, 0.5},
      {{0.5, 0, 0.5}, 0.5},
      {{0, 0.5, 0.5}, 0.5},
      {{1.0 / 3, 1.0 / 3, 1.0 / 3}, 2.0 / 3}};
  for (const auto& [w, priority] : expected) {
    bool found = false;
    for (const QueuedWeight& q : queue) {
      if (MaxNorm(q.w, w) < 1e-9) {
        found = true;
        EXPECT_NEAR(q.priority, priority, 1e-9);
      }
    }
    EXPECT_TRUE(found) << "missing corner " << w[0] << "," << w[1] << ","
                       << w[2];
  }

  // The centroid has the largest priority; then the midpoints, the earliest
  // queued first.
  std::optional<Vec> w = ols.NextWeight();
  ASSERT_TRUE(w.has_value());
  EXPECT_LT(MaxNorm(*w, {1.0 / 3, 1.0 / 3, 1.0 / 3}), 1e-9);
  StatusOr<bool> added = ols.AddPolicy(*w, Vec{1, 0, 0});
  ASSERT_TRUE(added.ok());
  EXPECT_FALSE(*added);  // a duplicate
  w = ols.NextWeight();
  ASSERT_TRUE(w.has_value());
  EXPECT_LT(MaxNorm(*w, {0.5, 0.5, 0}), 1e-9);
}

// GPI-LS by hand, after the unit vectors e0, e1, e2 of the test above (the
// queue: the three edge midpoints, optimistic 0.5, and the centroid, 2/3,
// which OLS picks). The library's GPI policy is worth u = (0.8, 0.8, 0) at
// (0.5, 0.5, 0), (0.6, 0, 0.6) at (0.5, 0, 0.5), (0, 0.5, 0.5) at
// (0, 0.5, 0.5) and (0.4, 0.4, 0.4) at the centroid. The priority of w_c
// is max_u uᵀw_c − v^SMP(w_c) (v^SMP = 1/2 at a midpoint, 1/3 at the
// centroid):
//   (0.5, 0.5, 0):  max(0.8, 0.3, 0.25, 0.4) − 0.5       = 0.3
//   (0.5, 0, 0.5):  max(0.4, 0.6, 0.25, 0.4) − 0.5       = 0.1
//   (0, 0.5, 0.5):  max(0.4, 0.3, 0.5, 0.4) − 0.5        = 0
//   centroid:       max(1.6/3, 0.4, 1/3, 0.4) − 1/3      = 0.2
// so GPI-LS picks (0.5, 0.5, 0).
TEST(Ols, GpiPrioritiesAreTheGpiImprovementOverTheCcs) {
  OlsConfig config;
  config.priority = "gpi";
  Ols ols(3, config, {0, 0, 0}, {1, 1, 1});
  for (int i = 0; i < 3; ++i) {
    // the simplex corners keep their top priority; before the third pick
    // e2 is back with a finite one, beside the midpoint (0.5, 0.5, 0)
    EXPECT_EQ(ols.GpiPriorityWeights().size(), i < 2 ? 0u : 2u) << i;
    std::optional<Vec> w = ols.NextWeight();
    ASSERT_TRUE(w.has_value());
    ASSERT_TRUE(ols.AddPolicy(*w, *w).ok());
  }
  const std::vector<std::pair<Vec, Vec>> gpi = {
      {{0.5, 0.5, 0}, {0.8, 0.8, 0}},
      {{0.5, 0, 0.5}, {0.6, 0, 0.6}},
      {{0, 0.5, 0.5}, {0, 0.5, 0.5}},
      {{1.0 / 3, 1.0 / 3, 1.0 / 3}, {0.4, 0.4, 0.4}}};
  const std::vector<double> want = {0.3, 0.1, 0.0, 0.2};
  const std::vector<Vec> weights = ols.GpiPriorityWeights();
  ASSERT_EQ(weights.size(), 4u);
  std::vector<Vec> values;
  for (const Vec& w : weights) {
    for (const auto& [at, u] : gpi) {
      if (MaxNorm(w, at) < 1e-9) values.push_back(u);
    }
  }
  ASSERT_EQ(values.size(), 4u);
  EXPECT_FALSE(ols.SetGpiPriorities(std::vector<Vec>(3, Vec{0, 0, 0})).ok());
  EXPECT_FALSE(
      ols.SetGpiPriorities(std::vector<Vec>(4, Vec{0, NAN, 0})).ok());
  ASSERT_TRUE(ols.SetGpiPriorities(values).ok());
  for (const QueuedWeight& q : ols.state().queue) {
    for (size_t j = 0; j < gpi.size(); ++j) {
      if (MaxNorm(q.w, gpi[j].first) < 1e-9) {
        EXPECT_NEAR(q.priority, want[j], 1e-12) << j;
      }
    }
  }
  std::optional<Vec> w = ols.NextWeight();
  ASSERT_TRUE(w.has_value());
  EXPECT_LT(MaxNorm(*w, {0.5, 0.5, 0}), 1e-9);
  // while the pick awaits its AddPolicy, nothing is reprioritized
  EXPECT_TRUE(ols.GpiPriorityWeights().empty());
  const std::vector<QueuedWeight> before = ols.state().queue;
  EXPECT_TRUE(ols.SetGpiPriorities({}).ok());
  ASSERT_EQ(ols.state().queue.size(), before.size());
  for (size_t j = 0; j < before.size(); ++j) {
    EXPECT_EQ(ols.state().queue[j].priority, before[j].priority);
  }
}

TEST(Ols, RefusesDuplicateAndDominatedVectors) {
  OlsConfig config;
  config.duplicate_tol = 1e-6;
  {
    Ols ols(2, config, {0, 0}, {2, 2});
    std::optional<Vec> w = ols.NextWeight();
    ASSERT_TRUE(*ols.AddPolicy(*w, Vec{1, 0}));
    w = ols.NextWeight();
    StatusOr<bool> added = ols.AddPolicy(*w, Vec{1 + 1e-9, 1e-9});
    ASSERT_TRUE(added.ok());
    EXPECT_FALSE(*added);
    EXPECT_EQ(ols.state().vectors.size(), 1u);
    EXPECT_EQ(ols.state().visited.size(), 2u);
  }
  {
    Ols ols(2, config, {0, 0}, {2, 2});
    std::optional<Vec> w = ols.NextWeight();
    ASSERT_TRUE(*ols.AddPolicy(*w, Vec{1, 1}));
    w = ols.NextWeight();
    // Below (1, 1) everywhere except a tie at e0: dominated.
    StatusOr<bool> added = ols.AddPolicy(*w, Vec{1, 0.5});
    ASSERT_TRUE(added.ok());
    EXPECT_FALSE(*added);
    EXPECT_EQ(ols.state().vectors, (std::vector<Vec>{{1, 1}}));
    EXPECT_EQ(ols.state().iteration, 2);
    EXPECT_EQ(ols.state().visited_values, (Vec{1, 1}));
    EXPECT_TRUE(ols.Done());
    EXPECT_FALSE(ols.NextWeight().has_value());
  }
}

TEST(Ols, StopsAfterMaxIterations) {
  OlsConfig config;
  config.max_iterations = 3;
  Ols ols(2, config, kDstLo, kDstHi);
  const std::vector<Vec> asked = RunToEnd(ols, DeepSeaOracle());
  EXPECT_EQ(asked.size(), 3u);
  EXPECT_EQ(ols.state().iteration, 3);
  EXPECT_TRUE(ols.Done());
  EXPECT_FALSE(ols.state().queue.empty());
  EXPECT_FALSE(ols.NextWeight().has_value());
}

TEST(Ols, RejectsReportsThatDoNotMatchThePendingWeight) {
  Ols ols(2, OlsConfig(), {0, 0}, {1, 1});
  StatusOr<bool> early = ols.AddPolicy(Vec{1, 0}, Vec{1, 0});
  ASSERT_FALSE(early.ok());
  EXPECT_EQ(early.status().code(), StatusCode::kFailedPrecondition);

  std::optional<Vec> w = ols.NextWeight();
  EXPECT_EQ(ols.NextWeight(), w);  // asked again before the report
  StatusOr<bool> wrong = ols.AddPolicy(Vec{0, 1}, Vec{1, 0});
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(wrong.status().code(), StatusCode::kInvalidArgument);
  StatusOr<bool> size = ols.AddPolicy(*w, Vec{1, 0, 0});
  ASSERT_FALSE(size.ok());
  StatusOr<bool> nan =
      ols.AddPolicy(*w, Vec{std::numeric_limits<double>::quiet_NaN(), 0});
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(ols.state().iteration, 0);
  EXPECT_TRUE(ols.AddPolicy(*w, Vec{1, 0}).ok());
}

TEST(Ols, SolverFailureIsAnErrorAndLeavesTheStateUnchanged) {
  // A box [3, 4]^2 that the reported values contradict: at the midpoint the
  // optimistic LP needs v ≥ 3 and v0, v1 ≤ 2 (the values at e0, e1).
  Ols ols(2, OlsConfig(), {3, 3}, {4, 4});
  ASSERT_TRUE(ols.AddPolicy(*ols.NextWeight(), Vec{2, 0}).ok());
  const Vec w = *ols.NextWeight();
  const OlsState before = ols.state();
  StatusOr<bool> added = ols.AddPolicy(w, Vec{0, 2});
  ASSERT_FALSE(added.ok());
  EXPECT_NE(added.status().message().find("optimistic value"),
            std::string::npos)
      << added.status().message();
  EXPECT_EQ(ols.state().iteration, before.iteration);
  EXPECT_EQ(ols.state().vectors, before.vectors);
  EXPECT_EQ(ols.state().visited, before.visited);
  EXPECT_EQ(ols.state().pending, before.pending);
}

TEST(Ols, RestoredStateContinuesExactlyAsTheUninterruptedLoop) {
  OlsConfig config;
  config.max_iterations = 100;
  const DeepSeaOracle oracle;
  Ols reference(2, config, kDstLo, kDstHi);
  const std::vector<Vec> all = RunToEnd(reference, oracle);
  ASSERT_GT(all.size(), 6u);

  for (const bool mid_task : {false, true}) {
    // Five tasks, a checkpoint (optionally with a popped, unreported
    // weight), then a fresh Ols from it.
    Ols first(2, config, kDstLo, kDstHi);
    std::vector<Vec> asked;
    for (int k = 0; k < 5; ++k) {
      const Vec w = *first.NextWeight();
      asked.push_back(w);
      ASSERT_TRUE(first.AddPolicy(w, oracle(w)).ok());
    }
    if (mid_task) first.NextWeight();
    Ols resumed(2, config, kDstLo, kDstHi, first.state());
    for (const Vec& w : RunToEnd(resumed, oracle)) asked.push_back(w);

    EXPECT_EQ(asked, all) << "mid_task = " << mid_task;
    EXPECT_EQ(resumed.state().vectors, reference.state().vectors);
    EXPECT_EQ(resumed.state().visited_values, reference.state().visited_values);
  }
}

TEST(OlsConfig, ListsItsFieldsWithRanges) {
  OlsConfig config;
  EXPECT_TRUE(ValidateFields([&](FieldVisitor& v) { config.Fields(v); }).ok());
  config.min_priority = -1;
  const Status bad = ValidateFields([&](FieldVisitor& v) { config.Fields(v); });
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("min_priority"), std::string::npos);
}

// The SFOLS reference's remove_obsolete_values, by hand on d = 2: v1 = (1, 0)
// at w = (1, 0), v2 = (0, 1) at (0, 1), then at the corner (0.5, 0.5) an
// estimate v3 = (1.2, 0.9) above v1 everywhere. v1 is at the CCS maximum at
// the visited weights (1, 0) (value 1) and (0.5, 0.5) (0.5, tied with v2),
// but v3 is above it at both (1.2 and 1.05), so v1 is obsolete; v2 stays
// (at (0, 1): 1 against v3's 0.9). Without the option all three stay.
TEST(Ols, RemovesTheVectorsANewOneMakesObsolete) {
  for (const bool remove : {true, false}) {
    OlsConfig config;
    config.remove_obsolete = remove;
    Ols ols(2, config, {0, 0}, {2, 2});
    const std::vector<std::vector<double>> values = {
        {1.0, 0.0}, {0.0, 1.0}, {1.2, 0.9}};
    for (const std::vector<double>& v : values) {
      const auto w = ols.NextWeight();
      ASSERT_TRUE(w.has_value());
      const auto joined = ols.AddPolicy(*w, v);
      ASSERT_TRUE(joined.ok()) << joined.status().message();
      EXPECT_TRUE(*joined);
    }
    SCOPED_TRACE(remove);
    const auto& vectors = ols.state().vectors;
    const auto& weights = ols.state().weights;
    if (remove) {
      ASSERT_EQ(vectors.size(), 2u);
      EXPECT_EQ(vectors[0], (std::vector<double>{0.0, 1.0}));
      EXPECT_EQ(vectors[1], (std::vector<double>{1.2, 0.9}));
      EXPECT_EQ(weights[0], (std::vector<double>{0.0, 1.0}));
      EXPECT_EQ(weights[1], (std::vector<double>{0.5, 0.5}));
    } else {
      EXPECT_EQ(vectors.size(), 3u);
    }
  }
}

}  // namespace
}  // namespace dsf
