// DiscreteSwimmer: Gymnasium's Swimmer v4 with a discrete action grid and
// six reward features (docs/design.md §4.2).
//
// Physics: models/swimmer.xml (Gymnasium's geometry, viscosity 0.1, RK4,
// timestep 0.01), frame_skip 4, so one step lasts dt = 0.04 s. An action is
// an index into ActionDiscretizer::Grid(2, levels): one control in [−1, 1]
// per rotor, held for the frame_skip substeps.
//
// Observation (8): qpos[2:] (body angle, two rotor angles), then qvel (all
// five velocities, unclipped), as Gymnasium's.
//
// Features (d = 6), computed after the step. The tracked point is the torso
// origin, whose planar position is the root slides (x, y) = (qpos[0],
// qpos[1]) (Gymnasium's xy_position; the body hinge turns about it):
//   φ = [Δx/dt, −Σ a², Δx, Δy, ẋ', ẏ']
// with Δx = x' − x, Δy = y' − y the point's displacement over the step,
// ẋ' = qvel[0], ẏ' = qvel[1] the root slides' velocities after the step and
// a the control vector. φ_0 is Gymnasium's x_velocity and φ_1 its control
// cost without the weight; φ_0 · dt = φ_2 up to rounding.
//
// Never terminates; the 1000th step truncates. γ = 0.99.
//
// Reset: qpos = qpos0 + U(±0.1) per entry, then qvel = U(±0.1) per entry,
// drawn from the episode's generator rng.Split().
//
// Episodes, stepping and the action grid are MujocoEnv's (mujoco_env.h); a
// Step does not allocate once its TimeStep's vectors have their sizes.
#ifndef DSF_ENVS_MUJOCO_SWIMMER_H_
#define DSF_ENVS_MUJOCO_SWIMMER_H_

#include <memory>
#include <span>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_env.h"

namespace dsf {

struct SwimmerConfig {
  // control values per rotor, evenly spaced in [−1, 1]; levels² actions
  // (7 → 49, the paper's)
  int levels = 7;
};

inline constexpr int kSwimmerFrameSkip = 4;
inline constexpr int kSwimmerMaxSteps = 1000;
inline constexpr double kSwimmerGamma = 0.99;
inline constexpr double kSwimmerResetNoise = 0.1;

class Swimmer final : public MujocoEnv {
 public:
  // Errors: levels < 2 (or too many actions), swimmer.xml missing or
  // invalid.
  static StatusOr<std::unique_ptr<Swimmer>> Make(const SwimmerConfig& config,
                                                 std::string name = "swimmer");

 private:
  Swimmer(std::string name, Parts parts);
  void Features(std::span<const double> control,
                std::span<double> phi) override;
  void WriteObservation(std::span<float> x) const override;
};

// The registry's factory: a Swimmer as an Environment.
StatusOr<std::unique_ptr<Environment>> MakeSwimmer(
    const SwimmerConfig& config, std::string name = "swimmer");

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_SWIMMER_H_
