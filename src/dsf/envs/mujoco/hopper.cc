#include "dsf/envs/mujoco/hopper.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr int kHopperNq = 6;
constexpr int kHopperNu = 3;

constexpr MujocoEnvDef kHopperDef{
    .who = "hopper",
    .file = "hopper.xml",
    .nq = kHopperNq,
    .nv = kHopperNq,
    .nu = kHopperNu,
    .layout = "6 joints (rootx, rootz, rooty, thigh, leg, foot) and 3 motors",
    .actuator = "motor",
    .frame_skip = kHopperFrameSkip,
    .obs_dim = (kHopperNq - 1) + kHopperNq,
    .feature_dim = 3,
    .max_steps = kHopperMaxSteps,
    .gamma = kHopperGamma,
    .reset_noise = kHopperResetNoise,
};

}  // namespace

StatusOr<std::unique_ptr<Hopper>> Hopper::Make(const HopperConfig& config,
                                               std::string name) {
  DSF_ASSIGN_OR_RETURN(Parts parts, LoadParts(kHopperDef, config.levels));
  return std::unique_ptr<Hopper>(new Hopper(std::move(name), std::move(parts)));
}

Hopper::Hopper(std::string name, Parts parts)
    : MujocoEnv(kHopperDef, std::move(name), std::move(parts)) {}

bool Hopper::IsHealthy() const {
  const mjData& d = data();
  for (int i = 2; i < model().nq; ++i) {
    if (!(std::abs(d.qpos[i]) < kHopperMaxState)) return false;
  }
  for (int i = 0; i < model().nv; ++i) {
    if (!(std::abs(d.qvel[i]) < kHopperMaxState)) return false;
  }
  return d.qpos[1] > kHopperMinZ && std::abs(d.qpos[2]) < kHopperMaxAngle;
}

void Hopper::Features(std::span<const double> control, std::span<double> phi) {
  // φ = [x-velocity, 10·(z − z0), −Σa²] + h·1 (MO-Gymnasium's mo-hopper)
  const mjData& d = data();
  double energy = 0.0;
  for (double a : control) energy += a * a;
  const double h = IsHealthy() ? 1.0 : 0.0;
  phi[0] = (d.qpos[0] - qpos_before()[0]) / dt() + h;
  phi[1] = 10.0 * (d.qpos[1] - z0()) + h;
  phi[2] = -energy + h;
}

void Hopper::WriteObservation(std::span<float> x) const {
  // qpos[1:], then clip(qvel, ±10)
  const mjData& d = data();
  float* out = x.data();
  for (int i = 1; i < model().nq; ++i) *out++ = static_cast<float>(d.qpos[i]);
  for (int i = 0; i < model().nv; ++i) {
    *out++ = static_cast<float>(
        std::clamp(d.qvel[i], -kHopperMaxObsVelocity, kHopperMaxObsVelocity));
  }
}

StatusOr<std::unique_ptr<Environment>> MakeHopper(const HopperConfig& config,
                                                  std::string name) {
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<Hopper> env,
                       Hopper::Make(config, std::move(name)));
  return std::unique_ptr<Environment>(std::move(env));
}

}  // namespace dsf
