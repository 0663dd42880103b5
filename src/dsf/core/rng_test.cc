#include "dsf/core/rng.h"

#include <gtest/gtest.h>

#include <vector>

namespace dsf {
namespace {

TEST(Rng, SameSeedSameStream) {
  Rng a(5), b(5);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.NextU64(), b.NextU64());
}

TEST(Rng, SaveAndLoadStateResumesTheStream) {
  Rng a(9);
  a.NextU64();
  const std::string state = a.SaveState();
  const uint64_t next = a.NextU64();
  Rng b(0);
  ASSERT_TRUE(b.LoadState(state));
  EXPECT_EQ(b.NextU64(), next);
  EXPECT_FALSE(b.LoadState("not a state"));
}

TEST(Rng, CategoricalFollowsTheWeights) {
  Rng rng(1);
  const std::vector<double> w = {0.0, 1.0, 3.0};
  std::vector<int> counts(3, 0);
  const int n = 40000;
  for (int i = 0; i < n; ++i) ++counts[rng.Categorical(w)];
  EXPECT_EQ(counts[0], 0);
  // expected 0.25 and 0.75; binomial std ≈ 0.0022
  EXPECT_NEAR(counts[1] / double(n), 0.25, 0.01);
  EXPECT_NEAR(counts[2] / double(n), 0.75, 0.01);
}

TEST(Rng, UniformIntStaysInRange) {
  Rng rng(2);
  for (int i = 0; i < 1000; ++i) {
    const int k = rng.UniformInt(7);
    EXPECT_GE(k, 0);
    EXPECT_LT(k, 7);
  }
}

}  // namespace
}  // namespace dsf
