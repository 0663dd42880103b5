// Helpers shared by the learner and GPI tests (test-only).
#ifndef DSF_AGENTS_TEST_UTIL_H_
#define DSF_AGENTS_TEST_UTIL_H_

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <utility>
#include <vector>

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

// The offset a learning test adds to its train seed: the integer in the
// environment variable DSF_TEST_SEED_OFFSET, 0 when it is unset or not an
// integer. The spreads written next to the learning tests' tolerances are
// measured over offsets 0, 1, 2 (tools/check_portability.sh --seeds 3).
inline int TestSeedOffset() {
  const char* text = std::getenv("DSF_TEST_SEED_OFFSET");
  if (text == nullptr) return 0;
  char* end = nullptr;
  const long offset = std::strtol(text, &end, 10);
  return (end != text && *end == '\0') ? static_cast<int>(offset) : 0;
}

// The nearest-rank q-quantile of `values` (q in (0, 1]): the smallest value
// with at least a share q of the values at or below it; q = 1 is the max.
// REQUIRES: values is not empty.
inline double NearestRankQuantile(std::vector<double> values, double q) {
  const size_t rank = static_cast<size_t>(std::ceil(q * values.size()));
  const size_t index = std::clamp<size_t>(rank, 1, values.size()) - 1;
  std::nth_element(values.begin(), values.begin() + index, values.end());
  return values[index];
}

}  // namespace dsf::testing

#endif  // DSF_AGENTS_TEST_UTIL_H_
