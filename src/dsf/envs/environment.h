// The Environment interface (docs/design.md §4).
//
// An environment returns the reward features φ(s, a, s') every step; it never
// computes a scalar reward (that is φᵀw, the learner's business). Time limits
// truncate (learners bootstrap), terminal states terminate (no bootstrap).
#ifndef DSF_ENVS_ENVIRONMENT_H_
#define DSF_ENVS_ENVIRONMENT_H_

#include <span>
#include <string>
#include <vector>

#include "dsf/core/rng.h"

namespace dsf {

struct TabularModel;

// What a learner may know about an environment.
struct EnvSpec {
  std::string name;     // the registry string that made it, e.g. "four_room"
  int obs_dim = 0;      // length of Observation::x
  int num_actions = 0;  // actions are 0 .. num_actions-1
  int feature_dim = 0;  // d: length of φ and of w
  int num_states = 0;   // > 0 only for tabular envs (Observation::state valid)
  int max_steps = 0;    // steps after which an episode is truncated
  double gamma = 0.99;  // the discount the paper uses for this environment
};

struct Observation {
  std::vector<float> x;  // [obs_dim]
  int state = -1;        // tabular state index in [0, num_states), else -1
};

// The result of Reset (phi zero, flags false) or of one Step.
struct TimeStep {
  Observation obs;          // observation after the step
  std::vector<double> phi;  // [feature_dim] φ(s, a, s')
  bool terminated = false;  // reached a terminal state: do not bootstrap
  bool truncated = false;   // hit max_steps without terminating: bootstrap
};

class Environment {
 public:
  virtual ~Environment() = default;

  virtual const EnvSpec& Spec() const = 0;

  // Starts an episode. All randomness of the episode (start state, reset
  // noise, stochastic transitions) comes from a generator derived from rng,
  // so the same rng state gives the same episode for the same actions.
  virtual void Reset(Rng& rng, TimeStep* out) = 0;

  // REQUIRES: Reset was called and the episode has not ended;
  // 0 <= action < Spec().num_actions.
  virtual void Step(int action, TimeStep* out) = 0;

  // The explicit model of a tabular environment (for exact oracles), or
  // nullptr for environments without one.
  virtual const TabularModel* Model() const { return nullptr; }

  // The control vector that `action` applies, for environments whose actions
  // are a discrete set of continuous controls (an ActionDiscretizer's
  // Control(action), one entry per actuator in [−1, 1]); empty for
  // environments whose actions are not control vectors (the tabular ones).
  // Every action of one environment has the same length. The span stays
  // valid while the environment lives. Overrides must not depend on the
  // episode state. REQUIRES: 0 <= action < Spec().num_actions.
  virtual std::span<const double> ControlOf(int action) const { return {}; }
};

}  // namespace dsf

#endif  // DSF_ENVS_ENVIRONMENT_H_
