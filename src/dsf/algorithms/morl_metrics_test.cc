// The MORL metrics (docs/design.md §8) on hand-made fronts with their values
// worked out in the comments, and the hypervolume against a brute-force
// inclusion–exclusion on random fronts and on Deep Sea Treasure's front.
#include "dsf/algorithms/morl_metrics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/core/rng.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"

namespace dsf {
namespace {

using Vectors = std::vector<std::vector<double>>;

double Hv(const Vectors& points, const std::vector<double>& ref) {
  const auto hv = Hypervolume(points, ref);
  EXPECT_TRUE(hv.ok()) << hv.status().message();
  return hv.ok() ? *hv : -1.0;
}

// Brute force: the union of the boxes [ref, p] by inclusion–exclusion over
// every non-empty subset S, (−1)^(|S|+1) · vol(∩_S [ref, p]), where the
// intersection is the box up to the coordinate-wise minimum. 2^n terms.
double InclusionExclusion(const Vectors& points,
                          const std::vector<double>& ref) {
  const size_t n = points.size(), d = ref.size();
  double total = 0;
  for (uint64_t mask = 1; mask < (uint64_t{1} << n); ++mask) {
    std::vector<double> low(d, std::numeric_limits<double>::infinity());
    int count = 0;
    for (size_t j = 0; j < n; ++j) {
      if (!(mask >> j & 1)) continue;
      ++count;
      for (size_t i = 0; i < d; ++i) low[i] = std::min(low[i], points[j][i]);
    }
    double volume = 1;
    for (size_t i = 0; i < d; ++i) volume *= std::max(0.0, low[i] - ref[i]);
    total += (count % 2 == 1 ? 1.0 : -1.0) * volume;
  }
  return total;
}

TEST(Hypervolume, TwoDimensionalStaircase) {
  // [0,1]x[0,3] ∪ [0,2]x[0,2] ∪ [0,3]x[0,1]: 3 + 4 + 3 − 2 − 1 − 2 + 1 = 6
  const Vectors front = {{1, 3}, {2, 2}, {3, 1}};
  EXPECT_DOUBLE_EQ(Hv(front, {0, 0}), 6.0);
  // from ref (1, 1): only (2,2) spans a box, 1 x 1 (the others are not
  // strictly above it in one objective)
  EXPECT_DOUBLE_EQ(Hv(front, {1, 1}), 1.0);
  // from ref (−1, −2): 2x5 ∪ 3x4 ∪ 4x3 = 10 + 12 + 12 − 8 − 6 − 9 + 6 = 17
  EXPECT_DOUBLE_EQ(Hv(front, {-1, -2}), 17.0);
}

TEST(Hypervolume, ThreeDimensionalAndDominatedPointsAddNothing) {
  // three boxes of volume 2 meeting pairwise and all three in the unit
  // cube: 6 − 3 + 1 = 4
  Vectors front = {{2, 1, 1}, {1, 2, 1}, {1, 1, 2}};
  EXPECT_DOUBLE_EQ(Hv(front, {0, 0, 0}), 4.0);
  // a dominated point, a duplicate and a point below the reference
  front.push_back({1, 1, 1});
  front.push_back({2, 1, 1});
  front.push_back({5, 5, -1});
  EXPECT_DOUBLE_EQ(Hv(front, {0, 0, 0}), 4.0);
  // one point: the box volume 2·3·4 = 24
  EXPECT_DOUBLE_EQ(Hv({{1, 2, 3}}, {-1, -1, -1}), 24.0);
  // nothing above the reference: 0
  EXPECT_DOUBLE_EQ(Hv({{1, 2, 3}}, {1, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(Hv({}, {0, 0, 0}), 0.0);
}

TEST(Hypervolume, EqualsInclusionExclusionOnRandomFronts) {
  Rng rng(7);
  for (int d = 2; d <= 6; ++d) {
    for (int trial = 0; trial < 20; ++trial) {
      const int n = 1 + rng.UniformInt(10);
      Vectors points(n, std::vector<double>(d));
      for (auto& p : points) {
        for (double& x : p) x = rng.Uniform(-1.0, 3.0);
      }
      const std::vector<double> ref(d, -0.5);
      const double brute = InclusionExclusion(points, ref);
      EXPECT_NEAR(Hv(points, ref), brute, 1e-9 * std::max(1.0, brute))
          << "d " << d << " n " << n << " trial " << trial;
    }
  }
}

TEST(Hypervolume, DeepSeaTreasureFrontEqualsInclusionExclusion) {
  // the ten points at γ = 0.99 from the lower corner of the OLS box,
  // (min φ / (1 − γ)) = (0, −100) (docs/design.md §7): by the staircase
  // sum over the points sorted by treasure, Σ_i T_i·γ^(n_i−1) ·
  // (y_i − y_{i+1}) with y the time components and y_11 = −100
  Vectors front;
  for (const auto& p : DeepSeaTreasureFront(0.99)) front.push_back({p[0], p[1]});
  const std::vector<double> ref = {0.0, -100.0};
  EXPECT_NEAR(Hv(front, ref), InclusionExclusion(front, ref), 1e-9);
  // sorted by time component descending (nearest treasure first):
  double staircase = 0;
  for (size_t i = 0; i < front.size(); ++i) {
    const double below = i + 1 < front.size() ? front[i + 1][1] : ref[1];
    double best_x = 0;
    for (size_t j = 0; j <= i; ++j) best_x = std::max(best_x, front[j][0]);
    staircase += best_x * (front[i][1] - below);
  }
  EXPECT_NEAR(Hv(front, ref), staircase, 1e-9);
}

TEST(Hypervolume, RefusesBadInputAndTooLargeFronts) {
  EXPECT_FALSE(Hypervolume(Vectors{{1.0, 2.0}}, std::vector<double>{}).ok());
  EXPECT_FALSE(Hypervolume(Vectors{{1.0, 2.0, 3.0}}, std::vector<double>{0, 0}).ok());
  EXPECT_FALSE(
      Hypervolume(Vectors{{1.0, NAN}}, std::vector<double>{0, 0}).ok());
  EXPECT_FALSE(
      Hypervolume(Vectors{{1.0, 1.0}}, std::vector<double>{0, INFINITY}).ok());
  // 200 points in 6 objectives: 200^5 = 3.2e11 steps > kMaxHypervolumeWork
  Rng rng(1);
  Vectors many(200, std::vector<double>(6));
  for (auto& p : many) {
    for (double& x : p) x = rng.Uniform(1.0, 2.0);
  }
  const auto refused = Hypervolume(many, std::vector<double>(6, 0.0));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("200 points in 6 objectives"),
            std::string::npos)
      << refused.status().message();
}

TEST(Sparsity, MorlBaselinesDefinition) {
  // per objective the sorted values 1, 2, 3: squared gaps 1 + 1; two
  // objectives: 4; over n − 1 = 2: 2
  EXPECT_DOUBLE_EQ(Sparsity(Vectors{{1, 3}, {2, 2}, {3, 1}}), 2.0);
  // (0,0), (3,4): 9 + 16 = 25 over 1
  EXPECT_DOUBLE_EQ(Sparsity(Vectors{{0, 0}, {3, 4}}), 25.0);
  // fewer than two points: 0
  EXPECT_DOUBLE_EQ(Sparsity(Vectors{{1, 2}}), 0.0);
  EXPECT_DOUBLE_EQ(Sparsity(Vectors{}), 0.0);
}

TEST(ExpectedUtility, MeanOverWeightsOfTheBestUtility) {
  // w = (1,0): 3; (0.5,0.5): 2; (0,1): 3; mean 8/3
  EXPECT_DOUBLE_EQ(ExpectedUtility(Vectors{{1, 3}, {3, 1}},
                                   Vectors{{1, 0}, {0.5, 0.5}, {0, 1}}),
                   8.0 / 3.0);
}

TEST(Igd, MeanDistanceFromTheReferenceToTheNearestPoint) {
  const Vectors reference = {{1, 3}, {2, 2}, {3, 1}};
  // the same set: 0
  EXPECT_DOUBLE_EQ(Igd(reference, reference), 0.0);
  // (2,2) is √2 from both others: (0 + √2 + 0) / 3
  EXPECT_DOUBLE_EQ(Igd(Vectors{{1, 3}, {3, 1}}, reference), std::sqrt(2.0) / 3.0);
  // extra points never increase it
  EXPECT_DOUBLE_EQ(Igd(Vectors{{1, 3}, {3, 1}, {2, 2}, {0, 0}}, reference), 0.0);
}

TEST(MaxUtilityLoss, AtTheCornerWeightsIsTheMaximumOverTheSimplex) {
  const Vectors points = {{1, 3}, {3, 1}};
  const Vectors reference = {{1, 3}, {2.5, 2.5}, {3, 1}};
  // corner weights of the points: (0,1), (0.5,0.5), (1,0); at (0.5,0.5)
  // the reference has 2.5, the points 2: a loss of 0.5; 0 at the corners
  auto corners = CornerWeights(points, 2);
  ASSERT_TRUE(corners.ok()) << corners.status().message();
  EXPECT_EQ(corners->size(), 3u);
  EXPECT_NEAR(MaxUtilityLoss(points, reference, *corners), 0.5, 1e-12);
  // a grid of 1001 weights on the simplex finds no larger loss
  Vectors grid;
  for (int k = 0; k <= 1000; ++k) grid.push_back({k / 1000.0, 1 - k / 1000.0});
  EXPECT_NEAR(MaxUtilityLoss(points, reference, grid), 0.5, 1e-12);
  // the front itself loses nothing
  EXPECT_DOUBLE_EQ(MaxUtilityLoss(reference, reference, grid), 0.0);
  // one point (1,3) against the reference: at w = (1,0), 3 − 1 = 2
  EXPECT_DOUBLE_EQ(MaxUtilityLoss(Vectors{{1, 3}}, reference, Vectors{{1, 0}, {0, 1}}), 2.0);
}

}  // namespace
}  // namespace dsf
