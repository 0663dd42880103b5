#include "dsf/envs/mujoco/reacher.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <numbers>
#include <string>

#include "dsf/core/allocation_counter_test_util.h"


namespace dsf {
namespace {

std::unique_ptr<Reacher> MakeReacher() {
  auto env = Reacher::Make();
  DSF_CHECK_MSG(env.ok(), env.status().message());
  return std::move(env).value();
}

// The fixture's guard: a test fails if MuJoCo raised any warning in the
// environment's mjData (Step already aborts on one; this also catches a
// warning that no Step reported).
class ReacherTest : public ::testing::Test {
 protected:
  void TearDown() override {
    const mjData& d = env_->data();
    for (int i = 0; i < mjNWARNING; ++i) {
      EXPECT_EQ(d.warning[i].number, 0) << "MuJoCo warning " << i;
    }
  }

  // The fingertip body's position, straight from mjData (not the env's site).
  std::array<double, 2> TipFromBody() const {
    const int body = mj_name2id(&env_->model(), mjOBJ_BODY, "fingertip");
    DSF_CHECK_GE(body, 0);
    const mjtNum* x = env_->data().xpos + 3 * body;
    return {x[0], x[1]};
  }

  std::unique_ptr<Reacher> env_ = MakeReacher();
};

TEST_F(ReacherTest, SpecMatchesTheDesignTable) {
  const EnvSpec& spec = env_->Spec();
  EXPECT_EQ(spec.name, "reacher");
  EXPECT_EQ(spec.obs_dim, 6);
  EXPECT_EQ(spec.num_actions, 9);
  EXPECT_EQ(spec.feature_dim, 4);
  EXPECT_EQ(spec.max_steps, 50);
  EXPECT_EQ(spec.num_states, 0);
  EXPECT_DOUBLE_EQ(spec.gamma, 0.9);
  EXPECT_EQ(env_->model().opt.integrator, mjINT_RK4);
  EXPECT_DOUBLE_EQ(env_->model().opt.timestep, 0.01);
  EXPECT_DOUBLE_EQ(env_->model().actuator_gear[0], 200.0);
  EXPECT_DOUBLE_EQ(env_->model().actuator_gear[6], 200.0);
}

TEST_F(ReacherTest, ResetPutsTheArmAtZeroAndHalfPi) {
  Rng rng(3);
  TimeStep ts;
  env_->Reset(rng, &ts);
  const mjData& d = env_->data();
  EXPECT_EQ(d.qpos[0], 0.0);
  EXPECT_EQ(d.qpos[1], std::numbers::pi / 2);
  for (int j = 0; j < 2; ++j) {
    EXPECT_LE(std::abs(d.qvel[j]), 0.005);
    EXPECT_NE(d.qvel[j], 0.0);
  }
  // link 0 along x (0.1), link 1 turned to y (0.11 to the tip)
  const auto tip = TipFromBody();
  EXPECT_NEAR(tip[0], 0.1, 1e-3);
  EXPECT_NEAR(tip[1], 0.11, 1e-3);
  for (double x : ts.phi) EXPECT_EQ(x, 0.0);
  EXPECT_FALSE(ts.terminated);
  EXPECT_FALSE(ts.truncated);
}

TEST_F(ReacherTest, ObservationIsCosSinAndScaledVelocity) {
  Rng rng(4), actions(5);
  TimeStep ts;
  env_->Reset(rng, &ts);
  for (int t = 0; t < 20; ++t) {
    env_->Step(actions.UniformInt(9), &ts);
    const mjData& d = env_->data();
    ASSERT_EQ(ts.obs.x.size(), 6u);
    EXPECT_FLOAT_EQ(ts.obs.x[0], std::cos(d.qpos[0]));
    EXPECT_FLOAT_EQ(ts.obs.x[1], std::cos(d.qpos[1]));
    EXPECT_FLOAT_EQ(ts.obs.x[2], std::sin(d.qpos[0]));
    EXPECT_FLOAT_EQ(ts.obs.x[3], std::sin(d.qpos[1]));
    EXPECT_FLOAT_EQ(ts.obs.x[4], 0.1 * d.qvel[0]);
    EXPECT_FLOAT_EQ(ts.obs.x[5], 0.1 * d.qvel[1]);
    EXPECT_EQ(ts.obs.state, -1);
  }
}

TEST_F(ReacherTest, ActionsAreTheThreeLevelGridHeldForTwoPhysicsSteps) {
  EXPECT_EQ(env_->ControlOf(0)[0], -1.0);
  EXPECT_EQ(env_->ControlOf(0)[1], -1.0);
  EXPECT_EQ(env_->ControlOf(4)[0], 0.0);
  EXPECT_EQ(env_->ControlOf(4)[1], 0.0);
  EXPECT_EQ(env_->ControlOf(5)[0], 0.0);
  EXPECT_EQ(env_->ControlOf(5)[1], 1.0);

  Rng rng(6);
  TimeStep ts;
  env_->Reset(rng, &ts);
  env_->Step(5, &ts);
  EXPECT_EQ(env_->data().ctrl[0], 0.0);
  EXPECT_EQ(env_->data().ctrl[1], 1.0);
  EXPECT_NEAR(env_->data().time, 0.02, 1e-12);
}

TEST_F(ReacherTest, TargetSitesAreTheFeatureTargets) {
  const mjModel& m = env_->model();
  for (int i = 0; i < 4; ++i) {
    const std::string name = "target" + std::to_string(i);
    const int site = mj_name2id(&m, mjOBJ_SITE, name.c_str());
    ASSERT_GE(site, 0) << name;
    EXPECT_DOUBLE_EQ(m.site_pos[3 * site], kReacherTargets[i][0]);
    EXPECT_DOUBLE_EQ(m.site_pos[3 * site + 1], kReacherTargets[i][1]);
  }
}

TEST_F(ReacherTest, PhiIsOneMinusFourDistanceToEachTarget) {
  const double targets[4][2] = {{0.14, 0}, {-0.14, 0}, {0, 0.14}, {0, -0.14}};
  Rng rng(7), actions(8);
  TimeStep ts;
  for (int e = 0; e < 10; ++e) {
    env_->Reset(rng, &ts);
    while (!ts.truncated) {
      env_->Step(actions.UniformInt(9), &ts);
      const auto tip = TipFromBody();
      for (int i = 0; i < 4; ++i) {
        const double distance =
            std::hypot(tip[0] - targets[i][0], tip[1] - targets[i][1]);
        ASSERT_NEAR(ts.phi[i], 1.0 - 4.0 * distance, 1e-12) << i;
      }
    }
  }
}

TEST_F(ReacherTest, PhiIsTheTipOfTheNewState) {
  // φ(s, a, s') uses the fingertip after the step, from the new joint angles
  Rng rng(9);
  TimeStep ts;
  env_->Reset(rng, &ts);
  env_->Step(8, &ts);
  const mjData& d = env_->data();
  const double a = d.qpos[0], b = d.qpos[0] + d.qpos[1];
  const double x = 0.1 * std::cos(a) + 0.11 * std::cos(b);
  const double y = 0.1 * std::sin(a) + 0.11 * std::sin(b);
  EXPECT_NEAR(ts.phi[0], 1.0 - 4.0 * std::hypot(x - 0.14, y), 1e-9);
}

TEST_F(ReacherTest, EveryPhiStaysInItsRangeOverLongRandomRollouts) {
  Rng rng(10), actions(11);
  TimeStep ts;
  double lo = 1.0, hi = -1.0;
  for (int e = 0; e < 400; ++e) {
    env_->Reset(rng, &ts);
    // half the episodes hold one torque to swing the arm far
    const int held = e % 2 == 0 ? actions.UniformInt(9) : -1;
    while (!ts.truncated) {
      env_->Step(held >= 0 ? held : actions.UniformInt(9), &ts);
      for (double x : ts.phi) {
        ASSERT_GE(x, -0.4);
        ASSERT_LE(x, 1.0);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
  }
  // the rollouts cover most of the range
  EXPECT_LT(lo, -0.2);
  EXPECT_GT(hi, 0.7);
}

TEST_F(ReacherTest, TruncatesAfterFiftyStepsAndNeverTerminates) {
  Rng rng(12);
  TimeStep ts;
  env_->Reset(rng, &ts);
  for (int t = 1; t <= 50; ++t) {
    env_->Step(t % 9, &ts);
    EXPECT_FALSE(ts.terminated);
    EXPECT_EQ(ts.truncated, t == 50) << t;
  }
}

TEST_F(ReacherTest, StepAllocatesNothing) {
  Rng rng(13), actions(14);
  TimeStep ts;
  env_->Reset(rng, &ts);
  const long before = testing::heap_allocations.load();
  for (int t = 0; t < 49; ++t) env_->Step(actions.UniformInt(9), &ts);
  EXPECT_EQ(testing::heap_allocations.load() - before, 0);
}

TEST_F(ReacherTest, ResetNoiseComesFromTheGivenGenerator) {
  auto other = MakeReacher();
  TimeStep ta, tb;
  Rng a(21), b(21), c(22);
  env_->Reset(a, &ta);
  other->Reset(b, &tb);
  EXPECT_EQ(env_->data().qvel[0], other->data().qvel[0]);
  EXPECT_EQ(env_->data().qvel[1], other->data().qvel[1]);
  other->Reset(c, &tb);
  EXPECT_NE(env_->data().qvel[0], other->data().qvel[0]);
}

TEST_F(ReacherTest, EnvironmentsShareOneModel) {
  auto other = MakeReacher();
  EXPECT_EQ(&env_->model(), &other->model());
  EXPECT_NE(&env_->data(), &other->data());
}

TEST(ReacherDeathTest, StepAfterTruncationAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        auto env = MakeReacher();
        Rng rng(1);
        TimeStep ts;
        env->Reset(rng, &ts);
        for (int t = 0; t < 51; ++t) env->Step(4, &ts);
      },
      "after the episode ended");
}

}  // namespace
}  // namespace dsf
