#include "dsf/envs/tabular/chain.h"

#include <string>
#include <utility>

#include "dsf/core/check.h"
#include "dsf/envs/tabular/tabular_env.h"

namespace dsf {
namespace {

constexpr int kNumActions = 2;
constexpr int kNumFeatures = 2;

}  // namespace

Status ChainConfig::Validate() const {
  if (states < 2 || states > kChainMaxStates) {
    return Status::InvalidArgument(
        "states = " + std::to_string(states) + " is out of range; use 2 <= " +
        "states <= " + std::to_string(kChainMaxStates));
  }
  return Status::Ok();
}

std::shared_ptr<const TabularModel> MakeChainModel(const ChainConfig& config) {
  const Status valid = config.Validate();
  DSF_CHECK_MSG(valid.ok(), valid.message());
  const int S = config.states;
  auto model = std::make_shared<TabularModel>();
  model->num_states = S;
  model->num_actions = kNumActions;
  model->feature_dim = kNumFeatures;
  model->initial.assign(S, 0.0);
  model->initial[0] = 1.0;

  // one deterministic outcome per (s, a): a neighbour, or an exit that
  // terminates with its end's feature and shows the end state it left from
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      const bool left_exit = a == kChainLeft && s == 0;
      const bool right_exit = a == kChainRight && s == S - 1;
      model->begin.push_back(model->NumOutcomes());
      model->prob.push_back(1.0);
      if (left_exit || right_exit) {
        model->next.push_back(s);
      } else {
        model->next.push_back(a == kChainLeft ? s - 1 : s + 1);
      }
      model->terminal.push_back(left_exit || right_exit ? 1 : 0);
      model->phi.insert(model->phi.end(), {left_exit ? 1.0 : 0.0,
                                           right_exit ? 1.0 : 0.0});
    }
  }
  model->begin.push_back(model->NumOutcomes());
  const Status model_valid = model->Validate();
  DSF_CHECK_MSG(model_valid.ok(), model_valid.message());
  return model;
}

StatusOr<std::unique_ptr<Environment>> MakeChain(const ChainConfig& config,
                                                 std::string name) {
  DSF_RETURN_IF_ERROR(config.Validate());
  std::shared_ptr<const TabularModel> model = MakeChainModel(config);
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = config.states;
  spec.num_actions = kNumActions;
  spec.feature_dim = kNumFeatures;
  spec.num_states = config.states;
  spec.max_steps = kChainStepsPerState * config.states;
  spec.gamma = kChainGamma;
  std::unique_ptr<Environment> env = std::make_unique<TabularEnv>(
      std::move(model), std::move(spec), OneHotEncoder());
  return env;
}

}  // namespace dsf
