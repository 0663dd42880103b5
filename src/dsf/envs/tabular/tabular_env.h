// TabularEnv: the Environment that plays a TabularModel.
//
// Every tabular environment (DeepSeaTreasure, FourRoom, random MDPs) is one
// of these: the model gives the dynamics, an encoder turns a state index into
// the observation vector. Learners and oracles therefore see the same MDP.
#ifndef DSF_ENVS_TABULAR_TABULAR_ENV_H_
#define DSF_ENVS_TABULAR_TABULAR_ENV_H_

#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

// Writes the observation of `state` into x ([obs_dim], every entry must be
// written). Called once per Reset and Step, so it must not allocate.
using StateEncoder = std::function<void(int state, std::span<float> x)>;

// The one-hot encoder: x[state] = 1 and every other entry 0 (obs_dim = S).
StateEncoder OneHotEncoder();

class TabularEnv final : public Environment {
 public:
  // REQUIRES: model->Validate() is OK; spec.num_states, num_actions and
  // feature_dim equal the model's; spec.obs_dim > 0; spec.max_steps > 0.
  TabularEnv(std::shared_ptr<const TabularModel> model, EnvSpec spec,
             StateEncoder encoder);

  const EnvSpec& Spec() const override { return spec_; }

  // Stores rng.Split() as the episode's generator (one draw from rng), then
  // draws the start state from model.initial.
  void Reset(Rng& rng, TimeStep* out) override;

  // Samples an outcome of (state, action) by its probability (no draw when
  // there is one), copies its φ, terminates if the outcome is terminal and
  // truncates when the step count reaches max_steps otherwise. Does not
  // allocate once out's vectors have their sizes.
  // REQUIRES (checked): Reset was called, the episode has not ended and
  // 0 <= action < num_actions. Stepping an ended episode aborts.
  void Step(int action, TimeStep* out) override;

  const TabularModel* Model() const override { return model_.get(); }

  // The current state index (-1 before the first Reset).
  int state() const { return state_; }

  // The observation of `state` (x from the encoder, and the index), as a
  // step into it would give: how a caller holding only state indices, such
  // as the Python package's tabular environments, asks a policy about them.
  // REQUIRES: 0 <= state < num_states.
  void Observe(int state, Observation* out) const;

 private:
  void WriteObservation(int state, TimeStep* out) const;

  std::shared_ptr<const TabularModel> model_;
  EnvSpec spec_;
  StateEncoder encoder_;
  std::vector<int> start_states_;     // states with initial > 0
  std::vector<double> start_cumsum_;  // cumulative initial over start_states_
  Rng rng_{0};
  int state_ = -1;
  int steps_ = 0;
  bool ended_ = true;
};

}  // namespace dsf

#endif  // DSF_ENVS_TABULAR_TABULAR_ENV_H_
