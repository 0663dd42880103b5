// The exact learner (docs/design.md §5.0): solves task w by value iteration on
// the environment's tabular model. It is the ground truth that learned
// policies are compared against, and a valid inner solver of the outer
// loops (OLS, WCPI), which then run without interaction.
#ifndef DSF_AGENTS_EXACT_LEARNER_H_
#define DSF_AGENTS_EXACT_LEARNER_H_

#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/exact_config.h"
#include "dsf/agents/learner.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

class ExactLearner final : public Learner {
 public:
  // REQUIRES: model.num_states == spec.num_states, model.num_actions ==
  // spec.num_actions, model.feature_dim == spec.feature_dim. The model
  // must outlive the learner.
  ExactLearner(const ExactConfig& config, const EnvSpec& spec,
               const TabularModel& model);

  // Runs SolveOptimal(model, w, γ, tol): Current() is then the optimal
  // policy for w with its exact ψ. The model's SolveOrder is computed at
  // the first task and kept for the others.
  void BeginTask(std::span<const double> w) override;
  const Policy& Current() const override;
  // Nothing to learn from experience: ignored.
  void Observe(const Transition& t, Rng& rng) override {}
  std::unique_ptr<Policy> FinishTask() override;
  bool LearnsFromExperience() const override { return false; }

  // The solution of the last task begun (greedy actions, Q*, ψ).
  // REQUIRES: BeginTask was called.
  const OptimalSolution& solution() const;
  const TabularSfPolicy& current_policy() const;

 private:
  ExactConfig config_;
  const TabularModel& model_;
  double gamma_;
  SolveOrder order_;  // empty until the first task
  OptimalSolution solution_;
  std::unique_ptr<TabularSfPolicy> current_;
};

}  // namespace dsf

#endif  // DSF_AGENTS_EXACT_LEARNER_H_
