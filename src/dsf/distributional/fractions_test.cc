#include "dsf/distributional/fractions.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace dsf {
namespace {

TEST(FixedFractions, AreEqualBinsWithMidpoints) {
  const Fractions f = FixedFractions(4);
  EXPECT_EQ(f.size(), 4);
  EXPECT_EQ(f.tau, (std::vector<double>{0.0, 0.25, 0.5, 0.75, 1.0}));
  EXPECT_EQ(f.tau_hat, (std::vector<double>{0.125, 0.375, 0.625, 0.875}));
  EXPECT_EQ(f.Mass(2), 0.25);
}

TEST(SampledFractions, AreSortedInsideTheOpenUnitInterval) {
  Rng rng(1);
  const Fractions f = SampledFractions(64, rng);
  ASSERT_EQ(f.size(), 64);
  EXPECT_TRUE(std::is_sorted(f.tau_hat.begin(), f.tau_hat.end()));
  for (double t : f.tau_hat) {
    EXPECT_GT(t, 0.0);
    EXPECT_LT(t, 1.0);
  }
  // each draw stands for mass 1/N
  EXPECT_EQ(f.tau, FixedFractions(64).tau);
}

TEST(SampledFractions, AreDeterministicUnderASeed) {
  Rng a(42), b(42), c(43);
  const Fractions fa = SampledFractions(16, a);
  EXPECT_EQ(fa.tau_hat, SampledFractions(16, b).tau_hat);
  EXPECT_NE(fa.tau_hat, SampledFractions(16, c).tau_hat);
  // fresh draws each call
  EXPECT_NE(fa.tau_hat, SampledFractions(16, a).tau_hat);
}

TEST(FractionsFromEdges, PutsPointsAtBinMidpoints) {
  const std::vector<double> tau = {0.0, 0.1, 0.1, 0.6, 1.0};
  const Fractions f = FractionsFromEdges(tau);
  EXPECT_EQ(f.tau, tau);
  ASSERT_EQ(f.size(), 4);
  EXPECT_DOUBLE_EQ(f.tau_hat[0], 0.05);
  EXPECT_DOUBLE_EQ(f.tau_hat[1], 0.1);  // a zero-width bin is allowed
  EXPECT_DOUBLE_EQ(f.tau_hat[2], 0.35);
  EXPECT_DOUBLE_EQ(f.tau_hat[3], 0.8);
  EXPECT_EQ(f.Mass(1), 0.0);
}

TEST(FractionsFromEdges, SnapsFloatRoundingAtTheEnds) {
  const std::vector<double> tau = {1e-8, 0.5, 1.0 - 3e-7};
  const Fractions f = FractionsFromEdges(tau);
  EXPECT_EQ(f.tau.front(), 0.0);
  EXPECT_EQ(f.tau.back(), 1.0);
  EXPECT_DOUBLE_EQ(f.tau_hat[1], 0.75);
}

void ExpectBadEdges(const std::vector<double>& tau, std::string_view fragment) {
  const Status s = ValidateFractionEdges(tau);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find(fragment), std::string::npos) << s.message();
}

TEST(ValidateFractionEdges, RejectsBadEdges) {
  EXPECT_TRUE(ValidateFractionEdges(std::vector<double>{0.0, 1.0}).ok());
  ExpectBadEdges({0.0}, "at least 2");
  ExpectBadEdges({0.1, 0.5, 1.0}, "from 0 to 1");
  ExpectBadEdges({0.0, 0.5, 0.9}, "from 0 to 1");
  ExpectBadEdges({0.0, 0.6, 0.4, 1.0}, "non-decreasing");
  ExpectBadEdges({0.0, std::numeric_limits<double>::quiet_NaN(), 1.0},
                 "not finite");
}

TEST(FractionsFromEdgesDeathTest, AbortsOnBadEdges) {
  const std::vector<double> tau = {0.0, 0.7, 0.3, 1.0};
  EXPECT_DEATH(FractionsFromEdges(tau), "non-decreasing");
}

TEST(ParseFractionKind, ReadsTheConfigNames) {
  for (FractionKind kind : {FractionKind::kFixed, FractionKind::kSampled,
                            FractionKind::kProposed}) {
    const auto parsed = ParseFractionKind(FractionKindName(kind));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, kind);
  }
  EXPECT_EQ(FractionKindName(FractionKind::kSampled), "sampled");
}

TEST(ParseFractionKind, UnknownNameListsTheKinds) {
  const auto parsed = ParseFractionKind("iqn");
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(parsed.status().message().find("'iqn'"), std::string::npos);
  for (const char* name : {"fixed", "sampled", "proposed"}) {
    EXPECT_NE(parsed.status().message().find(name), std::string::npos);
  }
}

}  // namespace
}  // namespace dsf
