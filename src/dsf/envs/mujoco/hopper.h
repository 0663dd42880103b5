// DiscreteHopper: Gymnasium's Hopper v4 with a discrete action grid and the
// three reward features of MO-Gymnasium's mo-hopper (docs/design.md §4.2).
//
// Physics: models/hopper.xml (Gymnasium's geometry, RK4, timestep 0.002),
// frame_skip 4, so one step lasts dt = 0.008 s. An action is an index into
// ActionDiscretizer::Grid(3, levels): one control in [−1, 1] per motor
// (thigh, leg, foot), held for the frame_skip substeps.
//
// Observation (11): qpos[1:] (z, angle, thigh, leg, foot), then
// clip(qvel, ±10) (all six velocities), as Gymnasium's.
//
// Features (d = 3), computed after the step, with x = qpos[0] (the torso's
// slide along x), z = qpos[1] (the torso's height) and a the control vector:
//   φ = [(x' − x)/dt, 10·(z' − z0), −Σ a²] + h·(1, 1, 1)
// where z0 = 1.25 is the model's initial torso height (qpos0[1], before the
// reset noise, as MO-Gymnasium's init_qpos[1]) and h = 1 when the state
// after the step is healthy, else 0. Adding h to every feature puts the full
// survival bonus into wᵀφ for any w on the simplex. Unlike Gymnasium (whose
// healthy_reward is also paid on the terminating step), the step that makes
// the hopper unhealthy pays no bonus.
//
// Healthy: z > 0.7, |angle| < 0.2 (angle = qpos[2]) and every entry of
// qpos[2:] and qvel strictly inside (−100, 100). An unhealthy state
// terminates the episode; otherwise the 1000th step truncates. γ = 0.99.
//
// Reset: qpos = qpos0 + U(±0.005) per entry, then qvel = U(±0.005) per
// entry, drawn from the episode's generator rng.Split().
//
// Episodes, stepping and the action grid are MujocoEnv's (mujoco_env.h); a
// Step does not allocate once its TimeStep's vectors have their sizes.
#ifndef DSF_ENVS_MUJOCO_HOPPER_H_
#define DSF_ENVS_MUJOCO_HOPPER_H_

#include <memory>
#include <span>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_env.h"

namespace dsf {

struct HopperConfig {
  // control values per motor, evenly spaced in [−1, 1]; levels³ actions
  // (3 → 27, the default; 21 → 9261, the paper's "21 values" per joint)
  int levels = 3;
};

inline constexpr int kHopperFrameSkip = 4;
inline constexpr int kHopperMaxSteps = 1000;
inline constexpr double kHopperGamma = 0.99;
inline constexpr double kHopperResetNoise = 0.005;
inline constexpr double kHopperMinZ = 0.7;
inline constexpr double kHopperMaxAngle = 0.2;
inline constexpr double kHopperMaxState = 100.0;
inline constexpr double kHopperMaxObsVelocity = 10.0;

class Hopper final : public MujocoEnv {
 public:
  // Errors: levels < 2 (or too many actions), hopper.xml missing or invalid.
  static StatusOr<std::unique_ptr<Hopper>> Make(const HopperConfig& config,
                                                std::string name = "hopper");

  // The model's initial torso height z0 (qpos0[1]).
  double z0() const { return model().qpos0[1]; }
  // Whether the current state is healthy (see above).
  bool IsHealthy() const;

 private:
  Hopper(std::string name, Parts parts);
  void Features(std::span<const double> control,
                std::span<double> phi) override;
  bool Terminated() const override { return !IsHealthy(); }
  void WriteObservation(std::span<float> x) const override;
};

// The registry's factory: a Hopper as an Environment.
StatusOr<std::unique_ptr<Environment>> MakeHopper(const HopperConfig& config,
                                                  std::string name = "hopper");

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_HOPPER_H_
