#include "dsf/envs/mujoco/hopper.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "dsf/envs/registry.h"

namespace dsf {
namespace {

// models/hopper.xml: timestep 0.002, frame_skip 4 (docs/design.md §4.2)
constexpr double kDt = 4 * 0.002;
// rootz's ref in models/hopper.xml: the torso height of the model pose
constexpr double kZ0 = 1.25;

std::unique_ptr<Hopper> MakeTestHopper(int levels = 3) {
  HopperConfig config;
  config.levels = levels;
  auto env = Hopper::Make(config);
  DSF_CHECK_MSG(env.ok(), env.status().message());
  return std::move(env).value();
}

// Control j of grid action `index`, written out independently of the
// discretizer: last motor fastest, level l → −1 + 2l/(levels − 1).
double GridControl(int index, int j, int levels) {
  for (int k = 2; k > j; --k) index /= levels;
  return -1.0 + 2.0 * (index % levels) / (levels - 1);
}

// Gymnasium's is_healthy, written out again from qpos and qvel.
bool HealthyByHand(const mjData& d) {
  bool inside = true;
  for (int i = 2; i < 6; ++i) inside = inside && std::abs(d.qpos[i]) < 100.0;
  for (int i = 0; i < 6; ++i) inside = inside && std::abs(d.qvel[i]) < 100.0;
  return inside && d.qpos[1] > 0.7 && std::abs(d.qpos[2]) < 0.2;
}

// One recorded step: φ, the flags and the features computed in the test
// from the state before and after (without the survival bonus).
struct CheckedStep {
  std::vector<double> phi;
  std::vector<double> raw;  // [Δx/dt, 10·(z − z0), −Σa²]
  bool healthy_after = false;
  bool terminated = false;
  bool truncated = false;
};

// Plays random actions from `seed` for at most `max_steps` steps over
// however many episodes that takes.
std::vector<CheckedStep> RandomRollout(Hopper& env, uint64_t seed,
                                       int max_steps) {
  std::vector<CheckedStep> steps;
  Rng rng(seed), actions(seed + 1);
  TimeStep ts;
  env.Reset(rng, &ts);
  for (int t = 0; t < max_steps; ++t) {
    const int a = actions.UniformInt(env.Spec().num_actions);
    const double x_before = env.data().qpos[0];
    env.Step(a, &ts);
    CheckedStep s;
    s.phi = ts.phi;
    double energy = 0.0;
    for (int j = 0; j < 3; ++j) {
      energy += std::pow(GridControl(a, j, 3), 2);
    }
    s.raw = {(env.data().qpos[0] - x_before) / kDt,
             10.0 * (env.data().qpos[1] - kZ0), -energy};
    s.healthy_after = HealthyByHand(env.data());
    s.terminated = ts.terminated;
    s.truncated = ts.truncated;
    steps.push_back(s);
    if (ts.terminated || ts.truncated) env.Reset(rng, &ts);
  }
  return steps;
}

// Gymnasium's hopper.xml (v4) as it is written there, in global coordinates,
// without its visual assets; the foot body's pos "0.13/2 0 0.1", which
// MuJoCo 2.2.2 cannot parse, is written 0.065 (a body frame in global
// coordinates moves no mass or joint).
constexpr char kGymnasiumHopperXml[] = R"(
<mujoco model="hopper">
  <compiler angle="degree" coordinate="global" inertiafromgeom="true"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="1" condim="1" contype="1" margin="0.001"
          solimp=".8 .8 .01" solref=".02 1"/>
    <motor ctrllimited="true" ctrlrange="-.4 .4"/>
  </default>
  <option integrator="RK4" timestep="0.002"/>
  <worldbody>
    <geom conaffinity="1" condim="3" name="floor" pos="0 0 0"
          size="20 20 .125" type="plane"/>
    <body name="torso" pos="0 0 1.25">
      <joint armature="0" axis="1 0 0" damping="0" limited="false"
             name="rootx" pos="0 0 0" stiffness="0" type="slide"/>
      <joint armature="0" axis="0 0 1" damping="0" limited="false"
             name="rootz" pos="0 0 0" ref="1.25" stiffness="0" type="slide"/>
      <joint armature="0" axis="0 1 0" damping="0" limited="false"
             name="rooty" pos="0 0 1.25" stiffness="0" type="hinge"/>
      <geom friction="0.9" fromto="0 0 1.45 0 0 1.05" name="torso_geom"
            size="0.05" type="capsule"/>
      <body name="thigh" pos="0 0 1.05">
        <joint axis="0 -1 0" name="thigh_joint" pos="0 0 1.05"
               range="-150 0" type="hinge"/>
        <geom friction="0.9" fromto="0 0 1.05 0 0 0.6" name="thigh_geom"
              size="0.05" type="capsule"/>
        <body name="leg" pos="0 0 0.35">
          <joint axis="0 -1 0" name="leg_joint" pos="0 0 0.6" range="-150 0"
                 type="hinge"/>
          <geom friction="0.9" fromto="0 0 0.6 0 0 0.1" name="leg_geom"
                size="0.04" type="capsule"/>
          <body name="foot" pos="0.065 0 0.1">
            <joint axis="0 -1 0" name="foot_joint" pos="0 0 0.1"
                   range="-45 45" type="hinge"/>
            <geom friction="2.0" fromto="-0.13 0 0.1 0.26 0 0.1"
                  name="foot_geom" size="0.06" type="capsule"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"
           joint="thigh_joint"/>
    <motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"
           joint="leg_joint"/>
    <motor ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"
           joint="foot_joint"/>
  </actuator>
</mujoco>
)";

TEST(Hopper, ModelMovesLikeGymnasiumsGlobalCoordinateModel) {
  auto ours = LoadModel("hopper.xml");
  ASSERT_TRUE(ours.ok()) << ours.status().message();
  auto gym = LoadModelFromXml(kGymnasiumHopperXml);
  ASSERT_TRUE(gym.ok()) << gym.status().message();
  const mjModel& a = **ours;
  const mjModel& b = **gym;
  ASSERT_EQ(a.nbody, b.nbody);
  for (int i = 0; i < a.nbody; ++i) {
    EXPECT_NEAR(a.body_mass[i], b.body_mass[i], 1e-12) << i;
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(a.body_inertia[3 * i + k], b.body_inertia[3 * i + k], 1e-12);
    }
  }
  // 100 steps of random grid controls through a fall, with the floor in
  // contact on 267 of the 400 substeps: measured to agree to 6.1e-15
  MjDataPtr da = MakeData(a), db = MakeData(b);
  Rng controls(3);
  double max_diff = 0.0;
  for (int t = 0; t < 100; ++t) {
    for (int j = 0; j < 3; ++j) {
      da->ctrl[j] = db->ctrl[j] = controls.UniformInt(3) - 1.0;
    }
    for (int k = 0; k < 4; ++k) {
      mj_step(&a, da.get());
      mj_step(&b, db.get());
    }
    for (int i = 0; i < 6; ++i) {
      max_diff = std::max(max_diff, std::abs(da->qpos[i] - db->qpos[i]));
    }
  }
  EXPECT_LT(max_diff, 1e-12);
  // it fell: the torso is below the healthy height
  EXPECT_LT(da->qpos[1], 0.7);
  EXPECT_TRUE(TakeWarnings(da.get()).ok());
}

TEST(Hopper, SpecFollowsTheDesignTable) {
  auto env = MakeTestHopper();
  const EnvSpec& spec = env->Spec();
  EXPECT_EQ(spec.name, "hopper");
  EXPECT_EQ(spec.obs_dim, 11);
  EXPECT_EQ(spec.num_actions, 27);
  EXPECT_EQ(spec.feature_dim, 3);
  EXPECT_EQ(spec.max_steps, 1000);
  EXPECT_DOUBLE_EQ(spec.gamma, 0.99);
  EXPECT_DOUBLE_EQ(env->dt(), kDt);
  EXPECT_DOUBLE_EQ(env->z0(), kZ0);
  // (0, 0, 0) is the middle of the 3×3×3 grid: 1·9 + 1·3 + 1
  EXPECT_EQ(env->actions().Index(std::vector<double>{0.0, 0.0, 0.0}), 13);
  EXPECT_EQ(env->ControlOf(26)[0], 1.0);
}

TEST(Hopper, ResetIsTheModelPoseWithinTheNoiseAndObservesIt) {
  auto env = MakeTestHopper();
  Rng rng(3);
  TimeStep ts;
  env->Reset(rng, &ts);
  const mjData& d = env->data();
  const double qpos0[6] = {0.0, kZ0, 0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < 6; ++i) {
    EXPECT_LE(std::abs(d.qpos[i] - qpos0[i]), 0.005) << i;
    EXPECT_LE(std::abs(d.qvel[i]), 0.005) << i;
  }
  // obs = qpos[1:], qvel (well inside the ±10 clip here)
  ASSERT_EQ(ts.obs.x.size(), 11u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(ts.obs.x[i], static_cast<float>(d.qpos[i + 1]));
  }
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(ts.obs.x[5 + i], static_cast<float>(d.qvel[i]));
  }
  EXPECT_TRUE(env->IsHealthy());
}

TEST(Hopper, ZeroActionFallsAndTerminatesBeforeTheLimit) {
  // without torque the hopper tips over, |angle| passing 0.2 first:
  // measured 145, 192 and 138 steps for seeds 1, 2, 3
  auto env = MakeTestHopper();
  const int zero = env->actions().Index(std::vector<double>{0.0, 0.0, 0.0});
  for (uint64_t seed : {1u, 2u, 3u}) {
    Rng rng(seed);
    TimeStep ts;
    env->Reset(rng, &ts);
    int t = 0;
    while (!ts.terminated && !ts.truncated) {
      env->Step(zero, &ts);
      ++t;
    }
    EXPECT_TRUE(ts.terminated) << seed;
    EXPECT_FALSE(ts.truncated) << seed;
    EXPECT_GT(t, 100) << seed;
    EXPECT_LT(t, 300) << seed;
    EXPECT_FALSE(HealthyByHand(env->data())) << seed;
    // the terminating step pays no survival bonus: φ_2 = −Σ0² = 0
    EXPECT_EQ(ts.phi[2], 0.0) << seed;
  }
}

TEST(Hopper, ForwardFeatureIsTheTorsoXDisplacementOverDt) {
  auto env = MakeTestHopper();
  const std::vector<CheckedStep> steps = RandomRollout(*env, 11, 2000);
  for (size_t t = 0; t < steps.size(); ++t) {
    const CheckedStep& s = steps[t];
    const double h = s.healthy_after ? 1.0 : 0.0;
    ASSERT_NEAR(s.phi[0] - h, s.raw[0], 1e-9) << t;
    ASSERT_NEAR(s.phi[1] - h, s.raw[1], 1e-9) << t;
    ASSERT_NEAR(s.phi[2] - h, s.raw[2], 1e-12) << t;
  }
}

TEST(Hopper, SurvivalBonusIsInEveryFeatureWhileHealthyAndAbsentAtTheEnd) {
  auto env = MakeTestHopper();
  const std::vector<CheckedStep> steps = RandomRollout(*env, 12, 2000);
  int terminations = 0;
  for (size_t t = 0; t < steps.size(); ++t) {
    const CheckedStep& s = steps[t];
    // healthy after the step ⇔ the episode goes on (or is truncated)
    ASSERT_EQ(s.terminated, !s.healthy_after) << t;
    const double bonus = s.terminated ? 0.0 : 1.0;
    for (int i = 0; i < 3; ++i) {
      ASSERT_NEAR(s.phi[i] - s.raw[i], bonus, 1e-9) << t << " " << i;
    }
    terminations += s.terminated;
  }
  // random actions fall within tens of steps: measured 101 episodes, all
  // terminated, in these 2000 steps
  EXPECT_GT(terminations, 50);
}

TEST(Hopper, TwentyOneLevelsGiveNineThousandTwoHundredSixtyOneActions) {
  auto env = MakeEnvironment("hopper(levels=21)");
  ASSERT_TRUE(env.ok()) << env.status().message();
  EXPECT_EQ((*env)->Spec().name, "hopper(levels=21)");
  EXPECT_EQ((*env)->Spec().num_actions, 9261);  // 21³
  // the middle, 10·441 + 10·21 + 10, is the zero control; 9260 is all +1
  for (double u : (*env)->ControlOf(4630)) EXPECT_EQ(u, 0.0);
  for (double u : (*env)->ControlOf(9260)) EXPECT_EQ(u, 1.0);
  EXPECT_DOUBLE_EQ((*env)->ControlOf(1)[2], -0.9);
  Rng rng(4), actions(5);
  TimeStep ts;
  (*env)->Reset(rng, &ts);
  int t = 0;
  for (int a : {0, 9260, 4630}) {
    (*env)->Step(a, &ts);
    ++t;
  }
  while (!ts.terminated && !ts.truncated) {
    (*env)->Step(actions.UniformInt(9261), &ts);
    ++t;
  }
  EXPECT_TRUE(ts.terminated);
  EXPECT_LT(t, 1000);
}

TEST(Hopper, InvalidParametersAreClearErrors) {
  auto one = MakeEnvironment("hopper(levels=1)");
  ASSERT_FALSE(one.ok());
  EXPECT_EQ(one.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(one.status().message().find("levels must be at least 2 (got 1)"),
            std::string::npos)
      << one.status().message();
  auto key = MakeEnvironment("hopper(level=3)");
  ASSERT_FALSE(key.ok());
  EXPECT_NE(key.status().message().find("unknown parameter 'level'"),
            std::string::npos)
      << key.status().message();
  EXPECT_NE(key.status().message().find("levels=3"), std::string::npos)
      << key.status().message();
}

}  // namespace
}  // namespace dsf
