#include "dsf/risk/bin_weight_cache.h"

#include <gtest/gtest.h>

#include <vector>

#include "dsf/core/rng.h"

namespace dsf {
namespace {

std::vector<double> Edges(int n) {
  std::vector<double> tau;
  for (int k = 0; k <= n; ++k) tau.push_back(static_cast<double>(k) / n);
  return tau;
}

std::vector<double> Midpoints(int n) {
  std::vector<double> tau_hat;
  for (int k = 0; k < n; ++k) tau_hat.push_back((2.0 * k + 1) / (2.0 * n));
  return tau_hat;
}

TEST(BinWeightCache, HoldsTheOperatorsBinWeights) {
  const auto op = MakeRiskOperator("cvar(0.5)");
  ASSERT_TRUE(op.ok());
  const BinWeightCache cache(**op, Edges(4), Midpoints(4));
  EXPECT_EQ(cache.size(), 4);
  const std::vector<double> c(cache.weights().begin(), cache.weights().end());
  EXPECT_EQ(c, (std::vector<double>{0.5, 0.5, 0.0, 0.0}));
}

TEST(BinWeightCache, HoldsBinMassesForMeanVariance) {
  const auto op = MakeRiskOperator("mean_variance(0.1)");
  ASSERT_TRUE(op.ok());
  const std::vector<double> tau = {0.0, 0.1, 0.5, 1.0};
  const BinWeightCache cache(**op, tau, std::vector<double>{0.05, 0.3, 0.75});
  EXPECT_NEAR(cache.weights()[0], 0.1, 1e-15);
  EXPECT_NEAR(cache.weights()[1], 0.4, 1e-15);
  EXPECT_NEAR(cache.weights()[2], 0.5, 1e-15);
}

TEST(BinWeightCache, AgreesWithTheFreeFunctions) {
  constexpr int kN = 32;
  constexpr int kD = 3;
  const std::vector<double> tau = Edges(kN);
  const std::vector<double> tau_hat = Midpoints(kN);
  Rng rng(11);
  std::vector<double> q;
  for (int i = 0; i < kN * kD; ++i) q.push_back(rng.Normal(1.0, 3.0));
  SortQuantiles(q, kD);
  const std::vector<double> z(q.begin(), q.begin() + kN);  // any sorted [N]
  std::vector<double> z_sorted = z;
  std::sort(z_sorted.begin(), z_sorted.end());
  const std::vector<double> w = {0.2, 0.5, 0.3};

  for (const std::string& name : RiskOperatorNames()) {
    const auto op = MakeRiskOperator(name);
    ASSERT_TRUE(op.ok());
    const BinWeightCache cache(**op, tau, tau_hat);
    EXPECT_NEAR(cache.Evaluate(z_sorted),
                (*op)->Evaluate(z_sorted, tau, tau_hat), 1e-12)
        << name;
    EXPECT_NEAR(cache.RiskValue(q, w), RiskValue(**op, q, w, tau, tau_hat),
                1e-12)
        << name;
    std::vector<double> rho(kD);
    cache.RiskAdjustedVector(q, kD, rho);
    const std::vector<double> expected =
        RiskAdjustedVector(**op, q, kD, tau, tau_hat);
    for (int i = 0; i < kD; ++i) EXPECT_NEAR(rho[i], expected[i], 1e-12);
  }
}

}  // namespace
}  // namespace dsf
