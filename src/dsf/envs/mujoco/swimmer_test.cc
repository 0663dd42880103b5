#include "dsf/envs/mujoco/swimmer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "dsf/envs/registry.h"

namespace dsf {
namespace {

// models/swimmer.xml: timestep 0.01, frame_skip 4 (docs/design.md §4.2)
constexpr double kDt = 4 * 0.01;

std::unique_ptr<Swimmer> MakeTestSwimmer() {
  auto env = Swimmer::Make(SwimmerConfig{});
  DSF_CHECK_MSG(env.ok(), env.status().message());
  return std::move(env).value();
}

// Control j of grid action `index` with 7 levels, written out independently
// of the discretizer: last rotor fastest, level l → −1 + l/3.
double GridControl(int index, int j) {
  if (j == 0) index /= 7;
  return -1.0 + 2.0 * (index % 7) / 6.0;
}

TEST(Swimmer, SpecFollowsTheDesignTable) {
  auto env = MakeTestSwimmer();
  const EnvSpec& spec = env->Spec();
  EXPECT_EQ(spec.name, "swimmer");
  EXPECT_EQ(spec.obs_dim, 8);
  EXPECT_EQ(spec.num_actions, 49);
  EXPECT_EQ(spec.feature_dim, 6);
  EXPECT_EQ(spec.max_steps, 1000);
  EXPECT_DOUBLE_EQ(spec.gamma, 0.99);
  EXPECT_DOUBLE_EQ(env->dt(), kDt);
  EXPECT_EQ(env->actions().Index(std::vector<double>{0.0, 0.0}), 24);
}

TEST(Swimmer, FeaturesAreTheRootMotionOverTheStep) {
  auto env = MakeTestSwimmer();
  Rng rng(7), actions(8);
  TimeStep ts;
  env->Reset(rng, &ts);
  const mjData& d = env->data();
  for (int i = 0; i < 5; ++i) {
    EXPECT_LE(std::abs(d.qpos[i]), 0.1) << i;
    EXPECT_LE(std::abs(d.qvel[i]), 0.1) << i;
  }
  for (int t = 0; t < 300; ++t) {
    const int a = actions.UniformInt(49);
    const double x = d.qpos[0], y = d.qpos[1];
    env->Step(a, &ts);
    const double u0 = GridControl(a, 0), u1 = GridControl(a, 1);
    // φ_0 · dt = φ_2 = Δx (docs/design.md §4.2)
    ASSERT_NEAR(ts.phi[0] * kDt, ts.phi[2], 1e-9) << t;
    ASSERT_NEAR(ts.phi[1], -(u0 * u0 + u1 * u1), 1e-12) << t;
    ASSERT_EQ(ts.phi[2], d.qpos[0] - x) << t;
    ASSERT_EQ(ts.phi[3], d.qpos[1] - y) << t;
    ASSERT_EQ(ts.phi[4], d.qvel[0]) << t;
    ASSERT_EQ(ts.phi[5], d.qvel[1]) << t;
    // obs = qpos[2:], qvel
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(ts.obs.x[i], static_cast<float>(d.qpos[2 + i]));
    }
    for (int i = 0; i < 5; ++i) {
      ASSERT_EQ(ts.obs.x[3 + i], static_cast<float>(d.qvel[i]));
    }
  }
}

TEST(Swimmer, DisplacementsSumToTheEpisodeTravelAndItTruncatesAt1000) {
  auto env = MakeTestSwimmer();
  Rng rng(9);
  TimeStep ts;
  env->Reset(rng, &ts);
  const double x0 = env->data().qpos[0], y0 = env->data().qpos[1];
  // a travelling wave: the two rotors a quarter period apart, 20 steps
  // per period (it never terminates, whatever the actions)
  double sum_dx = 0.0, sum_dy = 0.0;
  int t = 0;
  while (!ts.truncated) {
    ASSERT_FALSE(ts.terminated) << t;
    const double phase = 2.0 * M_PI * t / 20.0;
    const int l0 = static_cast<int>(std::lround(3.0 + 3.0 * std::sin(phase)));
    const int l1 = static_cast<int>(std::lround(3.0 - 3.0 * std::cos(phase)));
    env->Step(l0 * 7 + l1, &ts);
    ++t;
    sum_dx += ts.phi[2];
    sum_dy += ts.phi[3];
  }
  EXPECT_FALSE(ts.terminated);
  EXPECT_EQ(t, 1000);
  const double travel_x = env->data().qpos[0] - x0;
  EXPECT_NEAR(sum_dx, travel_x, 1e-9);
  EXPECT_NEAR(sum_dy, env->data().qpos[1] - y0, 1e-9);
  // the wave swims: measured (−2.18, −1.61), 2.71 m (the body is 3 m) in
  // 40 s from this seed
  EXPECT_GT(std::hypot(travel_x, env->data().qpos[1] - y0), 2.0);
}

TEST(Swimmer, InvalidParametersAreClearErrors) {
  auto one = MakeEnvironment("swimmer(levels=1)");
  ASSERT_FALSE(one.ok());
  EXPECT_EQ(one.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(one.status().message().find("levels must be at least 2 (got 1)"),
            std::string::npos)
      << one.status().message();
  auto key = MakeEnvironment("swimmer(seed=3)");
  ASSERT_FALSE(key.ok());
  EXPECT_NE(key.status().message().find("levels=7"), std::string::npos)
      << key.status().message();
  auto three = MakeEnvironment("swimmer(levels=3)");
  ASSERT_TRUE(three.ok()) << three.status().message();
  EXPECT_EQ((*three)->Spec().num_actions, 9);
  EXPECT_EQ((*three)->Spec().name, "swimmer(levels=3)");
}

}  // namespace
}  // namespace dsf
