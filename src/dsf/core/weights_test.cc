#include "dsf/core/weights.h"

#include <gtest/gtest.h>

namespace dsf {
namespace {

TEST(SampleDirichlet1, LiesOnTheSimplexAndHasUniformMean) {
  Rng rng(3);
  const int d = 4;
  std::vector<double> mean(d, 0.0);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto w = SampleDirichlet1(d, rng);
    EXPECT_TRUE(ValidateWeights(w, d).ok());
    for (int j = 0; j < d; ++j) mean[j] += w[j] / n;
  }
  // Dirichlet(1) has mean 1/d per coordinate; std of the mean ≈ 0.19/√n.
  for (double m : mean) EXPECT_NEAR(m, 0.25, 0.01);
}

TEST(SampleDirichlet1, IsDeterministicUnderASeed) {
  Rng a(11), b(11);
  EXPECT_EQ(SampleDirichlet1(3, a), SampleDirichlet1(3, b));
}

TEST(SimplexCorners, AreTheUnitVectors) {
  const auto c = SimplexCorners(3);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0], (std::vector<double>{1, 0, 0}));
  EXPECT_EQ(c[2], (std::vector<double>{0, 0, 1}));
}

TEST(ValidateWeights, AcceptsSimplexPoints) {
  EXPECT_TRUE(ValidateWeights(std::vector<double>{0.2, 0.3, 0.5}, 3).ok());
  EXPECT_TRUE(ValidateWeights(std::vector<double>{1.0, 0.0}, 2).ok());
}

TEST(ValidateWeights, RejectsWrongDimensionNegativeAndOffSimplex) {
  const Status dim = ValidateWeights(std::vector<double>{0.5, 0.5}, 3);
  EXPECT_EQ(dim.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(dim.message().find("3 features"), std::string::npos);
  const Status neg = ValidateWeights(std::vector<double>{1.2, -0.2}, 2);
  EXPECT_NE(neg.message().find("negative"), std::string::npos);
  const Status sum = ValidateWeights(std::vector<double>{0.5, 0.4}, 2);
  EXPECT_NE(sum.message().find("sum to"), std::string::npos);
  EXPECT_TRUE(ValidateWeights(std::vector<double>{0.5, 0.5 + 5e-7}, 2).ok());
  EXPECT_FALSE(ValidateWeights(std::vector<double>{0.5, 0.5 + 5e-6}, 2).ok());
}

TEST(ParseWeights, ReadsCommaSeparatedNumbers) {
  const auto w = ParseWeights("0.2, 0.3,0.5");
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(*w, (std::vector<double>{0.2, 0.3, 0.5}));
  EXPECT_FALSE(ParseWeights("0.2,x").ok());
  EXPECT_FALSE(ParseWeights("0.2,,0.8").ok());
}

TEST(Dot, MultipliesAndSums) {
  EXPECT_DOUBLE_EQ(Dot(std::vector<double>{1, 2}, std::vector<double>{3, 4}),
                   11.0);
}

}  // namespace
}  // namespace dsf
