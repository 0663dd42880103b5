#include "dsf/envs/mujoco/mujoco_env.h"

#include <algorithm>
#include <string>
#include <utility>

namespace dsf {

StatusOr<MujocoEnv::Parts> MujocoEnv::LoadParts(const MujocoEnvDef& def,
                                                int levels) {
  if (levels < 2) {
    return Status::InvalidArgument(
        std::string(def.who) + ": levels must be at least 2 (got " +
        std::to_string(levels) + "); it is the number of control values per " +
        def.actuator + " in [-1, 1]");
  }
  DSF_ASSIGN_OR_RETURN(ActionDiscretizer actions,
                       ActionDiscretizer::Grid(def.nu, levels));
  DSF_ASSIGN_OR_RETURN(std::shared_ptr<const mjModel> model,
                       LoadModel(def.file));
  if (model->nq != def.nq || model->nv != def.nv || model->nu != def.nu) {
    return Status::InvalidArgument(
        std::string(def.file) + " must have " + def.layout + "; got nq=" +
        std::to_string(model->nq) + ", nv=" + std::to_string(model->nv) +
        ", nu=" + std::to_string(model->nu));
  }
  return Parts{std::move(model), std::move(actions)};
}

MujocoEnv::MujocoEnv(const MujocoEnvDef& def, std::string name, Parts parts)
    : def_(def),
      reset_who_(std::string(def.who) + " reset"),
      step_who_(std::string(def.who) + " step"),
      model_(std::move(parts.model)),
      data_(MakeData(*model_)),
      actions_(std::move(parts.actions)),
      dt_(def.frame_skip * model_->opt.timestep),
      qpos_before_(model_->nq) {
  spec_.name = std::move(name);
  spec_.obs_dim = def.obs_dim;
  spec_.num_actions = actions_.size();
  spec_.feature_dim = def.feature_dim;
  spec_.max_steps = def.max_steps;
  spec_.gamma = def.gamma;
}

void MujocoEnv::ResetState(Rng& rng, mjData* d) {
  // Gymnasium's reset noise: qpos0 + U(±noise), then qvel U(±noise)
  const double noise = def_.reset_noise;
  for (int i = 0; i < model_->nq; ++i) {
    d->qpos[i] = model_->qpos0[i] + rng.Uniform(-noise, noise);
  }
  for (int i = 0; i < model_->nv; ++i) d->qvel[i] = rng.Uniform(-noise, noise);
}

void MujocoEnv::Observe(TimeStep* out) const {
  out->obs.x.resize(spec_.obs_dim);
  out->obs.state = -1;
  WriteObservation(out->obs.x);
}

void MujocoEnv::Reset(Rng& rng, TimeStep* out) {
  rng_ = rng.Split();
  mjData* d = data_.get();
  mj_resetData(model_.get(), d);
  ResetState(rng_, d);
  ForwardOrDie(*model_, d, reset_who_.c_str());

  Observe(out);
  out->phi.assign(spec_.feature_dim, 0.0);
  out->terminated = false;
  out->truncated = false;
  steps_ = 0;
  ended_ = false;
}

void MujocoEnv::Step(int action, TimeStep* out) {
  DSF_CHECK_MSG(!ended_, "Step without Reset or after the episode ended");
  DSF_CHECK_GE(action, 0);
  DSF_CHECK_LT(action, spec_.num_actions);
  mjData* d = data_.get();

  // hold the action's controls for frame_skip substeps
  std::copy(d->qpos, d->qpos + model_->nq, qpos_before_.begin());
  const std::span<const double> control = actions_.Control(action);
  StepFramesOrDie(*model_, d, control, def_.frame_skip, step_who_.c_str());

  // φ and the observation of the state after the step; a terminal state
  // terminates, otherwise the step limit truncates
  out->phi.resize(spec_.feature_dim);
  Features(control, out->phi);
  const bool terminated = Terminated();
  Observe(out);
  ++steps_;
  out->terminated = terminated;
  out->truncated = !terminated && steps_ == spec_.max_steps;
  ended_ = out->terminated || out->truncated;
}

}  // namespace dsf
