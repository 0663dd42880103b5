// Helpers shared by the learner and GPI tests (test-only).
#ifndef DSF_AGENTS_TEST_UTIL_H_
#define DSF_AGENTS_TEST_UTIL_H_

#include <memory>
#include <string>
#include <utility>

#include "dsf/envs/environment.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::testing {

// The spec of a tabular environment that exists only as a shape.
inline EnvSpec TinySpec(int states, int actions, int features, double gamma) {
  EnvSpec spec;
  spec.name = "tiny";
  spec.obs_dim = 1;
  spec.num_states = states;
  spec.num_actions = actions;
  spec.feature_dim = features;
  spec.gamma = gamma;
  return spec;
}

// The observation of tabular state s.
inline Observation State(int s) {
  Observation obs;
  obs.x = {static_cast<float>(s)};
  obs.state = s;
  return obs;
}

// The risk operator of a spec the test knows is valid (aborts otherwise).
inline std::unique_ptr<RiskOperator> Risk(const std::string& spec) {
  return std::move(MakeRiskOperator(spec).value());
}

}  // namespace dsf::testing

#endif  // DSF_AGENTS_TEST_UTIL_H_
