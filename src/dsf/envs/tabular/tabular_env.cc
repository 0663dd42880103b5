#include "dsf/envs/tabular/tabular_env.h"

#include <algorithm>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {

StateEncoder OneHotEncoder() {
  return [](int state, std::span<float> x) {
    std::fill(x.begin(), x.end(), 0.0f);
    x[state] = 1.0f;
  };
}

TabularEnv::TabularEnv(std::shared_ptr<const TabularModel> model, EnvSpec spec,
                       StateEncoder encoder)
    : model_(std::move(model)),
      spec_(std::move(spec)),
      encoder_(std::move(encoder)) {
  DSF_CHECK(model_ != nullptr);
  DSF_CHECK(encoder_ != nullptr);
  const Status valid = model_->Validate();
  DSF_CHECK_MSG(valid.ok(), valid.message());
  DSF_CHECK_EQ(spec_.num_states, model_->num_states);
  DSF_CHECK_EQ(spec_.num_actions, model_->num_actions);
  DSF_CHECK_EQ(spec_.feature_dim, model_->feature_dim);
  DSF_CHECK_GT(spec_.obs_dim, 0);
  DSF_CHECK_GT(spec_.max_steps, 0);

  // the start distribution's support, so Reset costs O(log support), not O(S)
  double acc = 0.0;
  for (int s = 0; s < model_->num_states; ++s) {
    if (model_->initial[s] <= 0.0) continue;
    acc += model_->initial[s];
    start_states_.push_back(s);
    start_cumsum_.push_back(acc);
  }
}

void TabularEnv::Reset(Rng& rng, TimeStep* out) {
  rng_ = rng.Split();
  int start = start_states_.front();
  if (start_states_.size() > 1) {
    // the last support state absorbs rounding of the cumulative sum
    const double u = rng_.Uniform() * start_cumsum_.back();
    const auto it =
        std::upper_bound(start_cumsum_.begin(), start_cumsum_.end(), u);
    const size_t i =
        std::min<size_t>(it - start_cumsum_.begin(), start_states_.size() - 1);
    start = start_states_[i];
  }
  state_ = start;
  steps_ = 0;
  ended_ = false;
  WriteObservation(state_, out);
  out->phi.assign(spec_.feature_dim, 0.0);
  out->terminated = false;
  out->truncated = false;
}

void TabularEnv::Step(int action, TimeStep* out) {
  DSF_CHECK_MSG(!ended_, "Step after the episode ended; call Reset first");
  DSF_CHECK_GE(action, 0);
  DSF_CHECK_LT(action, spec_.num_actions);

  // one outcome of (s, a), its features and flags
  const TabularModel& m = *model_;
  const int o = SampleOutcome(m, state_, action, rng_);
  const std::span<const double> phi = m.Phi(o);
  out->phi.resize(phi.size());
  std::copy(phi.begin(), phi.end(), out->phi.begin());
  state_ = m.next[o];
  ++steps_;
  out->terminated = m.terminal[o] != 0;
  out->truncated = !out->terminated && steps_ >= spec_.max_steps;
  ended_ = out->terminated || out->truncated;
  WriteObservation(state_, out);
}

void TabularEnv::Observe(int state, Observation* out) const {
  DSF_CHECK_GE(state, 0);
  DSF_CHECK_LT(state, spec_.num_states);
  out->x.resize(spec_.obs_dim);
  out->state = state;
  encoder_(state, std::span<float>(out->x));
}

void TabularEnv::WriteObservation(int state, TimeStep* out) const {
  Observe(state, &out->obs);
}

}  // namespace dsf
