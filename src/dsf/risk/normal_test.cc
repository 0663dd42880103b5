#include "dsf/risk/normal.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace dsf {
namespace {

TEST(NormalQuantile, MatchesReferenceValues) {
  // reference values: CPython's statistics.NormalDist().inv_cdf
  EXPECT_EQ(NormalQuantile(0.5), 0.0);
  EXPECT_NEAR(NormalQuantile(0.975), 1.9599639845400536, 1e-15);
  EXPECT_NEAR(NormalQuantile(0.25), -0.6744897501960817, 1e-15);
  EXPECT_NEAR(NormalQuantile(0.9), 1.2815515655446008, 1e-15);
  EXPECT_NEAR(NormalQuantile(0.001), -3.090232306167813, 1e-14);
  EXPECT_NEAR(NormalQuantile(1e-10), -6.361340902404056, 1e-14);
  EXPECT_NEAR(NormalQuantile(1e-300), -37.0470962993612, 1e-12);
}

TEST(NormalQuantile, IsInfiniteAtTheEnds) {
  EXPECT_EQ(NormalQuantile(0.0), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(NormalQuantile(1.0), std::numeric_limits<double>::infinity());
}

TEST(NormalQuantile, IsAntisymmetric) {
  // powers of two and their complements are exact doubles
  for (double p : {0x1p-30, 0x1p-7, 0.25, 0.375, 0.4921875}) {
    EXPECT_NEAR(NormalQuantile(p), -NormalQuantile(1.0 - p), 1e-12) << p;
  }
}

TEST(NormalQuantile, InvertsTheCdfInEveryRegion) {
  // central, intermediate and far-tail branches of AS241
  for (double p :
       {1e-15, 1e-12, 1e-6, 0.01, 0.07, 0.3, 0.5, 0.6, 0.93, 0.999}) {
    const double x = NormalQuantile(p);
    EXPECT_NEAR(NormalCdf(x) / p, 1.0, 1e-13) << p;
  }
}

TEST(NormalCdf, MatchesReferenceValues) {
  EXPECT_EQ(NormalCdf(0.0), 0.5);
  // Φ(−3) = 1.349898031630094526651...e-3 (tables; erf-based codes lose
  // the last digits here)
  EXPECT_NEAR(NormalCdf(-3.0) / 1.3498980316300945e-3, 1.0, 4e-15);
  EXPECT_NEAR(NormalCdf(1.5), 0.9331927987311419, 1e-15);
  EXPECT_EQ(NormalCdf(-std::numeric_limits<double>::infinity()), 0.0);
  EXPECT_EQ(NormalCdf(std::numeric_limits<double>::infinity()), 1.0);
}

TEST(NormalPdf, IsTheGaussianDensity) {
  EXPECT_NEAR(NormalPdf(0.0), 0.3989422804014327, 1e-16);
  EXPECT_NEAR(NormalPdf(1.0), 0.24197072451914337, 1e-16);
  EXPECT_EQ(NormalPdf(2.0), NormalPdf(-2.0));
}

}  // namespace
}  // namespace dsf
