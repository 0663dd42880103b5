#include "dsf/envs/tabular/random_mdp.h"

#include <algorithm>
#include <numeric>
#include <utility>
#include <vector>

#include "dsf/core/check.h"
#include "dsf/core/rng.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/tabular_env.h"

namespace dsf {
namespace {

Status OutOfRange(const std::string& key, const std::string& value,
                  const std::string& range) {
  return Status::InvalidArgument("random_mdp parameter " + key + " = " + value +
                                 " is out of range; use " + range);
}

}  // namespace

Status RandomMdpConfig::Validate() const {
  if (states < 2) {
    return OutOfRange("states", std::to_string(states), "states >= 2");
  }
  if (actions < 1) {
    return OutOfRange("actions", std::to_string(actions), "actions >= 1");
  }
  if (features < 1) {
    return OutOfRange("features", std::to_string(features), "features >= 1");
  }
  if (branches < 1 || branches > states) {
    return OutOfRange(
        "branches", std::to_string(branches),
        "1 <= branches <= states (" + std::to_string(states) + ")");
  }
  if (variants < 1) {
    return OutOfRange("variants", std::to_string(variants), "variants >= 1");
  }
  if (!(terminal >= 0.0 && terminal < 1.0)) {
    return OutOfRange("terminal", std::to_string(terminal),
                      "0 <= terminal < 1");
  }
  // the explicit model holds every outcome: keep it within memory
  const double outcomes = static_cast<double>(states) * actions * branches *
                          variants * (terminal > 0.0 ? 2 : 1);
  if (outcomes > kMaxRandomMdpOutcomes) {
    return Status::InvalidArgument(
        "random_mdp would have " + std::to_string(static_cast<int64_t>(outcomes)) +
        " outcomes (states x actions x branches x variants, x2 with "
        "terminal > 0), more than the limit of " +
        std::to_string(static_cast<int64_t>(kMaxRandomMdpOutcomes)) +
        "; use fewer states, actions, branches or variants");
  }
  return Status::Ok();
}

std::shared_ptr<const TabularModel> MakeRandomMdpModel(
    const RandomMdpConfig& config) {
  const Status valid = config.Validate();
  DSF_CHECK_MSG(valid.ok(), valid.message());
  const int S = config.states;
  const int A = config.actions;
  const int D = config.features;
  Rng rng(static_cast<uint64_t>(static_cast<int64_t>(config.seed)));

  auto model = std::make_shared<TabularModel>();
  model->num_states = S;
  model->num_actions = A;
  model->feature_dim = D;
  model->initial.assign(S, 1.0 / S);

  const bool can_end = config.terminal > 0.0;
  std::vector<int> order(S);
  std::vector<double> features(D);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      model->begin.push_back(model->NumOutcomes());
      // distinct successors: a partial Fisher-Yates shuffle of 0..S-1
      std::iota(order.begin(), order.end(), 0);
      for (int j = 0; j < config.branches; ++j) {
        std::swap(order[j], order[j + rng.UniformInt(S - j)]);
      }
      const std::vector<double> branch_prob =
          SampleDirichlet1(config.branches, rng);
      for (int j = 0; j < config.branches; ++j) {
        const double p = branch_prob[j] / config.variants;
        for (int k = 0; k < config.variants; ++k) {
          for (double& x : features) x = rng.Uniform();
          // the same φ, continuing and (with probability terminal) ending
          for (int end = 0; end <= (can_end ? 1 : 0); ++end) {
            const double q = !can_end ? 1.0
                             : end    ? config.terminal
                                      : 1.0 - config.terminal;
            model->prob.push_back(p * q);
            model->next.push_back(order[j]);
            model->terminal.push_back(static_cast<uint8_t>(end));
            model->phi.insert(model->phi.end(), features.begin(),
                              features.end());
          }
        }
      }
    }
  }
  model->begin.push_back(model->NumOutcomes());
  const Status model_valid = model->Validate();
  DSF_CHECK_MSG(model_valid.ok(), model_valid.message());
  return model;
}

StatusOr<std::unique_ptr<Environment>> MakeRandomMdp(
    const RandomMdpConfig& config, std::string name) {
  DSF_RETURN_IF_ERROR(config.Validate());
  std::shared_ptr<const TabularModel> model = MakeRandomMdpModel(config);
  EnvSpec spec;
  spec.name = std::move(name);
  spec.obs_dim = config.states;
  spec.num_actions = config.actions;
  spec.feature_dim = config.features;
  spec.num_states = config.states;
  spec.max_steps = kRandomMdpMaxSteps;
  spec.gamma = kRandomMdpGamma;
  std::unique_ptr<Environment> env = std::make_unique<TabularEnv>(
      std::move(model), std::move(spec), OneHotEncoder());
  return env;
}

}  // namespace dsf
