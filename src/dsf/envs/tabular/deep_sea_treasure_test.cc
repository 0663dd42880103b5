#include "dsf/envs/tabular/deep_sea_treasure.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dsf/envs/tabular/oracles.h"

namespace dsf {
namespace {

constexpr double kGamma = kDeepSeaTreasureGamma;

// The discounted front point of treasure t reached in n = row + col steps
// (DeepSeaTreasureFront, the function under test).
std::vector<double> FrontPoint(const DeepSeaTreasureCell& t) {
  const auto front = DeepSeaTreasureFront(kGamma);
  for (size_t i = 0; i < kDeepSeaTreasures.size(); ++i) {
    if (&kDeepSeaTreasures[i] == &t) return {front[i][0], front[i][1]};
  }
  ADD_FAILURE() << "not a treasure of kDeepSeaTreasures";
  return {};
}

// Right along row 0 to the treasure's column, then down to it.
TabularPolicy PathTo(const DeepSeaTreasureCell& t) {
  std::vector<int> actions;
  for (int r = 0; r < kDeepSeaTreasureSize; ++r) {
    for (int c = 0; c < kDeepSeaTreasureSize; ++c) {
      if (DeepSeaTreasureState(r, c) < 0) continue;
      if (c < t.col) {
        actions.push_back(r > 0 ? kDstUp : kDstRight);
      } else {
        actions.push_back(c == t.col ? kDstDown : kDstLeft);
      }
    }
  }
  return TabularPolicy::Deterministic(actions, 4);
}

TEST(DeepSeaTreasure, MapHasSeventyTwoPassableCellsAndStartsAtZero) {
  // 2+3+4+5+5+5+8+8+10+11 cells above and on the staircase in columns 0..9
  // plus the 11 of the open-water column 10
  const auto model = MakeDeepSeaTreasureModel();
  EXPECT_EQ(model->num_states, 72);
  EXPECT_EQ(DeepSeaTreasureState(0, 0), 0);
  EXPECT_DOUBLE_EQ(model->initial[0], 1.0);
  EXPECT_EQ(DeepSeaTreasureState(2, 0), -1);   // below the 0.7 treasure
  EXPECT_EQ(DeepSeaTreasureState(5, 5), -1);   // below the 16.1 treasure
  EXPECT_GE(DeepSeaTreasureState(10, 9), 0);   // the 23.7 treasure
  EXPECT_GE(DeepSeaTreasureState(10, 10), 0);  // open water to the bottom
  EXPECT_EQ(DeepSeaTreasureState(-1, 0), -1);
}

TEST(DeepSeaTreasure, MovesPayMinusOneAndTreasuresPayOnArrival) {
  auto env = MakeDeepSeaTreasure();
  Rng rng(1);
  TimeStep ts;
  env->Reset(rng, &ts);
  EXPECT_EQ(ts.obs.x, (std::vector<float>{0.0f, 0.0f}));
  // right: open water, −1
  env->Step(kDstRight, &ts);
  EXPECT_EQ(ts.obs.x, (std::vector<float>{0.0f, 1.0f}));
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, -1.0}));
  EXPECT_FALSE(ts.terminated);
  // left, then down onto the 0.7 treasure at (1, 0): arrival pays both
  env->Step(kDstLeft, &ts);
  env->Step(kDstDown, &ts);
  EXPECT_EQ(ts.obs.x, (std::vector<float>{1.0f, 0.0f}));
  EXPECT_EQ(ts.phi, (std::vector<double>{0.7, -1.0}));
  EXPECT_TRUE(ts.terminated);
  EXPECT_FALSE(ts.truncated);
}

TEST(DeepSeaTreasure, ObservesScaledCoordinatesOrTheOneHotCell) {
  Rng rng(1);
  TimeStep ts;
  auto scaled = MakeDeepSeaTreasure("dst", {.scale = 0.1});
  EXPECT_EQ(scaled->Spec().obs_dim, 2);
  scaled->Reset(rng, &ts);
  scaled->Step(kDstRight, &ts);
  EXPECT_EQ(ts.obs.x, (std::vector<float>{0.0f, 0.1f}));

  auto one_hot = MakeDeepSeaTreasure("dst", {.one_hot = true});
  ASSERT_EQ(one_hot->Spec().obs_dim, 72);
  one_hot->Reset(rng, &ts);
  std::vector<float> want(72, 0.0f);
  want[0] = 1.0f;  // the start is state 0
  EXPECT_EQ(ts.obs.x, want);
  one_hot->Step(kDstRight, &ts);
  want[0] = 0.0f;
  want[DeepSeaTreasureState(0, 1)] = 1.0f;
  EXPECT_EQ(ts.obs.x, want);
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, -1.0}));  // dynamics unchanged
}

TEST(DeepSeaTreasure, SeaFloorAndEdgesStayPut) {
  const auto model = MakeDeepSeaTreasureModel();
  // (5, 6) is water; (5, 5) to its left is sea floor below the 16.1 treasure
  const int s = DeepSeaTreasureState(5, 6);
  ASSERT_GE(s, 0);
  const int o = model->Begin(s, kDstLeft);
  EXPECT_EQ(model->next[o], s);
  EXPECT_EQ(model->phi[o * 2 + 1], -1.0);
  EXPECT_EQ(model->terminal[o], 0);
  // (10, 10) bottom-right: down and right leave the grid
  const int corner = DeepSeaTreasureState(10, 10);
  EXPECT_EQ(model->next[model->Begin(corner, kDstDown)], corner);
  EXPECT_EQ(model->next[model->Begin(corner, kDstRight)], corner);
  // (10, 10) left is the 23.7 treasure at (10, 9)
  const int left = model->Begin(corner, kDstLeft);
  EXPECT_EQ(model->phi[left * 2], 23.7);
  EXPECT_EQ(model->terminal[left], 1);
}

TEST(DeepSeaTreasure, TruncatesAfterOneHundredSteps) {
  // up at the start hits the surface: stays put forever, −1 per step
  auto env = MakeDeepSeaTreasure();
  Rng rng(2);
  TimeStep ts;
  env->Reset(rng, &ts);
  double total = 0.0;
  for (int t = 1; t <= kDeepSeaTreasureMaxSteps; ++t) {
    env->Step(kDstUp, &ts);
    total += ts.phi[1];
    EXPECT_EQ(ts.truncated, t == kDeepSeaTreasureMaxSteps) << t;
    EXPECT_FALSE(ts.terminated);
  }
  EXPECT_EQ(total, -100.0);
}

TEST(DeepSeaTreasure, OptimalForTreasureOnlyIsTheFarthestTreasure) {
  // w = (1, 0): the 23.7 treasure 19 steps away, paid on step 19 (t = 18):
  // 23.7·0.99^18 = 19.777976146367074; it beats 22.4·0.99^16 = 19.0727
  const auto model = MakeDeepSeaTreasureModel();
  const std::vector<double> w = {1.0, 0.0};
  const OptimalSolution sol = SolveOptimal(*model, w, kGamma);
  const double expected = 23.7 * std::pow(0.99, 18);
  EXPECT_NEAR(sol.q[0 * 4 + kDstRight], expected, 1e-9);
  EXPECT_NEAR(expected, 19.777976146367074, 1e-12);
  EXPECT_EQ(sol.policy[0], kDstRight);
  // down ends on the 0.7 treasure at once; up stays put and loses one step
  EXPECT_NEAR(sol.q[0 * 4 + kDstDown], 0.7, 1e-12);
  EXPECT_NEAR(sol.q[0 * 4 + kDstUp], 0.99 * expected, 1e-9);
  // ψ of the greedy policy: (23.7·0.99^18, −(1 − 0.99^19)/0.01)
  const TabularPolicy greedy = TabularPolicy::Deterministic(sol.policy, 4);
  const std::vector<double> psi0 = InitialPsi(*model, greedy, sol.psi);
  EXPECT_NEAR(psi0[0], expected, 1e-9);
  EXPECT_NEAR(psi0[1], -17.38313761644132, 1e-9);
}

TEST(DeepSeaTreasure, OptimalForTimeOnlyIsTheNearestTreasure) {
  // w = (0, 1): one step down to the 0.7 treasure costs −1
  const auto model = MakeDeepSeaTreasureModel();
  const std::vector<double> w = {0.0, 1.0};
  const OptimalSolution sol = SolveOptimal(*model, w, kGamma);
  EXPECT_EQ(sol.policy[0], kDstDown);
  EXPECT_NEAR(sol.q[0 * 4 + kDstDown], -1.0, 1e-12);
  // right first: −1 now, then 2 steps to the 8.2 treasure or back: −2.9701
  EXPECT_NEAR(sol.q[0 * 4 + kDstRight], -(1 + 0.99 + 0.99 * 0.99), 1e-9);
}

TEST(DeepSeaTreasure, PathPoliciesReachEveryFrontPoint) {
  // ψ at the start of "right to the column, then down" is the front point
  const auto model = MakeDeepSeaTreasureModel();
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    const TabularPolicy path = PathTo(t);
    const std::vector<double> psi = PolicyPsi(*model, path, kGamma);
    const std::vector<double> psi0 = InitialPsi(*model, path, psi);
    const std::vector<double> expected = FrontPoint(t);
    EXPECT_NEAR(psi0[0], expected[0], 1e-9) << t.value;
    EXPECT_NEAR(psi0[1], expected[1], 1e-9) << t.value;
  }
  // the farthest one by hand: 23.7·0.99^18 and −(1 − 0.99^19)/0.01
  const std::vector<double> last = FrontPoint(kDeepSeaTreasures.back());
  EXPECT_NEAR(last[0], 19.777976146367074, 1e-12);
  EXPECT_NEAR(last[1], -17.38313761644132, 1e-12);
}

TEST(DeepSeaTreasure, EveryFrontPointIsOptimalForSomeWeight) {
  // w = (u, 1 − u). Points i and i+1 tie at u where
  //   u·a_i + (1 − u)·b_i = u·a_j + (1 − u)·b_j,
  //   u = (b_j − b_i) / ((a_i − b_i) − (a_j − b_j)).
  // All ten on the CCS means these ties increase in i; the midpoint between
  // consecutive ties (0 and 1 at the ends) must select point i exactly.
  const auto model = MakeDeepSeaTreasureModel();
  const int n = static_cast<int>(kDeepSeaTreasures.size());
  std::vector<std::vector<double>> points;
  for (const DeepSeaTreasureCell& t : kDeepSeaTreasures) {
    points.push_back(FrontPoint(t));
  }
  std::vector<double> ties = {0.0};
  for (int i = 0; i + 1 < n; ++i) {
    const auto& p = points[i];
    const auto& q = points[i + 1];
    ties.push_back((q[1] - p[1]) / ((p[0] - p[1]) - (q[0] - q[1])));
  }
  ties.push_back(1.0);
  for (int i = 0; i < n; ++i) {
    ASSERT_LT(ties[i], ties[i + 1]) << "front point " << i << " not on CCS";
    const double u = 0.5 * (ties[i] + ties[i + 1]);
    const std::vector<double> w = {u, 1.0 - u};
    const OptimalSolution sol = SolveOptimal(*model, w, kGamma);
    const TabularPolicy greedy = TabularPolicy::Deterministic(sol.policy, 4);
    const std::vector<double> psi0 = InitialPsi(*model, greedy, sol.psi);
    EXPECT_NEAR(psi0[0], points[i][0], 1e-8) << "treasure " << i;
    EXPECT_NEAR(psi0[1], points[i][1], 1e-8) << "treasure " << i;
  }
}

TEST(DeepSeaTreasure, FrontPointsWithinCountsEachPointOnce) {
  // the 23.7 point by hand (see above), 1.5% off in the treasure component;
  // the 0.7 point exactly, twice; a vector of the wrong size is ignored
  const std::vector<std::vector<double>> vectors = {
      {19.777976146367074 * 1.015, -17.38313761644132},
      {0.7, -1.0},
      {0.7, -1.0},
      {0.7}};
  EXPECT_EQ(DeepSeaTreasureFrontPointsWithin(vectors, kGamma, 0.01), 1);
  EXPECT_EQ(DeepSeaTreasureFrontPointsWithin(vectors, kGamma, 0.02), 2);
  // γ = 1: the time component is −n
  EXPECT_DOUBLE_EQ(DeepSeaTreasureFront(1.0).back()[1], -19.0);
  EXPECT_DOUBLE_EQ(DeepSeaTreasureFront(1.0).back()[0], 23.7);
}

}  // namespace
}  // namespace dsf
