#include "dsf/agents/exact_learner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// max_a ψ(s, a)ᵀw of a policy at observation obs.
double GreedyValue(const Policy& policy, const Observation& obs,
                   std::span<const double> w) {
  const int A = policy.NumActions(), D = policy.FeatureDim();
  std::vector<double> psi(static_cast<size_t>(A) * D);
  policy.Psi(obs, psi);
  double best = -INFINITY;
  for (int a = 0; a < A; ++a) {
    double q = 0.0;
    for (int i = 0; i < D; ++i) q += psi[a * D + i] * w[i];
    best = std::max(best, q);
  }
  return best;
}

std::unique_ptr<Learner> MakeExact(const Environment& env) {
  LearnerConfig config;
  config.kind = "exact";
  static const auto neutral = std::move(MakeRiskOperator("neutral").value());
  return std::move(
      MakeLearner(config, env.Spec(), env.Model(), *neutral).value());
}

TEST(ExactLearner, DeepSeaTreasureTreasureOnlyTaskReachesTheFarthestTreasure) {
  auto env = MakeDeepSeaTreasure();
  auto learner = MakeExact(*env);
  EXPECT_FALSE(learner->LearnsFromExperience());
  // w = (1, 0): no step cost; the farthest treasure 23.7 needs 19 steps
  // (docs/design.md §4.1 front), paid on arrival: 23.7·γ^18 with γ = 0.99.
  const std::vector<double> w = {1.0, 0.0};
  learner->BeginTask(w);
  Observation start;
  start.state = DeepSeaTreasureState(0, 0);
  EXPECT_NEAR(GreedyValue(learner->Current(), start, w),
              23.7 * std::pow(0.99, 18), 1e-9);
}

TEST(ExactLearner, DeepSeaTreasureStepCostTaskTakesTheNearestTreasure) {
  auto env = MakeDeepSeaTreasure();
  auto learner = MakeExact(*env);
  // w = (0, 1): only the −1 per step counts; the nearest treasure (1, 0) is
  // one step down: value −1.
  const std::vector<double> w = {0.0, 1.0};
  learner->BeginTask(w);
  Observation start;
  start.state = DeepSeaTreasureState(0, 0);
  EXPECT_NEAR(GreedyValue(learner->Current(), start, w), -1.0, 1e-9);
  std::unique_ptr<Policy> policy = learner->FinishTask();
  std::vector<double> psi(8);
  policy->Psi(start, psi);
  // Action down (1) arrives on 0.7 at once: ψ(s0, down) = (0.7, −1).
  EXPECT_NEAR(psi[kDstDown * 2 + 0], 0.7, 1e-9);
  EXPECT_NEAR(psi[kDstDown * 2 + 1], -1.0, 1e-9);
}

class FourRoomExact : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = FourRoomWorld::Build();
    env_ = MakeFourRoom("four_room", world_).release();
  }
  static void TearDownTestSuite() {
    delete env_;
    world_.reset();
  }
  static Observation At(int row, int col, uint32_t collected) {
    Observation obs;
    obs.state = world_->StateIndex(row, col, collected);
    EXPECT_GE(obs.state, 0);
    return obs;
  }
  static std::shared_ptr<const FourRoomWorld> world_;
  static Environment* env_;
};
std::shared_ptr<const FourRoomWorld> FourRoomExact::world_;
Environment* FourRoomExact::env_ = nullptr;

TEST_F(FourRoomExact, WithEveryShapeCollectedTheValueIsTheDiscountedGoal) {
  auto learner = MakeExact(*env_);
  const std::vector<double> w = {0.2, 0.3, 0.5};
  learner->BeginTask(w);
  // All 12 shapes collected: only G pays, wᵀ(1,1,1) = 1. From the start
  // (12, 0) the path up 3 to (9, 0), right 9 along the open row 9 to (9, 9),
  // up 9 through the gap (6, 9) to (0, 9), right 3 to G (0, 12) is 24 moves,
  // the Manhattan distance, so it is shortest: value γ^23, γ = 0.95.
  EXPECT_NEAR(GreedyValue(learner->Current(), At(12, 0, 0xFFF), w),
              std::pow(0.95, 23), 1e-9);
  // Next to G at (0, 11): one move right, value 1.
  EXPECT_NEAR(GreedyValue(learner->Current(), At(0, 11, 0xFFF), w), 1.0, 1e-9);
}

TEST_F(FourRoomExact, TakesTheLastShapeBeforeTheGoalWhenItPays) {
  auto learner = MakeExact(*env_);
  const std::vector<double> w = {1.0, 0.0, 0.0};
  learner->BeginTask(w);
  // Only the type-1 shape at (2, 6) is left, standing at (2, 7): moving left
  // collects it now (reward 1 at t = 0), then (2, 6) → (2, 12) → (0, 12) is
  // 8 moves, the Manhattan distance: 1 + γ^8. Skipping it reaches G in 7
  // moves for γ^6 < 1 + γ^8; no reward can come earlier, so 1 + γ^8 is
  // optimal.
  const uint32_t collected = 0xFFFu & ~(1u << FourRoomShapeAt(2, 6));
  EXPECT_NEAR(GreedyValue(learner->Current(), At(2, 7, collected), w),
              1.0 + std::pow(0.95, 8), 1e-9);
}

TEST(ExactLearner, CurrentPolicyIsTheSolvedOptimalPolicy) {
  auto env = MakeDeepSeaTreasure();
  const EnvSpec& spec = env->Spec();
  ExactConfig config;
  ExactLearner learner(config, spec, *env->Model());
  const std::vector<double> w = {0.5, 0.5};
  learner.BeginTask(w);
  const OptimalSolution expected = SolveOptimal(*env->Model(), w, spec.gamma);
  const auto table = learner.current_policy().psi_table();
  ASSERT_EQ(table.size(), expected.psi.size());
  for (size_t k = 0; k < table.size(); ++k) EXPECT_EQ(table[k], expected.psi[k]);
  EXPECT_EQ(learner.solution().policy, expected.policy);
}

}  // namespace
}  // namespace dsf
