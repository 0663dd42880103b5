#include "dsf/distributional/distance.h"

#include <gtest/gtest.h>

#include <vector>

namespace dsf {
namespace {

// Point masses ½ at 0 and ½ at 1.
const std::vector<double> kZ = {0.0, 1.0};
const std::vector<double> kTau = {0.0, 0.5, 1.0};

TEST(Wasserstein1ToSamples, IsZeroForTheSameDistribution) {
  EXPECT_EQ(Wasserstein1ToSamples(kZ, kTau, std::vector<double>{1, 0, 0, 1}),
            0.0);
}

TEST(Wasserstein1ToSamples, MatchesClosedCases) {
  // samples 0, 1, 1, 1: the quantile functions differ (by 1) on [¼, ½)
  EXPECT_DOUBLE_EQ(
      Wasserstein1ToSamples(kZ, kTau, std::vector<double>{1, 1, 0, 1}), 0.25);
  // every sample at ½: |0 − ½| on [0, ½), |1 − ½| on [½, 1)
  EXPECT_DOUBLE_EQ(
      Wasserstein1ToSamples(kZ, kTau, std::vector<double>{0.5, 0.5}), 0.5);
  // one sample at 3: ½·3 + ½·2
  EXPECT_DOUBLE_EQ(Wasserstein1ToSamples(kZ, kTau, std::vector<double>{3.0}),
                   2.5);
}

TEST(Wasserstein1, ShiftByCGivesC) {
  const std::vector<double> z = {-1.0, 0.2, 0.4, 3.0};
  const std::vector<double> tau = {0.0, 0.1, 0.5, 0.7, 1.0};
  std::vector<double> shifted = z;
  for (double& x : shifted) x += 0.75;
  EXPECT_DOUBLE_EQ(Wasserstein1(z, tau, shifted, tau), 0.75);
  EXPECT_DOUBLE_EQ(
      Wasserstein1ToSamples(z, tau, z),
      Wasserstein1(z, tau, z, std::vector<double>{0.0, 0.25, 0.5, 0.75, 1.0}));
}

TEST(Wasserstein1, IntegratesOverMergedEdges) {
  // (0, 1) at edges 0, ½, 1 against (0, ½, 1) at edges 0, ⅓, ⅔, 1: they
  // differ by ½ on [⅓, ½) and on [½, ⅔), so W1 = 2 · ½ · ⅙ = ⅙
  const std::vector<double> z2 = {0.0, 0.5, 1.0};
  const std::vector<double> tau2 = {0.0, 1.0 / 3, 2.0 / 3, 1.0};
  EXPECT_NEAR(Wasserstein1(kZ, kTau, z2, tau2), 1.0 / 6, 1e-15);
  EXPECT_NEAR(Wasserstein1(z2, tau2, kZ, kTau), 1.0 / 6, 1e-15);
}

TEST(Wasserstein1, IgnoresZeroWidthBins) {
  const std::vector<double> z = {0.0, 0.5, 1.0};
  const std::vector<double> tau = {0.0, 0.5, 0.5, 1.0};
  EXPECT_EQ(Wasserstein1(z, tau, kZ, kTau), 0.0);
}

}  // namespace
}  // namespace dsf
