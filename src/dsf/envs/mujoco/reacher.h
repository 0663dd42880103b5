// Reacher (docs/design.md §4.2; MO-Gymnasium's mo-reacher on Gymnasium's
// reacher.xml): a planar 2-link arm and four fixed targets.
//
// Physics: models/reacher.xml (timestep 0.01, RK4, gear 200), frame_skip 2,
// so one step is 0.02 s of simulated time.
// Observation [6]: cos θ0, cos θ1, sin θ0, sin θ1, 0.1·θ̇0, 0.1·θ̇1.
// Actions [9]: ActionDiscretizer::Grid(2, 3), the controls {−1, 0, 1}² in
// grid order (action 4 is (0, 0)).
// Features [4]: φ_i = 1 − 4‖tip_xy − target_i‖ after the step, with the
// fingertip the "fingertip" site and the targets kReacherTargets. The tip is
// at most 0.21 from the shoulder, so every φ_i lies in [1 − 4·0.35, 1] =
// [−0.4, 1].
// Episodes: reset to θ = (0, π/2) exactly with θ̇ ~ U(±0.005) per joint;
// never terminate; truncate after 50 steps. γ = 0.9.
#ifndef DSF_ENVS_MUJOCO_REACHER_H_
#define DSF_ENVS_MUJOCO_REACHER_H_

#include <array>
#include <memory>
#include <span>
#include <string>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/envs/action_discretizer.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_model.h"

namespace dsf {

inline constexpr int kReacherObsDim = 6;
inline constexpr int kReacherFeatures = 4;
inline constexpr int kReacherMaxSteps = 50;
inline constexpr int kReacherFrameSkip = 2;
inline constexpr double kReacherGamma = 0.9;
inline constexpr double kReacherVelocityNoise = 0.005;
// The targets of φ_0..φ_3 in the xy plane (MO-Gymnasium's order).
inline constexpr std::array<std::array<double, 2>, kReacherFeatures>
    kReacherTargets = {{{0.14, 0.0}, {-0.14, 0.0}, {0.0, 0.14}, {0.0, -0.14}}};

class Reacher : public Environment {
 public:
  // Loads reacher.xml from ModelsDir() (shared with every other Reacher of
  // the process). `name` becomes Spec().name. Errors: the model file is
  // missing or does not compile, or it lacks the joints, actuators or the
  // fingertip site this environment reads.
  static StatusOr<std::unique_ptr<Reacher>> Make(std::string name = "reacher");

  const EnvSpec& Spec() const override { return spec_; }
  // Draws one generator from rng (rng.Split()) for the episode's noise.
  void Reset(Rng& rng, TimeStep* out) override;
  // Allocates nothing once out's vectors have their sizes (any Reset or
  // Step has filled them). Aborts with MuJoCo's message on a MuJoCo error or
  // warning.
  void Step(int action, TimeStep* out) override;
  std::span<const double> ControlOf(int action) const override;

  // The simulation, for tests and tools that inspect the physics.
  const mjModel& model() const { return *model_; }
  const mjData& data() const { return *data_; }

 private:
  Reacher(std::string name, std::shared_ptr<const mjModel> model,
          ActionDiscretizer actions, int tip_site);
  // obs and φ of the current mjData
  void Observe(TimeStep* out) const;

  EnvSpec spec_;
  std::shared_ptr<const mjModel> model_;
  MjDataPtr data_;
  ActionDiscretizer actions_;
  int tip_site_;         // the "fingertip" site's id
  Rng rng_{0};           // the episode's generator, from Reset's rng
  int t_ = 0;            // steps taken in this episode
  bool active_ = false;  // Reset was called and the episode has not ended
};

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_REACHER_H_
