// Learner: learns one policy for one task w (Algorithm 1's inner problem,
// docs/design.md §5.0). The outer loops (OLS, WCPI) and the training loop see
// only this interface, so every algorithm runs with every learner.
//
// Life cycle per task: BeginTask(w); Observe(...) for each transition of the
// training loop; FinishTask() hands over the learned policy. Between
// BeginTask and FinishTask, Current() is the policy as learned so far and
// ActingPolicy(rng) the form of it that the training loop acts with, by GPI
// over the library plus that policy.
#ifndef DSF_AGENTS_LEARNER_H_
#define DSF_AGENTS_LEARNER_H_

#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"

namespace dsf {

class RiskOperator;
struct TabularModel;

// One environment transition (s, a, φ, s').
struct Transition {
  const Observation& obs;
  int action;
  std::span<const double> phi;  // [D]
  const Observation& next_obs;
  bool terminated;              // true: no bootstrap from next_obs
  // The library member whose value attained the (D)GPI choice of this
  // action (an index into UseLibrary's members); -1 when the action was
  // exploratory or the policy being learned attained it.
  int gpi_policy = -1;
};

class Learner {
 public:
  virtual ~Learner() = default;

  // Starts a new policy for task w [D] (w on the simplex).
  virtual void BeginTask(std::span<const double> w) = 0;

  // The policy being learned, as it is evaluated (deterministic: DSF
  // policies at their K fixed midpoints). REQUIRES: between BeginTask and
  // FinishTask.
  virtual const Policy& Current() const = 0;

  // The policy being learned as it takes the next greedy training action
  // (Algorithm 1, line 6: the GPI set is the library plus this policy).
  // The default is Current(). DSFDQN with sampled fractions (IQN) returns a
  // view of the same network at K fresh fractions drawn from rng on every
  // call (docs/design.md §5.2, §7); nothing else draws from rng here. Only
  // training actions use it: evaluation, value vectors and the bias report
  // use Current(). The reference stays valid until the next ActingPolicy,
  // Observe or FinishTask call. REQUIRES: between BeginTask and FinishTask.
  virtual const Policy& ActingPolicy(Rng& rng) { return Current(); }

  // The library the next task trains beside (TrainTask calls it before
  // BeginTask): learners whose TD target takes the (D)GPI action over the
  // library (`target_action = "gpi"` of the tabular learners) read its
  // members during Observe, and the tabular SF learner with
  // `update_library` also updates the member that attained a step's GPI
  // choice (Transition::gpi_policy). The default ignores it; the deep
  // learners keep copies of their own finished networks instead. The
  // policies outlive the task.
  virtual void UseLibrary(std::span<Policy* const> library) {}

  // The members (indices into UseLibrary's) this task has changed so far;
  // the outer loop writes their policy files again. Empty by default.
  virtual std::vector<int> ChangedLibraryMembers() const { return {}; }

  // One learning step from one transition.
  virtual void Observe(const Transition& t, Rng& rng) = 0;

  // Ends the task and returns its policy. REQUIRES: after BeginTask.
  virtual std::unique_ptr<Policy> FinishTask() = 0;

  // False for the exact learner, whose policy is solved in BeginTask from
  // the environment's model: training loops then skip interaction.
  virtual bool LearnsFromExperience() const { return true; }

  // The learner's own state, for checkpoints: everything that is not in the
  // policies it handed over but that later tasks depend on (the deep
  // learners' shared replay buffer, step counters, their random stream) and,
  // between BeginTask and FinishTask, the policy being learned with its
  // optimizer and target network. Restoring into a learner made from the
  // same config and environment, then making the same calls, gives the same
  // results bit for bit (on CPU). Learners whose state lives only in their
  // policies write nothing. Errors: a stream failure; on restore, a wrong
  // format or a state from a different config.
  virtual Status SaveState(std::ostream& out) const { return Status::Ok(); }
  virtual Status RestoreState(std::istream& in) { return Status::Ok(); }
};

}  // namespace dsf

#endif  // DSF_AGENTS_LEARNER_H_
