#include "dsf/algorithms/corner_weights.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/core/weights.h"

namespace dsf {
namespace {

using Vectors = std::vector<std::vector<double>>;

Vectors Corners(const Vectors& values, int d) {
  auto corners = CornerWeights(values, d);
  EXPECT_TRUE(corners.ok()) << corners.status().message();
  return corners.ok() ? corners.value() : Vectors{};
}

void ExpectSameWeights(const Vectors& actual, const Vectors& expected,
                       double tol) {
  ASSERT_EQ(actual.size(), expected.size());
  for (size_t k = 0; k < actual.size(); ++k) {
    ASSERT_EQ(actual[k].size(), expected[k].size());
    for (size_t i = 0; i < actual[k].size(); ++i) {
      EXPECT_NEAR(actual[k][i], expected[k][i], tol)
          << "corner " << k << ", entry " << i;
    }
  }
}

// Solves A x = b in place by Gaussian elimination with partial pivoting;
// false when A is singular.
bool Solve(Vectors a, std::vector<double> b, std::vector<double>& x) {
  const int n = static_cast<int>(b.size());
  for (int col = 0; col < n; ++col) {
    int pivot = col;
    for (int r = col + 1; r < n; ++r) {
      if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
    }
    if (std::abs(a[pivot][col]) < 1e-10) return false;
    std::swap(a[col], a[pivot]);
    std::swap(b[col], b[pivot]);
    for (int r = col + 1; r < n; ++r) {
      const double f = a[r][col] / a[col][col];
      for (int c = col; c < n; ++c) a[r][c] -= f * a[col][c];
      b[r] -= f * b[col];
    }
  }
  x.assign(n, 0.0);
  for (int r = n - 1; r >= 0; --r) {
    double s = b[r];
    for (int c = r + 1; c < n; ++c) s -= a[r][c] * x[c];
    x[r] = s / a[r][r];
  }
  return true;
}

// Rank of the rows by Gaussian elimination with tolerance.
int Rank(Vectors rows) {
  int rank = 0;
  const int cols = rows.empty() ? 0 : static_cast<int>(rows[0].size());
  for (int col = 0; col < cols && rank < static_cast<int>(rows.size()); ++col) {
    int pivot = rank;
    for (int r = rank; r < static_cast<int>(rows.size()); ++r) {
      if (std::abs(rows[r][col]) > std::abs(rows[pivot][col])) pivot = r;
    }
    if (std::abs(rows[pivot][col]) < 1e-9) continue;
    std::swap(rows[rank], rows[pivot]);
    for (int r = rank + 1; r < static_cast<int>(rows.size()); ++r) {
      const double f = rows[r][col] / rows[rank][col];
      for (int c = col; c < cols; ++c) rows[r][c] -= f * rows[rank][c];
    }
    ++rank;
  }
  return rank;
}

// Oracle for Definition 4: every choice of d constraints among
// {v_jᵀw = c} ∪ {w_i = 0}, with Σw = 1, solved as a (d+1)-system in (w, c);
// the feasible solutions are P's vertices. Sorted, merged within 1e-7.
Vectors BruteForceCorners(const Vectors& values, int d) {
  const int n = static_cast<int>(values.size());
  const int m = n + d;
  Vectors found;
  std::vector<int> pick(d);
  for (int i = 0; i < d; ++i) pick[i] = i;
  while (true) {
    Vectors a;
    std::vector<double> b;
    for (int k : pick) {
      std::vector<double> row(d + 1, 0.0);
      if (k < n) {
        for (int i = 0; i < d; ++i) row[i] = values[k][i];
        row[d] = -1.0;
      } else {
        row[k - n] = 1.0;
      }
      a.push_back(row);
      b.push_back(0.0);
    }
    std::vector<double> sum_row(d + 1, 1.0);
    sum_row[d] = 0.0;
    a.push_back(sum_row);
    b.push_back(1.0);
    std::vector<double> x;
    if (Solve(a, b, x)) {
      std::vector<double> w(x.begin(), x.begin() + d);
      const bool in_simplex =
          std::all_of(w.begin(), w.end(), [](double v) { return v >= -1e-9; });
      if (in_simplex && x[d] >= SmpValue(values, w) - 1e-9) found.push_back(w);
    }
    // next combination of d out of m
    int i = d - 1;
    while (i >= 0 && pick[i] == m - d + i) --i;
    if (i < 0) break;
    ++pick[i];
    for (int j = i + 1; j < d; ++j) pick[j] = pick[j - 1] + 1;
  }
  for (auto& w : found) {
    for (double& v : w) v = std::max(v, 0.0);
  }
  std::sort(found.begin(), found.end());
  Vectors merged;
  for (const auto& w : found) {
    const bool seen = std::any_of(merged.begin(), merged.end(), [&](auto& u) {
      for (int i = 0; i < d; ++i) {
        if (std::abs(u[i] - w[i]) > 1e-7) return false;
      }
      return true;
    });
    if (!seen) merged.push_back(w);
  }
  return merged;
}

Vectors RandomVectors(int n, int d, Rng& rng) {
  Vectors values(n, std::vector<double>(d));
  for (auto& v : values) {
    for (double& x : v) x = rng.Uniform();
  }
  return values;
}

// A corner is a vertex of P: the tight constraints (v_jᵀw = c at c = SMP
// value, w_i = 0) together with Σw = 1 have full rank d + 1 in (w, c).
void ExpectVertex(const Vectors& values, const std::vector<double>& w) {
  const int d = static_cast<int>(w.size());
  const double c = SmpValue(values, w);
  Vectors tight;
  for (const auto& v : values) {
    if (std::abs(Dot(v, w) - c) < 1e-9) {
      std::vector<double> row(v);
      row.push_back(-1.0);
      tight.push_back(row);
    }
  }
  for (int i = 0; i < d; ++i) {
    if (w[i] < 1e-12) {
      std::vector<double> row(d + 1, 0.0);
      row[i] = 1.0;
      tight.push_back(row);
    }
  }
  std::vector<double> sum_row(d + 1, 1.0);
  sum_row[d] = 0.0;
  tight.push_back(sum_row);
  EXPECT_EQ(Rank(tight), d + 1) << "w = " << FormatWeights(w);
}

TEST(CornerWeights,
     UnitVectorsInThreeDimensionsGiveCornersMidpointsAndCentroid) {
  // SMP = max_i w_i: it changes slope at the simplex corners (value 1), the
  // edge midpoints (two w_i tie at 1/2) and the centroid (all tie at 1/3).
  const Vectors values = SimplexCorners(3);
  const double h = 0.5, t = 1.0 / 3.0;
  const Vectors expected = {{0, 0, 1}, {0, h, h}, {0, 1, 0}, {t, t, t},
                            {h, 0, h}, {h, h, 0}, {1, 0, 0}};
  ExpectSameWeights(Corners(values, 3), expected, 1e-12);
}

TEST(CornerWeights,
     DeepSeaTreasureFrontGivesTheIntersectionsOfConsecutivePoints) {
  // the ten discounted Pareto points (T γ^(n−1), −(1 − γ^n)/(1 − γ)), γ = 0.99
  const double gamma = 0.99;
  const double front[10][2] = {{0.7, 1},   {8.2, 3},  {11.5, 5},  {14.0, 7},
                               {15.1, 8},  {16.1, 9}, {19.6, 13}, {20.3, 14},
                               {22.4, 17}, {23.7, 19}};
  Vectors values;
  for (const auto& [treasure, steps] : front) {
    values.push_back({treasure * std::pow(gamma, steps - 1),
                      -(1 - std::pow(gamma, steps)) / (1 - gamma)});
  }
  // by hand in 2-D: a and b tie at w = (x, 1 − x) with
  // x = (b_2 − a_2) / ((a_1 − a_2) − (b_1 − b_2)); on a convex front these
  // increase (0.2117, 0.3908, ..., 0.7040), so all ten points are on the SMP
  Vectors expected = {{0.0, 1.0}};
  for (int k = 0; k + 1 < 10; ++k) {
    const auto& a = values[k];
    const auto& b = values[k + 1];
    const double x = (b[1] - a[1]) / ((a[0] - a[1]) - (b[0] - b[1]));
    ASSERT_GT(x, expected.back()[0]);
    expected.push_back({x, 1.0 - x});
  }
  expected.push_back({1.0, 0.0});
  ASSERT_EQ(expected.size(), 11u);

  const Vectors corners = Corners(values, 2);
  ExpectSameWeights(corners, expected, 1e-9);
  // at interior corner k the points k−1 and k tie at the SMP value
  for (int k = 1; k + 1 < static_cast<int>(corners.size()); ++k) {
    const double smp = SmpValue(values, corners[k]);
    EXPECT_NEAR(Dot(values[k - 1], corners[k]), smp, 1e-9);
    EXPECT_NEAR(Dot(values[k], corners[k]), smp, 1e-9);
  }
  // the ends: nearest treasure at w = (0, 1) (−1), farthest at (1, 0)
  EXPECT_NEAR(SmpValue(values, corners.front()), -1.0, 1e-12);
  EXPECT_NEAR(SmpValue(values, corners.back()), 23.7 * std::pow(gamma, 18),
              1e-12);
}

TEST(CornerWeights, NoVectorsGiveTheSimplexCorners) {
  ExpectSameWeights(Corners({}, 4), SimplexCorners(4), 0.0);
}

TEST(CornerWeights, OneVectorInTwoDimensionsGivesTheTwoEnds) {
  // SMP is linear: no slope change inside, vertices only at (0,1) and (1,0)
  ExpectSameWeights(Corners({{3.0, -2.0}}, 2), {{0, 1}, {1, 0}}, 0.0);
}

TEST(CornerWeights, EqualAndDuplicateVectorsActAsOne) {
  const Vectors once = {{1.0, 2.0, 3.0}};
  const Vectors thrice = {{1.0, 2.0, 3.0}, {1.0, 2.0, 3.0}, {1.0, 2.0, 3.0}};
  ExpectSameWeights(Corners(thrice, 3), Corners(once, 3), 0.0);
  ExpectSameWeights(Corners(thrice, 3), {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}}, 0.0);
}

TEST(CornerWeights, DominatedVectorChangesNothing) {
  // (−1,−1,−1) is below the SMP everywhere; (½,½,0) touches it only at the
  // edge midpoint (½,½,0), which already is a corner
  Vectors values = SimplexCorners(3);
  const Vectors base = Corners(values, 3);
  values.push_back({-1.0, -1.0, -1.0});
  values.push_back({0.5, 0.5, 0.0});
  ExpectSameWeights(Corners(values, 3), base, 0.0);
}

TEST(CornerWeights, MatchesBruteForceVertexEnumerationInFourToSixDimensions) {
  Rng rng(7);
  for (int d = 4; d <= 6; ++d) {
    const Vectors values = RandomVectors(8, d, rng);
    const Vectors corners = Corners(values, d);
    ExpectSameWeights(corners, BruteForceCorners(values, d), 1e-7);
    for (const auto& w : corners) ExpectVertex(values, w);
  }
}

TEST(CornerWeights, ThirtyVectorsInSixDimensionsAreAllVertices) {
  Rng rng(11);
  const Vectors values = RandomVectors(30, 6, rng);
  const Vectors corners = Corners(values, 6);
  ASSERT_GE(corners.size(), 6u);
  for (const auto& w : corners) {
    EXPECT_TRUE(ValidateWeights(w, 6).ok());
    ExpectVertex(values, w);
  }
  EXPECT_TRUE(std::is_sorted(corners.begin(), corners.end()));
  // the SMP is convex, so its maximum over the simplex is at a corner: no
  // sampled weight exceeds the largest corner value
  double top = -std::numeric_limits<double>::infinity();
  for (const auto& w : corners) top = std::max(top, SmpValue(values, w));
  for (int s = 0; s < 200; ++s) {
    EXPECT_LE(SmpValue(values, SampleDirichlet1(6, rng)), top + 1e-12);
  }
}

TEST(CornerWeights, RejectsWrongDimensionsAndNonFiniteEntries) {
  EXPECT_EQ(CornerWeights(Vectors{{1.0, 2.0}}, 3).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CornerWeights(Vectors{{1.0, std::nan("")}}, 2).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CornerWeights(Vectors{{1.0}}, 1).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(SmpValue, IsTheBestDotProduct) {
  // at w = (0.25, 0.75): (4,0) → 1, (0,2) → 1.5, (1,1) → 1
  const Vectors values = {{4, 0}, {0, 2}, {1, 1}};
  const std::vector<double> w = {0.25, 0.75};
  EXPECT_DOUBLE_EQ(SmpValue(values, w), 1.5);
}

TEST(OptimisticValue, TwoVisitedCornersBoundTheMidpointByOne) {
  // max ½v_1 + ½v_2 s.t. v_1 ≤ 1, v_2 ≤ 1, v ∈ [−10, 10]²: v = (1, 1), 1
  const Vectors weights = {{1, 0}, {0, 1}};
  const std::vector<double> values = {1, 1}, lo = {-10, -10}, hi = {10, 10};
  const std::vector<double> w = {0.5, 0.5};
  auto bound = OptimisticValue(w, weights, values, lo, hi);
  ASSERT_TRUE(bound.ok()) << bound.status().message();
  EXPECT_NEAR(bound.value(), 1.0, 1e-12);
}

TEST(OptimisticValue, OneVisitedWeightLeavesTheBoxToBind) {
  // max 0.8v_1 + 0.2v_2 s.t. ½v_1 + ½v_2 ≤ 1, v ∈ [−10, 10]²: v_1 = 10 forces
  // v_2 = −8, so 8 − 1.6 = 6.4
  const Vectors weights = {{0.5, 0.5}};
  const std::vector<double> values = {1}, lo = {-10, -10}, hi = {10, 10};
  const std::vector<double> w = {0.8, 0.2};
  auto bound = OptimisticValue(w, weights, values, lo, hi);
  ASSERT_TRUE(bound.ok()) << bound.status().message();
  EXPECT_NEAR(bound.value(), 6.4, 1e-9);
}

TEST(OptimisticValue, NoVisitedWeightsGiveTheBoxMaximum) {
  // wᵀhi = 0.3·2 + 0.7·5 = 4.1
  const std::vector<double> w = {0.3, 0.7}, lo = {0, 0}, hi = {2, 5};
  auto bound = OptimisticValue(w, {}, {}, lo, hi);
  ASSERT_TRUE(bound.ok()) << bound.status().message();
  EXPECT_NEAR(bound.value(), 4.1, 1e-12);
}

TEST(OptimisticValue, InconsistentValuesAreAnInfeasibleError) {
  // v_1 ≤ −20 contradicts v_1 ≥ −10
  const Vectors weights = {{1, 0}};
  const std::vector<double> values = {-20}, lo = {-10, -10}, hi = {10, 10};
  const std::vector<double> w = {0.5, 0.5};
  auto bound = OptimisticValue(w, weights, values, lo, hi);
  ASSERT_FALSE(bound.ok());
  EXPECT_NE(bound.status().message().find("infeasible"), std::string::npos)
      << bound.status().message();
}

TEST(OptimisticValue, AnOpenBoxIsAnUnboundedError) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> w = {0.5, 0.5}, lo = {-inf, -inf}, hi = {inf, inf};
  auto bound = OptimisticValue(w, {}, {}, lo, hi);
  ASSERT_FALSE(bound.ok());
  EXPECT_NE(bound.status().message().find("unbounded"), std::string::npos)
      << bound.status().message();
}

TEST(OptimisticValue, RejectsMismatchedShapesAndAnInvertedBox) {
  const std::vector<double> w = {0.5, 0.5};
  const std::vector<double> lo = {0, 0}, hi = {1, 1}, bad_hi = {1, -1};
  const std::vector<double> one = {1};
  EXPECT_EQ(OptimisticValue(w, Vectors{{1, 0}}, {}, lo, hi).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(OptimisticValue(w, Vectors{{1, 0, 0}}, one, lo, hi).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(OptimisticValue(w, {}, {}, lo, bad_hi).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(WorstCaseWeight, UnitVectorsInTwoDimensionsTieAtTheMidpoint) {
  // max(w_1, w_2) is smallest at (½, ½), value ½
  auto worst = WorstCaseWeight(Vectors{{1, 0}, {0, 1}}, 2);
  ASSERT_TRUE(worst.ok()) << worst.status().message();
  ExpectSameWeights(Vectors{worst->w}, {{0.5, 0.5}}, 1e-12);
  EXPECT_NEAR(worst->value, 0.5, 1e-12);
}

TEST(WorstCaseWeight, UnequalVectorsTieWhereTheirValuesMeet) {
  // max(2w_1, w_2) with w_2 = 1 − w_1: 2w_1 = 1 − w_1 at w_1 = 1/3, value 2/3
  auto worst = WorstCaseWeight(Vectors{{2, 0}, {0, 1}}, 2);
  ASSERT_TRUE(worst.ok()) << worst.status().message();
  ExpectSameWeights(Vectors{worst->w}, {{1.0 / 3, 2.0 / 3}}, 1e-12);
  EXPECT_NEAR(worst->value, 2.0 / 3, 1e-12);
}

TEST(WorstCaseWeight, UnitVectorsInThreeDimensionsGiveTheCentroid) {
  auto worst = WorstCaseWeight(SimplexCorners(3), 3);
  ASSERT_TRUE(worst.ok()) << worst.status().message();
  const double t = 1.0 / 3;
  ExpectSameWeights(Vectors{worst->w}, {{t, t, t}}, 1e-12);
  EXPECT_NEAR(worst->value, t, 1e-12);
}

TEST(WorstCaseWeight, IsNoWorseThanAnySampledWeight) {
  // the LP optimum is a global minimum of the SMP over the simplex
  Rng rng(3);
  const Vectors values = RandomVectors(10, 4, rng);
  auto worst = WorstCaseWeight(values, 4);
  ASSERT_TRUE(worst.ok()) << worst.status().message();
  EXPECT_TRUE(ValidateWeights(worst->w, 4).ok());
  EXPECT_NEAR(worst->value, SmpValue(values, worst->w), 1e-12);
  for (int s = 0; s < 200; ++s) {
    EXPECT_GE(SmpValue(values, SampleDirichlet1(4, rng)), worst->value - 1e-9);
  }
}

TEST(WorstCaseWeight, RejectsNoVectorsAndWrongDimensions) {
  EXPECT_EQ(WorstCaseWeight({}, 2).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(WorstCaseWeight(Vectors{{1, 2, 3}}, 2).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace dsf
