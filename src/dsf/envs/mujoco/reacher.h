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
//
// Episodes, stepping and the action grid are MujocoEnv's (mujoco_env.h); a
// Step does not allocate once its TimeStep's vectors have their sizes.
#ifndef DSF_ENVS_MUJOCO_REACHER_H_
#define DSF_ENVS_MUJOCO_REACHER_H_

#include <array>
#include <memory>
#include <span>
#include <string>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/envs/mujoco/mujoco_env.h"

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

class Reacher final : public MujocoEnv {
 public:
  // Loads reacher.xml from ModelsDir() (shared with every other Reacher of
  // the process). `name` becomes Spec().name. Errors: the model file is
  // missing or does not compile, or it lacks the joints, actuators or the
  // fingertip site this environment reads.
  static StatusOr<std::unique_ptr<Reacher>> Make(std::string name = "reacher");

 private:
  Reacher(std::string name, Parts parts, int tip_site);
  void ResetState(Rng& rng, mjData* d) override;
  void Features(std::span<const double> control,
                std::span<double> phi) override;
  void WriteObservation(std::span<float> x) const override;

  int tip_site_;  // the "fingertip" site's id
};

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_REACHER_H_
