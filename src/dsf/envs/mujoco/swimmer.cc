#include "dsf/envs/mujoco/swimmer.h"

#include <algorithm>
#include <exception>
#include <span>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr int kSwimmerNq = 5;
constexpr int kSwimmerNu = 2;
constexpr int kSwimmerFeatures = 6;

}  // namespace

StatusOr<std::unique_ptr<Swimmer>> Swimmer::Make(const SwimmerConfig& config,
                                                 std::string name) {
  if (config.levels < 2) {
    return Status::InvalidArgument(
        "swimmer: levels must be at least 2 (got " +
        std::to_string(config.levels) +
        "); it is the number of control values per rotor in [-1, 1]");
  }
  DSF_ASSIGN_OR_RETURN(ActionDiscretizer actions,
                       ActionDiscretizer::Grid(kSwimmerNu, config.levels));
  DSF_ASSIGN_OR_RETURN(std::shared_ptr<const mjModel> model,
                       LoadModel("swimmer.xml"));
  if (model->nq != kSwimmerNq || model->nv != kSwimmerNq ||
      model->nu != kSwimmerNu) {
    return Status::InvalidArgument(
        "swimmer.xml must have 5 joints (slider1, slider2, free_body_rot, "
        "motor1_rot, motor2_rot) and 2 motors; got nq=" +
        std::to_string(model->nq) + ", nu=" + std::to_string(model->nu));
  }
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = (kSwimmerNq - 2) + kSwimmerNq;
  spec.num_actions = actions.size();
  spec.feature_dim = kSwimmerFeatures;
  spec.max_steps = kSwimmerMaxSteps;
  spec.gamma = kSwimmerGamma;
  return std::unique_ptr<Swimmer>(
      new Swimmer(std::move(model), std::move(actions), std::move(spec)));
}

Swimmer::Swimmer(std::shared_ptr<const mjModel> model,
                 ActionDiscretizer actions, EnvSpec spec)
    : model_(std::move(model)),
      data_(MakeData(*model_)),
      actions_(std::move(actions)),
      spec_(std::move(spec)),
      dt_(kSwimmerFrameSkip * model_->opt.timestep) {}

void Swimmer::WriteObservation(TimeStep* out) const {
  // qpos[2:], then qvel
  out->obs.x.resize(spec_.obs_dim);
  out->obs.state = -1;
  float* x = out->obs.x.data();
  for (int i = 2; i < model_->nq; ++i)
    *x++ = static_cast<float>(data_->qpos[i]);
  for (int i = 0; i < model_->nv; ++i)
    *x++ = static_cast<float>(data_->qvel[i]);
}

void Swimmer::Reset(Rng& rng, TimeStep* out) {
  rng_ = rng.Split();
  mjData* d = data_.get();
  mj_resetData(model_.get(), d);

  // Gymnasium's reset noise: qpos0 + U(±0.1), then qvel U(±0.1)
  for (int i = 0; i < model_->nq; ++i) {
    d->qpos[i] = model_->qpos0[i] +
                 rng_.Uniform(-kSwimmerResetNoise, kSwimmerResetNoise);
  }
  for (int i = 0; i < model_->nv; ++i) {
    d->qvel[i] = rng_.Uniform(-kSwimmerResetNoise, kSwimmerResetNoise);
  }
  ForwardOrDie(*model_, d, "swimmer reset");

  WriteObservation(out);
  out->phi.assign(spec_.feature_dim, 0.0);
  out->terminated = false;
  out->truncated = false;
  steps_ = 0;
  ended_ = false;
}

void Swimmer::Step(int action, TimeStep* out) {
  DSF_CHECK_MSG(!ended_, "Step after the episode ended; call Reset");
  DSF_CHECK_GE(action, 0);
  DSF_CHECK_LT(action, spec_.num_actions);
  mjData* d = data_.get();

  // hold the controls for frame_skip substeps
  const std::span<const double> control = actions_.Control(action);
  const double x_before = d->qpos[0];
  const double y_before = d->qpos[1];
  StepFramesOrDie(*model_, d, control, kSwimmerFrameSkip, "swimmer step");

  // φ = [Δx/dt, −Σa², Δx, Δy, ẋ', ẏ'] of the torso origin (root slides)
  double energy = 0.0;
  for (double a : control) energy += a * a;
  const double dx = d->qpos[0] - x_before;
  const double dy = d->qpos[1] - y_before;
  out->phi.resize(kSwimmerFeatures);
  out->phi[0] = dx / dt_;
  out->phi[1] = -energy;
  out->phi[2] = dx;
  out->phi[3] = dy;
  out->phi[4] = d->qvel[0];
  out->phi[5] = d->qvel[1];

  // never terminates; the step limit truncates
  WriteObservation(out);
  ++steps_;
  out->terminated = false;
  out->truncated = steps_ == spec_.max_steps;
  ended_ = out->truncated;
}

StatusOr<std::unique_ptr<Environment>> MakeSwimmer(const SwimmerConfig& config,
                                                   std::string name) {
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<Swimmer> env,
                       Swimmer::Make(config, std::move(name)));
  return std::unique_ptr<Environment>(std::move(env));
}

}  // namespace dsf
