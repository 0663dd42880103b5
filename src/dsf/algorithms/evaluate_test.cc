#include "dsf/algorithms/evaluate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"

namespace dsf {
namespace {

const RiskOperator& Neutral() {
  static const auto op = std::move(MakeRiskOperator("neutral").value());
  return *op;
}

TaskEvaluation EvaluateExact(std::span<const double> w, int episodes) {
  auto env = MakeDeepSeaTreasure();
  LearnerConfig config;
  config.kind = "exact";
  auto learner =
      std::move(MakeLearner(config, env->Spec(), env->Model(), Neutral()).value());
  learner->BeginTask(w);
  const std::vector<const Policy*> policies = {&learner->Current()};
  Rng rng(2);
  return EvaluateTask(*env, policies, w, Neutral(), episodes, rng);
}

TEST(EvaluateTask, ExactPolicyOnDeepSeaTreasureHasZeroBias) {
  // w = (1, 0): the farthest treasure 23.7 in 19 steps (docs/design.md §4.1).
  const std::vector<double> w = {1.0, 0.0};
  const TaskEvaluation eval = EvaluateExact(w, 3);
  EXPECT_EQ(eval.episodes, 3);
  EXPECT_NEAR(eval.predicted, 23.7 * std::pow(0.99, 18), 1e-9);
  EXPECT_NEAR(eval.scalar_return, eval.predicted, 1e-9);
  EXPECT_NEAR(eval.bias, 0.0, 1e-9);
  EXPECT_NEAR(eval.undiscounted_return[0], 23.7, 1e-9);
  EXPECT_NEAR(eval.undiscounted_return[1], -19.0, 1e-9);
  // Discounted step cost: −Σ_{t<19} 0.99^t = −(1 − 0.99^19)/0.01.
  EXPECT_NEAR(eval.discounted_return[1], -(1 - std::pow(0.99, 19)) / 0.01,
              1e-9);
}

TEST(EvaluateTask, BiasIsZeroForEveryTaskOfTheDeterministicMap) {
  for (double w0 : {0.0, 0.1, 0.3, 0.5, 0.7, 0.9}) {
    const std::vector<double> w = {w0, 1.0 - w0};
    const TaskEvaluation eval = EvaluateExact(w, 1);
    EXPECT_NEAR(eval.bias, 0.0, 1e-9) << "w0 = " << w0;
  }
}

TEST(EvaluateTask, NearestTreasureTaskEndsAfterOneStep) {
  const std::vector<double> w = {0.0, 1.0};
  const TaskEvaluation eval = EvaluateExact(w, 2);
  EXPECT_NEAR(eval.predicted, -1.0, 1e-9);
  EXPECT_NEAR(eval.undiscounted_return[0], 0.7, 1e-9);
  EXPECT_NEAR(eval.undiscounted_return[1], -1.0, 1e-9);
  EXPECT_NEAR(eval.bias, 0.0, 1e-9);
}

}  // namespace
}  // namespace dsf
