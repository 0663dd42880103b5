#include "dsf/envs/mujoco/hopper.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <span>
#include <string>
#include <utility>

namespace dsf {
namespace {

constexpr int kHopperNq = 6;
constexpr int kHopperNu = 3;
constexpr int kHopperFeatures = 3;

}  // namespace

StatusOr<std::unique_ptr<Hopper>> Hopper::Make(const HopperConfig& config,
                                               std::string name) {
  if (config.levels < 2) {
    return Status::InvalidArgument(
        "hopper: levels must be at least 2 (got " +
        std::to_string(config.levels) +
        "); it is the number of control values per motor in [-1, 1]");
  }
  DSF_ASSIGN_OR_RETURN(ActionDiscretizer actions,
                       ActionDiscretizer::Grid(kHopperNu, config.levels));
  DSF_ASSIGN_OR_RETURN(std::shared_ptr<const mjModel> model,
                       LoadModel("hopper.xml"));
  if (model->nq != kHopperNq || model->nv != kHopperNq ||
      model->nu != kHopperNu) {
    return Status::InvalidArgument(
        "hopper.xml must have 6 joints (rootx, rootz, rooty, thigh, leg, "
        "foot) and 3 motors; got nq=" +
        std::to_string(model->nq) + ", nu=" + std::to_string(model->nu));
  }
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = (kHopperNq - 1) + kHopperNq;
  spec.num_actions = actions.size();
  spec.feature_dim = kHopperFeatures;
  spec.max_steps = kHopperMaxSteps;
  spec.gamma = kHopperGamma;
  return std::unique_ptr<Hopper>(
      new Hopper(std::move(model), std::move(actions), std::move(spec)));
}

Hopper::Hopper(std::shared_ptr<const mjModel> model, ActionDiscretizer actions,
               EnvSpec spec)
    : model_(std::move(model)),
      data_(MakeData(*model_)),
      actions_(std::move(actions)),
      spec_(std::move(spec)),
      dt_(kHopperFrameSkip * model_->opt.timestep) {}

bool Hopper::IsHealthy() const {
  const mjData& d = *data_;
  for (int i = 2; i < model_->nq; ++i) {
    if (!(std::abs(d.qpos[i]) < kHopperMaxState)) return false;
  }
  for (int i = 0; i < model_->nv; ++i) {
    if (!(std::abs(d.qvel[i]) < kHopperMaxState)) return false;
  }
  return d.qpos[1] > kHopperMinZ && std::abs(d.qpos[2]) < kHopperMaxAngle;
}

void Hopper::WriteObservation(TimeStep* out) const {
  // qpos[1:], then clip(qvel, ±10)
  out->obs.x.resize(spec_.obs_dim);
  out->obs.state = -1;
  float* x = out->obs.x.data();
  for (int i = 1; i < model_->nq; ++i)
    *x++ = static_cast<float>(data_->qpos[i]);
  for (int i = 0; i < model_->nv; ++i) {
    *x++ = static_cast<float>(std::clamp(data_->qvel[i], -kHopperMaxObsVelocity,
                                         kHopperMaxObsVelocity));
  }
}

void Hopper::Reset(Rng& rng, TimeStep* out) {
  rng_ = rng.Split();
  mjData* d = data_.get();
  mj_resetData(model_.get(), d);

  // Gymnasium's reset noise: qpos0 + U(±0.005), then qvel U(±0.005)
  for (int i = 0; i < model_->nq; ++i) {
    d->qpos[i] =
        model_->qpos0[i] + rng_.Uniform(-kHopperResetNoise, kHopperResetNoise);
  }
  for (int i = 0; i < model_->nv; ++i) {
    d->qvel[i] = rng_.Uniform(-kHopperResetNoise, kHopperResetNoise);
  }
  ForwardOrDie(*model_, d, "hopper reset");

  WriteObservation(out);
  out->phi.assign(spec_.feature_dim, 0.0);
  out->terminated = false;
  out->truncated = false;
  steps_ = 0;
  ended_ = false;
}

void Hopper::Step(int action, TimeStep* out) {
  DSF_CHECK_MSG(!ended_, "Step after the episode ended; call Reset");
  DSF_CHECK_GE(action, 0);
  DSF_CHECK_LT(action, spec_.num_actions);
  mjData* d = data_.get();

  // hold the controls for frame_skip substeps
  const std::span<const double> control = actions_.Control(action);
  const double x_before = d->qpos[0];
  StepFramesOrDie(*model_, d, control, kHopperFrameSkip, "hopper step");

  // φ = [x-velocity, 10·(z − z0), −Σa²] + h·1 (MO-Gymnasium's mo-hopper)
  double energy = 0.0;
  for (double a : control) energy += a * a;
  const bool healthy = IsHealthy();
  const double h = healthy ? 1.0 : 0.0;
  out->phi.resize(kHopperFeatures);
  out->phi[0] = (d->qpos[0] - x_before) / dt_ + h;
  out->phi[1] = 10.0 * (d->qpos[1] - z0()) + h;
  out->phi[2] = -energy + h;

  // unhealthy terminates; otherwise the step limit truncates
  WriteObservation(out);
  ++steps_;
  out->terminated = !healthy;
  out->truncated = healthy && steps_ == spec_.max_steps;
  ended_ = out->terminated || out->truncated;
}

StatusOr<std::unique_ptr<Environment>> MakeHopper(const HopperConfig& config,
                                                  std::string name) {
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<Hopper> env,
                       Hopper::Make(config, std::move(name)));
  return std::unique_ptr<Environment>(std::move(env));
}

}  // namespace dsf
