#include "dsf/distributional/quantile_loss.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dsf/core/rng.h"

namespace dsf {
namespace {

TEST(QuantileHuber, IsZeroWhenTargetEqualsPrediction) {
  EXPECT_EQ(QuantileHuber(0.0, 0.3, 1.0), 0.0);
  EXPECT_EQ(QuantileHuber(0.0, 0.3, 0.0), 0.0);
  const std::vector<double> p = {1.5};
  const std::vector<double> tau_hat = {0.5};
  const std::vector<double> mass = {1.0};
  EXPECT_EQ(QuantileHuberLoss(p, tau_hat, p, mass, 1.0), 0.0);
}

TEST(QuantileHuber, WeighsEachSideOfTheQuantile) {
  // τ = 0.25: overshoot (δ < 0) weighs 0.75, undershoot weighs 0.25
  EXPECT_DOUBLE_EQ(QuantileHuber(-2.0, 0.25, 0.0), 1.5);
  EXPECT_DOUBLE_EQ(QuantileHuber(2.0, 0.25, 0.0), 0.5);
  // κ = 1: quadratic inside, linear outside: 0.25·½·0.5², 0.25·(2 − ½)
  EXPECT_DOUBLE_EQ(QuantileHuber(0.5, 0.25, 1.0), 0.25 * 0.125);
  EXPECT_DOUBLE_EQ(QuantileHuber(2.0, 0.25, 1.0), 0.25 * 1.5);
  EXPECT_DOUBLE_EQ(QuantileHuberDerivative(0.5, 0.25, 1.0), 0.125);
  EXPECT_DOUBLE_EQ(QuantileHuberDerivative(-2.0, 0.25, 1.0), -0.75);
  EXPECT_DOUBLE_EQ(QuantileHuberDerivative(-2.0, 0.25, 0.0), -0.75);
}

// Two predictions p = (0, 2) at τ̂ = (¼, ¾), two targets t = (1, 3) of mass
// ½ each; δ^{jk} = t_j − p_k.
//
// κ = 1:
//   k=0 (τ̂=¼): δ=1 → ¼·½·1² = 0.125;  δ=3 → ¼·1·(3 − ½) = 0.625
//   k=1 (τ̂=¾): δ=−1 → ¼·½ = 0.125;    δ=1 → ¾·½ = 0.375
//   J = ½(0.125 + 0.625 + 0.125 + 0.375) = 0.625
//   ∂J/∂p_0 = −½(¼·1 + ¼·1) = −0.25;  ∂J/∂p_1 = −½(−¼ + ¾) = −0.25
// κ = 0:
//   k=0: ¼·1 = 0.25, ¼·3 = 0.75;  k=1: ¼·1 = 0.25, ¾·1 = 0.75
//   J = ½ · 2 = 1;  ∂J/∂p = (−½(¼ + ¼), −½(−¼ + ¾)) = (−0.25, −0.25)
struct TwoByTwo {
  std::vector<double> pred = {0.0, 2.0};
  std::vector<double> tau_hat = {0.25, 0.75};
  std::vector<double> target = {1.0, 3.0};
  std::vector<double> mass = {0.5, 0.5};
};

TEST(QuantileHuberLoss, MatchesHandComputedTwoByTwoForKappaOne) {
  const TwoByTwo c;
  std::vector<double> grad(2);
  EXPECT_DOUBLE_EQ(
      QuantileHuberLoss(c.pred, c.tau_hat, c.target, c.mass, 1.0, grad), 0.625);
  EXPECT_DOUBLE_EQ(grad[0], -0.25);
  EXPECT_DOUBLE_EQ(grad[1], -0.25);
}

TEST(QuantileHuberLoss, MatchesHandComputedTwoByTwoForKappaZero) {
  const TwoByTwo c;
  std::vector<double> grad(2);
  EXPECT_DOUBLE_EQ(
      QuantileHuberLoss(c.pred, c.tau_hat, c.target, c.mass, 0.0, grad), 1.0);
  EXPECT_DOUBLE_EQ(grad[0], -0.25);
  EXPECT_DOUBLE_EQ(grad[1], -0.25);
}

TEST(QuantileHuberLoss, GradientDescentRaisesPredictionsBelowAllTargets) {
  const std::vector<double> pred = {-5.0, -4.0, -3.0};
  const std::vector<double> tau_hat = {1.0 / 6, 0.5, 5.0 / 6};
  const std::vector<double> target = {0.0, 1.0};
  const std::vector<double> mass = {0.5, 0.5};
  for (double kappa : {0.0, 1.0}) {
    std::vector<double> grad(3);
    QuantileHuberLoss(pred, tau_hat, target, mass, kappa, grad);
    for (double g : grad) EXPECT_LT(g, 0.0) << "kappa " << kappa;
  }
}

// Random predictions [N] and targets [M]; far from kinks with probability 1.
struct RandomCase {
  std::vector<double> pred, tau_hat, target, mass;
};

RandomCase MakeRandomCase(int n, int m, int d, uint64_t seed) {
  Rng rng(seed);
  RandomCase c;
  for (int k = 0; k < n * d; ++k) c.pred.push_back(rng.Normal(0.0, 2.0));
  for (int k = 0; k < n; ++k) c.tau_hat.push_back((2.0 * k + 1) / (2.0 * n));
  for (int j = 0; j < m * d; ++j) c.target.push_back(rng.Normal(0.5, 2.0));
  for (int j = 0; j < m; ++j) c.mass.push_back(1.0 / m);
  return c;
}

TEST(QuantileHuberLoss, GradientMatchesFiniteDifferences) {
  const double h = 1e-6;
  for (double kappa : {0.0, 0.5, 1.0}) {
    RandomCase c = MakeRandomCase(5, 7, 1, 3);
    std::vector<double> grad(5);
    QuantileHuberLoss(c.pred, c.tau_hat, c.target, c.mass, kappa, grad);
    for (int k = 0; k < 5; ++k) {
      const double p = c.pred[k];
      c.pred[k] = p + h;
      const double up =
          QuantileHuberLoss(c.pred, c.tau_hat, c.target, c.mass, kappa);
      c.pred[k] = p - h;
      const double down =
          QuantileHuberLoss(c.pred, c.tau_hat, c.target, c.mass, kappa);
      c.pred[k] = p;
      EXPECT_NEAR(grad[k], (up - down) / (2 * h), 1e-6)
          << "kappa " << kappa << " k " << k;
    }
  }
}

// Column i of a row-major [rows, d] array.
std::vector<double> Column(const std::vector<double>& x, int d, int i) {
  std::vector<double> out;
  for (size_t r = i; r < x.size(); r += d) out.push_back(x[r]);
  return out;
}

TEST(MarginalQuantileLoss, IsTheSumOfPerFeatureLosses) {
  constexpr int kD = 3;
  const RandomCase c = MakeRandomCase(4, 6, kD, 5);
  std::vector<double> grad(4 * kD);
  const double loss =
      MarginalQuantileLoss(c.pred, c.tau_hat, c.target, c.mass, kD, 1.0, grad);
  double sum = 0.0;
  for (int i = 0; i < kD; ++i) {
    std::vector<double> grad_i(4);
    sum += QuantileHuberLoss(Column(c.pred, kD, i), c.tau_hat,
                             Column(c.target, kD, i), c.mass, 1.0, grad_i);
    EXPECT_EQ(Column(grad, kD, i), grad_i) << "feature " << i;
  }
  EXPECT_NEAR(loss, sum, 1e-12);
}

TEST(ProjectedQuantileLoss, IsTheLossOfScalarizedQuantiles) {
  constexpr int kD = 3;
  const RandomCase c = MakeRandomCase(4, 6, kD, 7);
  const std::vector<double> w = {0.2, 0.3, 0.5};
  // z = q·w   [N], [M]
  std::vector<double> z_pred(4, 0.0), z_target(6, 0.0);
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < kD; ++i) z_pred[k] += c.pred[k * kD + i] * w[i];
  for (int j = 0; j < 6; ++j)
    for (int i = 0; i < kD; ++i) z_target[j] += c.target[j * kD + i] * w[i];

  std::vector<double> grad(4 * kD), grad_z(4);
  const double loss =
      ProjectedQuantileLoss(c.pred, c.tau_hat, c.target, c.mass, w, 1.0, grad);
  const double scalar =
      QuantileHuberLoss(z_pred, c.tau_hat, z_target, c.mass, 1.0, grad_z);
  EXPECT_NEAR(loss, scalar, 1e-12);
  for (int k = 0; k < 4; ++k) {
    for (int i = 0; i < kD; ++i) {
      EXPECT_NEAR(grad[k * kD + i], w[i] * grad_z[k], 1e-15);
    }
  }
}

TEST(ProjectedQuantileLoss, WorksWithoutGradient) {
  const RandomCase c = MakeRandomCase(3, 3, 2, 9);
  const std::vector<double> w = {1.0, 0.0};
  EXPECT_NEAR(
      ProjectedQuantileLoss(c.pred, c.tau_hat, c.target, c.mass, w, 0.0),
      MarginalQuantileLoss(Column(c.pred, 2, 0), c.tau_hat,
                           Column(c.target, 2, 0), c.mass, 1, 0.0),
      1e-12);
}

TEST(MarginalPinballGradientSortedTargets, EqualsTheGeneralGradient) {
  // random sorted targets with ties (values on a coarse grid, so some
  // predictions coincide with targets and take the δ = 0 branch)
  Rng rng(21);
  const int n = 7, m = 9, d = 3;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> pred(n * d), target(m * d), mass(m, 1.0 / m);
    for (double& x : pred) x = std::round(rng.Uniform(-2, 2) * 4) / 4;
    for (int i = 0; i < d; ++i) {
      std::vector<double> column(m);
      for (double& x : column) x = std::round(rng.Uniform(-2, 2) * 4) / 4;
      std::sort(column.begin(), column.end());
      for (int j = 0; j < m; ++j) target[j * d + i] = column[j];
    }
    std::vector<double> tau_hat(n);
    for (int k = 0; k < n; ++k) tau_hat[k] = (2 * k + 1) / (2.0 * n);
    std::vector<double> expected(n * d), fast(n * d), scratch(m);
    MarginalQuantileLoss(pred, tau_hat, target, mass, d, 0.0, expected);
    MarginalPinballGradientSortedTargets(pred, tau_hat, target, d, scratch,
                                         fast);
    for (int k = 0; k < n * d; ++k) EXPECT_NEAR(fast[k], expected[k], 1e-12);
  }
}

TEST(MarginalPinballGradientSortedTargets, IsFMinusTauForDistinctValues) {
  // one feature, targets {0, 1, 2, 3}: p = 1.5 has half the targets below,
  // so at τ̂ = 0.25 the gradient is (1 − 0.25)·0.5 − 0.25·0.5 = 0.25
  const std::vector<double> target = {0, 1, 2, 3};
  const std::vector<double> pred = {1.5};
  const std::vector<double> tau_hat = {0.25};
  std::vector<double> grad(1), scratch(4);
  MarginalPinballGradientSortedTargets(pred, tau_hat, target, 1, scratch,
                                       grad);
  EXPECT_DOUBLE_EQ(grad[0], 0.25);
}

}  // namespace
}  // namespace dsf
