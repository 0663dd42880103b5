// Algorithm 1 (Learn (D)SFs with (D)GPI): the interaction loop that trains a
// learner's new policy for one task w, acting ε-greedily on the (D)GPI
// action over the library plus the policy being learned. Library members
// are evaluated as always (DSF policies at their K midpoints); the policy
// being learned acts as Learner::ActingPolicy gives it (DSFDQN with IQN
// fractions: K fresh samples from the training rng per greedy action,
// docs/design.md §7).
#ifndef DSF_ALGORITHMS_TRAIN_TASK_H_
#define DSF_ALGORITHMS_TRAIN_TASK_H_

#include <cstdint>
#include <functional>
#include <span>

#include "dsf/agents/learner.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/fields.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

struct TrainTaskConfig {
  int64_t steps = 100000;   // environment steps for one task
  // ε of ε-greedy exploration on the (D)GPI action: constant, or decaying
  // linearly from epsilon to epsilon_final over the first
  // epsilon_decay_steps steps of every task, then constant (the SFOLS
  // reference: 1 → 0.05). epsilon_final = -1: no decay.
  double epsilon = 0.1;
  double epsilon_final = -1;
  int64_t epsilon_decay_steps = 0;
  int64_t log_every = 10000;  // steps between progress reports
  void Fields(FieldVisitor& v);

  // ε at step t (0-based) of a task.
  double EpsilonAt(int64_t t) const;
  // The keys that only make sense together: epsilon_final and
  // epsilon_decay_steps are both set or both unset.
  Status Validate() const;
};

struct TrainProgress {
  int64_t step = 0;                 // steps done so far
  int64_t total_steps = 0;          // config.steps
  int64_t episodes = 0;             // episodes finished so far
  double last_episode_return = 0;   // wᵀ Σ_t γ^t φ_t of the last episode
  double steps_per_second = 0;      // wall-clock rate since the start
};

struct TrainTaskResult {
  int64_t steps = 0;
  int64_t episodes = 0;
  double seconds = 0;
  double mean_episode_return = 0;   // over finished training episodes
};

// Runs Algorithm 1 for task w: BeginTask, `steps` transitions fed to
// Observe, progress every log_every steps. All randomness (ε, exploratory
// actions, resets, the learner's draws, acting fractions) comes from rng.
// Does not call FinishTask. With a learner that does not learn from
// experience it only calls BeginTask. The library is handed to the learner
// (Learner::UseLibrary), which may update its members.
TrainTaskResult TrainTask(Environment& env, Learner& learner,
                          Library& library, std::span<const double> w,
                          const RiskOperator& risk,
                          const TrainTaskConfig& config, Rng& rng,
                          const std::function<void(const TrainProgress&)>&
                              on_progress = nullptr);

}  // namespace dsf

#endif  // DSF_ALGORITHMS_TRAIN_TASK_H_
