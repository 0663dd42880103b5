#include "dsf/experiments/outer_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "dsf/agents/learners.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"

namespace dsf {
namespace {

TEST(Summarize, GivesMeanMedianPercentilesAndMax) {
  // order statistics 1..5: p10 at position 0.4 -> 1.4, p90 at 3.6 -> 4.6
  const SampleSummary s = Summarize({5.0, 1.0, 4.0, 2.0, 3.0});
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.p10, 1.4);
  EXPECT_DOUBLE_EQ(s.p90, 4.6);
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_DOUBLE_EQ(Summarize({2.0, 4.0}).median, 3.0);
}

TEST(FeatureBox, DeepSeaTreasureSpansTreasureAndTimeOverOneMinusGamma) {
  // φ0 in [0, 23.7], φ1 = −1: [0, 23.7/0.01] x [−1/0.01, 0]
  const FeatureBox box = FeatureBoxFromModel(*MakeDeepSeaTreasureModel(), 0.99);
  ASSERT_EQ(box.lo.size(), 2u);
  EXPECT_NEAR(box.lo[0], 0.0, 1e-9);
  EXPECT_NEAR(box.hi[0], 2370.0, 1e-9);
  EXPECT_NEAR(box.lo[1], -100.0, 1e-9);
  EXPECT_NEAR(box.hi[1], 0.0, 1e-9);
}

TEST(FeatureRangeEnv, RecordsTheRangeOfPhiItStepped) {
  auto dst = MakeDeepSeaTreasure();
  FeatureRangeEnv env(*dst);
  EXPECT_FALSE(env.seen());
  Rng rng(0);
  TimeStep ts;
  env.Reset(rng, &ts);
  env.Step(kDstRight, &ts);  // (0, 1), water: φ = (0, −1)
  env.Step(kDstDown, &ts);   // (1, 1), water: φ = (0, −1)
  env.Step(kDstDown, &ts);   // (2, 1), treasure 8.2: φ = (8.2, −1)
  ASSERT_TRUE(ts.terminated);
  ASSERT_TRUE(env.seen());
  EXPECT_EQ(env.phi_min(), (std::vector<double>{0.0, -1.0}));
  EXPECT_EQ(env.phi_max(), (std::vector<double>{8.2, -1.0}));
  const FeatureBox box =
      FeatureBoxFromRange(env.phi_min(), env.phi_max(), 0.99);
  EXPECT_NEAR(box.hi[0], 820.0, 1e-9);
  EXPECT_NEAR(box.lo[1], -100.0, 1e-9);
  EXPECT_EQ(box.hi[1], 0.0);
}

TEST(PredictedValueVector, IsTheExactPolicysSfAtTheStart) {
  // the exact learner for w = (0, 1) (time only) takes the nearest
  // treasure, one step down: ψ*(s0, down) = (0.7, −1)
  auto env = MakeDeepSeaTreasure();
  auto risk = MakeRiskOperator("neutral");
  ASSERT_TRUE(risk.ok());
  LearnerConfig config;
  config.kind = "exact";
  auto learner = MakeLearner(config, env->Spec(), env->Model(), **risk);
  ASSERT_TRUE(learner.ok()) << learner.status().message();
  const std::vector<double> w = {0.0, 1.0};
  (*learner)->BeginTask(w);
  const auto policy = (*learner)->FinishTask();
  Rng rng(0);
  const std::vector<double> v =
      PredictedValueVector(*env, *policy, w, **risk, 3, rng);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_NEAR(v[0], 0.7, 1e-9);
  EXPECT_NEAR(v[1], -1.0, 1e-9);
}

// The exact learner's policy for w on Deep Sea Treasure.
std::unique_ptr<Policy> ExactDstPolicy(const Environment& env,
                                       const RiskOperator& risk,
                                       std::span<const double> w) {
  LearnerConfig config;
  config.kind = "exact";
  auto learner = MakeLearner(config, env.Spec(), env.Model(), risk);
  EXPECT_TRUE(learner.ok()) << learner.status().message();
  (*learner)->BeginTask(w);
  return (*learner)->FinishTask();
}

TEST(MonteCarloValueVector, BestOfOwnTakesTheNewPolicyWhenTheLibraryDivertsIt) {
  // w = (0, 1), time only. The new policy is exact: one step down to the
  // 0.7 treasure, (0.7, −1). The library member's ψ is 0 everywhere, so at
  // w its ψᵀw = 0 beats the new policy's −1 at every state, its actions
  // tie and GPI takes the lowest, up, which at the start stays put: 100
  // steps of φ = (0, −1) to the limit, (0, −(1 − 0.99^100)/0.01) =
  // (0, −63.3968).
  auto env = MakeDeepSeaTreasure();
  auto risk = MakeRiskOperator("neutral");
  ASSERT_TRUE(risk.ok());
  const std::vector<double> w = {0.0, 1.0};
  const auto policy = ExactDstPolicy(*env, **risk, w);
  const EnvSpec& spec = env->Spec();
  const TabularSfPolicy zero(spec.num_states, spec.num_actions,
                             spec.feature_dim, {1.0, 0.0}, 0.0);
  const Policy* library[] = {&zero};
  const double loop = -(1.0 - std::pow(0.99, 100)) / 0.01;

  const MonteCarloValue gpi = MonteCarloValueVector(
      *env, library, *policy, w, **risk, 2, /*best_of_own=*/false, Rng(0));
  EXPECT_FALSE(gpi.own);
  ASSERT_EQ(gpi.vector.size(), 2u);
  EXPECT_NEAR(gpi.vector[0], 0.0, 1e-12);
  EXPECT_NEAR(gpi.vector[1], loop, 1e-9);

  const MonteCarloValue best = MonteCarloValueVector(
      *env, library, *policy, w, **risk, 2, /*best_of_own=*/true, Rng(0));
  EXPECT_TRUE(best.own);
  ASSERT_EQ(best.vector.size(), 2u);
  EXPECT_NEAR(best.vector[0], 0.7, 1e-12);
  EXPECT_NEAR(best.vector[1], -1.0, 1e-12);
}

TEST(MonteCarloValueVector, BestOfOwnKeepsTheGpiEpisodesWhenTheyAreBetter) {
  // The roles swapped: the new policy's ψ is −200 everywhere, so alone it
  // ties every action and stays at the start, (0, −63.3968); the exact
  // member for w = (0, 1) beats its −200 everywhere, so (D)GPI follows the
  // member to the 0.7 treasure, (0.7, −1), and that is kept.
  auto env = MakeDeepSeaTreasure();
  auto risk = MakeRiskOperator("neutral");
  ASSERT_TRUE(risk.ok());
  const std::vector<double> w = {0.0, 1.0};
  const auto member = ExactDstPolicy(*env, **risk, w);
  const EnvSpec& spec = env->Spec();
  const TabularSfPolicy low(spec.num_states, spec.num_actions,
                            spec.feature_dim, w, -200.0);
  const Policy* library[] = {member.get()};
  const MonteCarloValue best = MonteCarloValueVector(
      *env, library, low, w, **risk, 1, /*best_of_own=*/true, Rng(0));
  EXPECT_FALSE(best.own);
  ASSERT_EQ(best.vector.size(), 2u);
  EXPECT_NEAR(best.vector[0], 0.7, 1e-12);
  EXPECT_NEAR(best.vector[1], -1.0, 1e-12);
}

TEST(TestTasks, AreSeededDrawsOnTheSimplex) {
  const auto a = TestTasks(3, 60, 0);
  ASSERT_EQ(a.size(), 60u);
  for (const auto& w : a) {
    EXPECT_NEAR(std::accumulate(w.begin(), w.end(), 0.0), 1.0, 1e-12);
    for (double x : w) EXPECT_GE(x, 0.0);
  }
  EXPECT_EQ(TestTasks(3, 60, 0), a);
  EXPECT_NE(TestTasks(3, 60, 1), a);
}

TEST(StreamRng, IsAPureFunctionOfSeedStreamAndIndex) {
  Rng a = StreamRng(7, Stream::kTrain, 3), b = StreamRng(7, Stream::kTrain, 3);
  EXPECT_EQ(a.NextU64(), b.NextU64());
  Rng c = StreamRng(7, Stream::kTrain, 4), d = StreamRng(7, Stream::kValue, 3);
  Rng e = StreamRng(7, Stream::kTrain, 3);
  const uint64_t x = e.NextU64();
  EXPECT_NE(c.NextU64(), x);
  EXPECT_NE(d.NextU64(), x);
}

}  // namespace
}  // namespace dsf
