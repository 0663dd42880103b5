#include "dsf/envs/mujoco/swimmer.h"

#include <span>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr int kSwimmerNq = 5;

constexpr MujocoEnvDef kSwimmerDef{
    .who = "swimmer",
    .file = "swimmer.xml",
    .nq = kSwimmerNq,
    .nv = kSwimmerNq,
    .nu = 2,
    .layout =
        "5 joints (slider1, slider2, free_body_rot, motor1_rot, motor2_rot) "
        "and 2 motors",
    .actuator = "rotor",
    .frame_skip = kSwimmerFrameSkip,
    .obs_dim = (kSwimmerNq - 2) + kSwimmerNq,
    .feature_dim = 6,
    .max_steps = kSwimmerMaxSteps,
    .gamma = kSwimmerGamma,
    .reset_noise = kSwimmerResetNoise,
};

}  // namespace

StatusOr<std::unique_ptr<Swimmer>> Swimmer::Make(const SwimmerConfig& config,
                                                 std::string name) {
  DSF_ASSIGN_OR_RETURN(Parts parts, LoadParts(kSwimmerDef, config.levels));
  return std::unique_ptr<Swimmer>(
      new Swimmer(std::move(name), std::move(parts)));
}

Swimmer::Swimmer(std::string name, Parts parts)
    : MujocoEnv(kSwimmerDef, std::move(name), std::move(parts)) {}

void Swimmer::Features(std::span<const double> control,
                       std::span<double> phi) {
  // φ = [Δx/dt, −Σa², Δx, Δy, ẋ', ẏ'] of the torso origin (root slides)
  const mjData& d = data();
  double energy = 0.0;
  for (double a : control) energy += a * a;
  const double dx = d.qpos[0] - qpos_before()[0];
  const double dy = d.qpos[1] - qpos_before()[1];
  phi[0] = dx / dt();
  phi[1] = -energy;
  phi[2] = dx;
  phi[3] = dy;
  phi[4] = d.qvel[0];
  phi[5] = d.qvel[1];
}

void Swimmer::WriteObservation(std::span<float> x) const {
  // qpos[2:], then qvel
  const mjData& d = data();
  float* out = x.data();
  for (int i = 2; i < model().nq; ++i) *out++ = static_cast<float>(d.qpos[i]);
  for (int i = 0; i < model().nv; ++i) *out++ = static_cast<float>(d.qvel[i]);
}

StatusOr<std::unique_ptr<Environment>> MakeSwimmer(const SwimmerConfig& config,
                                                   std::string name) {
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<Swimmer> env,
                       Swimmer::Make(config, std::move(name)));
  return std::unique_ptr<Environment>(std::move(env));
}

}  // namespace dsf
