#include "dsf/envs/mujoco/reacher.h"

#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr MujocoEnvDef kReacherDef{
    .who = "reacher",
    .file = "reacher.xml",
    .nq = 2,
    .nv = 2,
    .nu = 2,
    .layout = "2 joints and 2 actuators",
    .actuator = "actuator",
    .frame_skip = kReacherFrameSkip,
    .obs_dim = kReacherObsDim,
    .feature_dim = kReacherFeatures,
    .max_steps = kReacherMaxSteps,
    .gamma = kReacherGamma,
    .reset_noise = kReacherVelocityNoise,
};

}  // namespace

StatusOr<std::unique_ptr<Reacher>> Reacher::Make(std::string name) {
  // the controls {−1, 0, 1} per actuator
  DSF_ASSIGN_OR_RETURN(Parts parts, LoadParts(kReacherDef, 3));
  const int tip_site = mj_name2id(parts.model.get(), mjOBJ_SITE, "fingertip");
  if (tip_site < 0) {
    return Status::InvalidArgument("reacher.xml has no site 'fingertip'");
  }
  return std::unique_ptr<Reacher>(
      new Reacher(std::move(name), std::move(parts), tip_site));
}

Reacher::Reacher(std::string name, Parts parts, int tip_site)
    : MujocoEnv(kReacherDef, std::move(name), std::move(parts)),
      tip_site_(tip_site) {}

void Reacher::ResetState(Rng& rng, mjData* d) {
  // the arm at θ = (0, π/2), velocities U(±0.005)
  d->qpos[0] = 0.0;
  d->qpos[1] = std::numbers::pi / 2;
  for (int j = 0; j < 2; ++j) {
    d->qvel[j] = rng.Uniform(-kReacherVelocityNoise, kReacherVelocityNoise);
  }
}

void Reacher::Features(std::span<const double> /*control*/,
                       std::span<double> phi) {
  // mj_step leaves the positions of the new state without kinematics (it
  // computes them at the start of the next step), so φ(s, a, s') needs them
  mj_kinematics(&model(), mutable_data());

  // φ_i = 1 − 4‖tip_xy − target_i‖
  const mjtNum* tip = data().site_xpos + 3 * tip_site_;
  for (int i = 0; i < kReacherFeatures; ++i) {
    const double dx = tip[0] - kReacherTargets[i][0];
    const double dy = tip[1] - kReacherTargets[i][1];
    phi[i] = 1.0 - 4.0 * std::sqrt(dx * dx + dy * dy);
  }
}

void Reacher::WriteObservation(std::span<float> x) const {
  // cos θ, sin θ, 0.1 θ̇
  const mjData& d = data();
  x[0] = static_cast<float>(std::cos(d.qpos[0]));
  x[1] = static_cast<float>(std::cos(d.qpos[1]));
  x[2] = static_cast<float>(std::sin(d.qpos[0]));
  x[3] = static_cast<float>(std::sin(d.qpos[1]));
  x[4] = static_cast<float>(0.1 * d.qvel[0]);
  x[5] = static_cast<float>(0.1 * d.qvel[1]);
}

}  // namespace dsf
