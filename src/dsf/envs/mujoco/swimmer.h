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
#ifndef DSF_ENVS_MUJOCO_SWIMMER_H_
#define DSF_ENVS_MUJOCO_SWIMMER_H_

#include <memory>
#include <span>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/action_discretizer.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_model.h"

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

class Swimmer final : public Environment {
 public:
  // Errors: levels < 2 (or too many actions), swimmer.xml missing or
  // invalid.
  static StatusOr<std::unique_ptr<Swimmer>> Make(const SwimmerConfig& config,
                                                 std::string name = "swimmer");

  const EnvSpec& Spec() const override { return spec_; }

  // Stores rng.Split() as the episode's generator (one draw from rng), then
  // resets the state with noise as above.
  void Reset(Rng& rng, TimeStep* out) override;

  // Holds the action's controls for frame_skip substeps, then writes the
  // observation, φ and the flags. Does not allocate once out's vectors have
  // their sizes. REQUIRES (checked): Reset was called, the episode has not
  // ended, 0 <= action < num_actions, and MuJoCo raised no error or warning
  // during the step (either aborts with MuJoCo's message).
  void Step(int action, TimeStep* out) override;

  // The control vector of an action: actions().Control(action).
  std::span<const double> ControlOf(int action) const override {
    return actions_.Control(action);
  }

  const ActionDiscretizer& actions() const { return actions_; }
  // The simulation state (tests and tools read qpos and qvel here).
  const mjModel& model() const { return *model_; }
  const mjData& data() const { return *data_; }
  // Seconds per step: frame_skip · timestep.
  double dt() const { return dt_; }

 private:
  Swimmer(std::shared_ptr<const mjModel> model, ActionDiscretizer actions,
          EnvSpec spec);
  void WriteObservation(TimeStep* out) const;

  std::shared_ptr<const mjModel> model_;
  MjDataPtr data_;
  ActionDiscretizer actions_;
  EnvSpec spec_;
  double dt_ = 0.0;
  Rng rng_{0};
  int steps_ = 0;
  bool ended_ = true;
};

// The registry's factory: a Swimmer as an Environment.
StatusOr<std::unique_ptr<Environment>> MakeSwimmer(
    const SwimmerConfig& config, std::string name = "swimmer");

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_SWIMMER_H_
