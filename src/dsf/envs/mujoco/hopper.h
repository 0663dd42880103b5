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
#ifndef DSF_ENVS_MUJOCO_HOPPER_H_
#define DSF_ENVS_MUJOCO_HOPPER_H_

#include <memory>
#include <span>
#include <string>

#include "dsf/core/status.h"
#include "dsf/envs/action_discretizer.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_model.h"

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

class Hopper final : public Environment {
 public:
  // Errors: levels < 2 (or too many actions), hopper.xml missing or invalid.
  static StatusOr<std::unique_ptr<Hopper>> Make(const HopperConfig& config,
                                                std::string name = "hopper");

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
  // The model's initial torso height z0 (qpos0[1]).
  double z0() const { return model_->qpos0[1]; }
  // Whether the current state is healthy (see above).
  bool IsHealthy() const;

 private:
  Hopper(std::shared_ptr<const mjModel> model, ActionDiscretizer actions,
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

// The registry's factory: a Hopper as an Environment.
StatusOr<std::unique_ptr<Environment>> MakeHopper(const HopperConfig& config,
                                                  std::string name = "hopper");

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_HOPPER_H_
