#include "dsf/envs/tabular/four_room.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "dsf/envs/tabular/oracles.h"

namespace dsf {
namespace {

constexpr double kGamma = kFourRoomGamma;
constexpr uint32_t kAll = (1u << kFourRoomShapes) - 1;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since)
      .count();
}

// One world for the whole binary (the first use prints its build time).
const std::shared_ptr<const FourRoomWorld>& SharedWorld() {
  static const std::shared_ptr<const FourRoomWorld> world = [] {
    const auto start = std::chrono::steady_clock::now();
    auto w = FourRoomWorld::Build();
    std::printf("FourRoomWorld::Build: %d states in %.3f s\n", w->num_states(),
                Seconds(start));
    return w;
  }();
  return world;
}

const FourRoomWorld& World() { return *SharedWorld(); }

TEST(FourRoom, ShapesAreNumberedInReadingOrder) {
  // row 0 "1....2", row 2 col 6 "1", row 5 "2....3", row 6 "3" at col 2 ...
  EXPECT_EQ(FourRoomShapeAt(0, 0), 0);
  EXPECT_EQ(FourRoomShapeAt(0, 5), 1);
  EXPECT_EQ(FourRoomShapeAt(2, 6), 2);
  EXPECT_EQ(FourRoomShapeAt(6, 2), 5);
  EXPECT_EQ(FourRoomShapeAt(12, 12), 11);
  EXPECT_EQ(FourRoomShapeAt(12, 0), -1);
  EXPECT_EQ(FourRoomShapeType(0), 0);  // '1'
  EXPECT_EQ(FourRoomShapeType(1), 1);  // '2'
  EXPECT_EQ(FourRoomShapeType(5), 2);  // '3'
}

TEST(FourRoom, EnumeratesEveryReachablePositionAndCollectedSet) {
  // 169 cells − 17 walls = 152 passable: the 140 without a shape (start and
  // G among them) hold any of the 2^12 collected sets, a shape's own cell
  // only the 2^11 sets that contain it: 140·4096 + 12·2048 = 598016
  const FourRoomWorld& world = World();
  EXPECT_EQ(world.num_states(), 598016);
  const TabularModel& model = *world.model();
  EXPECT_TRUE(model.Validate().ok());
  EXPECT_EQ(model.NumOutcomes(), 4 * 598016);
  EXPECT_EQ(world.StateIndex(12, 0, 0), 0);
  EXPECT_EQ(world.StateIndex(6, 2, 0), -1);  // standing on an uncollected shape
  EXPECT_GE(world.StateIndex(6, 2, 1u << 5), 0);
  EXPECT_EQ(world.StateIndex(6, 0, 0), -1);  // wall
  const int s = world.StateIndex(3, 4, 0b101000000001);
  ASSERT_GE(s, 0);
  EXPECT_EQ(world.Row(s), 3);
  EXPECT_EQ(world.Col(s), 4);
  EXPECT_EQ(world.Collected(s), 0b101000000001u);
}

TEST(FourRoom, BuildsTheModelInUnderASecond) {
  // the target is < 1 s in Release; 3 s leaves room for a loaded machine
  World();
  const auto start = std::chrono::steady_clock::now();
  const auto world = FourRoomWorld::Build();
  const double seconds = Seconds(start);
  std::printf("second build: %.3f s\n", seconds);
  EXPECT_LT(seconds, 3.0);
}

TEST(FourRoom, SharedWorldIsBuiltOncePerLifetime) {
  const auto a = FourRoomWorld::Shared();
  const auto b = FourRoomWorld::Shared();
  EXPECT_EQ(a.get(), b.get());
  auto env = MakeFourRoom();
  EXPECT_EQ(env->Model(), a->model().get());
}

TEST(FourRoom, ShapesWallsAndGoalFollowTheMap) {
  const FourRoomWorld& world = World();
  const TabularModel& m = *world.model();
  // (6, 3) left enters the type-3 shape 5 at (6, 2): e_2, collected
  const int before = world.StateIndex(6, 3, 0);
  int o = m.Begin(before, kFourRoomLeft);
  EXPECT_EQ(std::vector<double>(m.Phi(o).begin(), m.Phi(o).end()),
            (std::vector<double>{0.0, 0.0, 1.0}));
  EXPECT_EQ(m.next[o], world.StateIndex(6, 2, 1u << 5));
  // once collected the cell pays nothing
  o = m.Begin(world.StateIndex(6, 3, 1u << 5), kFourRoomLeft);
  EXPECT_EQ(m.phi[o * 3 + 2], 0.0);
  // (6, 3) up is free (5, 3); (6, 3) right is the wall (6, 4): stays, φ = 0
  o = m.Begin(before, kFourRoomRight);
  EXPECT_EQ(m.next[o], before);
  EXPECT_EQ(m.phi[o * 3] + m.phi[o * 3 + 1] + m.phi[o * 3 + 2], 0.0);
  // (0, 11) right is G: φ = (1, 1, 1), terminal, final state (G, bits)
  o = m.Begin(world.StateIndex(0, 11, 7), kFourRoomRight);
  EXPECT_EQ(std::vector<double>(m.Phi(o).begin(), m.Phi(o).end()),
            (std::vector<double>{1.0, 1.0, 1.0}));
  EXPECT_EQ(m.terminal[o], 1);
  EXPECT_EQ(m.next[o], world.StateIndex(0, 12, 7));
}

TEST(FourRoom, ObservationIsPositionAndCollectedBits) {
  // up ×5, right ×2, up ×1 from (12, 0) enters the shape at (6, 2) (bit 5)
  auto env = MakeFourRoom("four_room", SharedWorld());
  Rng rng(3);
  TimeStep ts;
  env->Reset(rng, &ts);
  ASSERT_EQ(ts.obs.x.size(), 14u);
  EXPECT_EQ(ts.obs.x[0], 12.0f);
  EXPECT_EQ(ts.obs.x[1], 0.0f);
  const int path[] = {1, 1, 1, 1, 1, 2, 2, 1};
  for (int a : path) env->Step(a, &ts);
  EXPECT_EQ(ts.obs.x[0], 6.0f);
  EXPECT_EQ(ts.obs.x[1], 2.0f);
  for (int i = 0; i < kFourRoomShapes; ++i) {
    EXPECT_EQ(ts.obs.x[2 + i], i == 5 ? 1.0f : 0.0f) << i;
  }
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 0.0, 1.0}));
  // left of (6, 2) is the wall (6, 1): stays put with φ = 0, until truncation
  for (int t = 9; t <= kFourRoomMaxSteps; ++t) {
    env->Step(kFourRoomLeft, &ts);
    EXPECT_EQ(ts.truncated, t == kFourRoomMaxSteps);
  }
  EXPECT_EQ(ts.obs.x[1], 2.0f);
}

TEST(FourRoom, HandWrittenPathCollectsTheNearestTypeThreeShape) {
  // the path above as a policy (then left into the wall forever): ψ(start,
  // up) = (0, 0, γ^7), the shape being entered on step k = 8 = the Manhattan
  // distance |12 − 6| + |0 − 2|
  const FourRoomWorld& world = World();
  const TabularModel& m = *world.model();
  std::vector<int> actions(m.num_states, kFourRoomLeft);
  for (int s = 0; s < m.num_states; ++s) {
    const int r = world.Row(s);
    const int c = world.Col(s);
    if (c == 0 && r >= 8) actions[s] = kFourRoomUp;
    if (r == 7 && c <= 1) actions[s] = kFourRoomRight;
    if (r == 7 && c == 2) actions[s] = kFourRoomUp;
  }
  const TabularPolicy path = TabularPolicy::Deterministic(actions, 4);
  const std::vector<double> psi = PolicyPsi(m, path, kGamma);
  const double* up = &psi[(0 * 4 + kFourRoomUp) * 3];
  EXPECT_NEAR(up[0], 0.0, 1e-12);
  EXPECT_NEAR(up[1], 0.0, 1e-12);
  EXPECT_NEAR(up[2], std::pow(kGamma, 7), 1e-12);
  EXPECT_NEAR(std::pow(kGamma, 7), 0.6983372960937497, 1e-15);
  // left at the start leaves the grid: one wasted step, γ^8
  EXPECT_NEAR(psi[(0 * 4 + kFourRoomLeft) * 3 + 2], std::pow(kGamma, 8), 1e-12);
}

TEST(FourRoom, OptimalValuesMatchHandCountedPaths) {
  // w = e_2 (type-3 shapes). Shortest path start (12, 0) → G (0, 12) is the
  // Manhattan 24 (right to col 3, up through the door (6, 3) to row 3,
  // right through the door (3, 6), up col 12), so G pays on step 24: γ^23.
  //  - everything collected: V* = γ^23 = 0.3073568677250236;
  //  - only shape 5 at (6, 2) left: it is 8 steps away and from it G is
  //    16 more (Manhattan, up col 2 to row 3, then as above), so both are
  //    on a 24-step path: V* = γ^7 + γ^23 = 1.0056941638187733.
  const FourRoomWorld& world = World();
  const TabularModel& m = *world.model();
  const std::vector<double> w = {0.0, 0.0, 1.0};
  const auto start = std::chrono::steady_clock::now();
  const OptimalSolution sol = SolveOptimal(m, w, kGamma);
  std::printf("SolveOptimal(four_room): %.3f s\n", Seconds(start));
  const auto value = [&](int s) {
    double best = sol.q[s * 4];
    for (int a = 1; a < 4; ++a) best = std::max(best, sol.q[s * 4 + a]);
    return best;
  };
  const int all = world.StateIndex(12, 0, kAll);
  const int one_left = world.StateIndex(12, 0, kAll & ~(1u << 5));
  EXPECT_NEAR(value(all), std::pow(kGamma, 23), 1e-12);
  EXPECT_NEAR(value(one_left), std::pow(kGamma, 7) + std::pow(kGamma, 23),
              1e-12);
  EXPECT_NEAR(value(one_left), 1.0056941638187733, 1e-12);
  // ψ of the greedy policy from there: G gives (1, 1, 1)·γ^23, shape e_2·γ^7
  const double* psi = &sol.psi[(one_left * 4 + sol.policy[one_left]) * 3];
  EXPECT_NEAR(psi[0], std::pow(kGamma, 23), 1e-12);
  EXPECT_NEAR(psi[2], std::pow(kGamma, 7) + std::pow(kGamma, 23), 1e-12);
  // the greedy ψ reproduces Q* at the start
  EXPECT_NEAR(sol.psi[(0 * 4 + sol.policy[0]) * 3 + 2], value(0), 1e-9);
}

}  // namespace
}  // namespace dsf
