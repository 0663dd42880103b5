#include "dsf/envs/mujoco/reacher.h"

#include <cmath>
#include <exception>
#include <numbers>
#include <utility>

namespace dsf {

StatusOr<std::unique_ptr<Reacher>> Reacher::Make(std::string name) {
  DSF_ASSIGN_OR_RETURN(std::shared_ptr<const mjModel> model,
                       LoadModel("reacher.xml"));

  // the layout this environment reads: two hinges, two motors, the tip site
  if (model->nq != 2 || model->nv != 2 || model->nu != 2) {
    return Status::InvalidArgument(
        "reacher.xml must have 2 joints and 2 actuators (nq=" +
        std::to_string(model->nq) + ", nv=" + std::to_string(model->nv) +
        ", nu=" + std::to_string(model->nu) + ")");
  }
  const int tip_site = mj_name2id(model.get(), mjOBJ_SITE, "fingertip");
  if (tip_site < 0) {
    return Status::InvalidArgument("reacher.xml has no site 'fingertip'");
  }

  DSF_ASSIGN_OR_RETURN(ActionDiscretizer actions,
                       ActionDiscretizer::Grid(model->nu, 3));
  return std::unique_ptr<Reacher>(new Reacher(std::move(name), std::move(model),
                                              std::move(actions), tip_site));
}

Reacher::Reacher(std::string name, std::shared_ptr<const mjModel> model,
                 ActionDiscretizer actions, int tip_site)
    : model_(std::move(model)),
      data_(MakeData(*model_)),
      actions_(std::move(actions)),
      tip_site_(tip_site) {
  spec_.name = std::move(name);
  spec_.obs_dim = kReacherObsDim;
  spec_.num_actions = actions_.size();
  spec_.feature_dim = kReacherFeatures;
  spec_.max_steps = kReacherMaxSteps;
  spec_.gamma = kReacherGamma;
}

void Reacher::Reset(Rng& rng, TimeStep* out) {
  rng_ = rng.Split();
  mjData* d = data_.get();
  mj_resetData(model_.get(), d);

  // the arm at θ = (0, π/2), velocities U(±0.005)
  d->qpos[0] = 0.0;
  d->qpos[1] = std::numbers::pi / 2;
  for (int j = 0; j < 2; ++j) {
    d->qvel[j] = rng_.Uniform(-kReacherVelocityNoise, kReacherVelocityNoise);
  }
  ForwardOrDie(*model_, d, "reacher reset");

  t_ = 0;
  active_ = true;
  Observe(out);
  for (double& x : out->phi) x = 0.0;
  out->terminated = false;
  out->truncated = false;
}

void Reacher::Step(int action, TimeStep* out) {
  DSF_CHECK_MSG(active_,
                "reacher Step without Reset or after the episode ended");
  DSF_CHECK_GE(action, 0);
  DSF_CHECK_LT(action, spec_.num_actions);
  mjData* d = data_.get();

  // hold the action's control for frame_skip physics steps
  const std::span<const double> control = actions_.Control(action);
  StepFramesOrDie(*model_, d, control, kReacherFrameSkip, "reacher step");

  // mj_step leaves the positions of the new state without kinematics (it
  // computes them at the start of the next step), so φ(s, a, s') needs them
  mj_kinematics(model_.get(), d);

  ++t_;
  Observe(out);
  out->terminated = false;
  out->truncated = t_ >= kReacherMaxSteps;
  active_ = !out->truncated;
}

std::span<const double> Reacher::ControlOf(int action) const {
  return actions_.Control(action);
}

void Reacher::Observe(TimeStep* out) const {
  const mjData* d = data_.get();

  // [6] cos θ, sin θ, 0.1 θ̇
  out->obs.x.resize(kReacherObsDim);
  out->obs.state = -1;
  out->obs.x[0] = static_cast<float>(std::cos(d->qpos[0]));
  out->obs.x[1] = static_cast<float>(std::cos(d->qpos[1]));
  out->obs.x[2] = static_cast<float>(std::sin(d->qpos[0]));
  out->obs.x[3] = static_cast<float>(std::sin(d->qpos[1]));
  out->obs.x[4] = static_cast<float>(0.1 * d->qvel[0]);
  out->obs.x[5] = static_cast<float>(0.1 * d->qvel[1]);

  // [4] φ_i = 1 − 4‖tip_xy − target_i‖
  const mjtNum* tip = d->site_xpos + 3 * tip_site_;
  out->phi.resize(kReacherFeatures);
  for (int i = 0; i < kReacherFeatures; ++i) {
    const double dx = tip[0] - kReacherTargets[i][0];
    const double dy = tip[1] - kReacherTargets[i][1];
    out->phi[i] = 1.0 - 4.0 * std::sqrt(dx * dx + dy * dy);
  }
}

}  // namespace dsf
