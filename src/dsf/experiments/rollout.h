// `dsf rollout`: runs one environment under a fixed behaviour and writes what
// it does as CSV, one row per time point, so anyone can inspect an
// environment without a learner.
//
// Columns, for J actuators (0 for environments without control vectors),
// an observation of length n and d features:
//
//   episode,t,action,ctrl_0..ctrl_{J-1},obs_0..obs_{n-1},phi_0..phi_{d-1},
//   terminated,truncated
//
// Each episode starts with its reset row (t = 0: the reset observation;
// action, controls and φ empty; flags 0). Each step then writes one row:
// t = steps taken in the episode, the action a_{t−1} and its control vector,
// the observation s_t after the step, φ(s_{t−1}, a_{t−1}, s_t) and the flags.
// An episode that terminates or truncates is followed by a reset while steps
// remain. Numbers are the shortest text that reads back to the same value
// (float for observations, double for controls and φ); flags are 0 or 1.
#ifndef DSF_EXPERIMENTS_ROLLOUT_H_
#define DSF_EXPERIMENTS_ROLLOUT_H_

#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>

#include "dsf/core/status.h"
#include "dsf/envs/environment.h"

namespace dsf {

struct RolloutOptions {
  // Registry spec of the environment, e.g. "deep_sea_treasure" or
  // "hopper(levels=5)" (see `dsf envs`).
  std::string env;
  // Environment steps in total, over all episodes (reset rows not counted).
  // Must be >= 0; 0 writes only the header.
  int64_t steps = 1000;
  // Seeds the resets (reset noise, start states, stochastic transitions) and,
  // from a split stream, the random policy: the same seed gives the same
  // file.
  uint64_t seed = 0;
  // "random" (uniform over the actions), "zero" (the action whose control
  // vector is all zeros) or an action index in [0, num_actions).
  std::string policy = "random";
};

// A parsed --policy: the fixed action, or −1 for uniformly random actions.
struct RolloutPolicy {
  int action = -1;
};

// Parses `text` (see RolloutOptions::policy) for `env`. Errors: an unknown
// word, an index outside [0, num_actions), "zero" on an environment without
// control vectors or without an all-zero one.
StatusOr<RolloutPolicy> ParseRolloutPolicy(std::string_view text,
                                           const Environment& env);

// The header line (no newline) for `env`.
std::string RolloutHeader(const Environment& env);

// Runs `env` for `steps` steps (>= 0) under `policy`, seeded with `seed`
// (see RolloutOptions), and writes the header and every row to `out`. The
// stream's state is the caller's to check.
void WriteRolloutRows(Environment& env, RolloutPolicy policy, int64_t steps,
                      uint64_t seed, std::ostream& out);

// Makes the environment, parses the policy, runs the rollout and writes the
// header and every row to `out`. Errors (unknown environment or parameter, bad
// policy, negative steps, a failed write) are found before the first row where
// they can be.
Status WriteRollout(const RolloutOptions& options, std::ostream& out);

// WriteRollout into the file `path`, replaced atomically: a temp file beside
// it is written, then renamed over it, so a failed or killed rollout leaves
// any earlier file as it was. Errors name the path and the system's reason.
Status WriteRolloutFile(const RolloutOptions& options, const std::string& path);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_ROLLOUT_H_
