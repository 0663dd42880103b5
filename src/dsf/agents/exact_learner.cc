#include "dsf/agents/exact_learner.h"

#include <utility>

#include "dsf/core/check.h"

namespace dsf {

ExactLearner::ExactLearner(const ExactConfig& config, const EnvSpec& spec,
                           const TabularModel& model)
    : config_(config), model_(model), gamma_(spec.gamma) {
  DSF_CHECK_EQ(model.num_states, spec.num_states);
  DSF_CHECK_EQ(model.num_actions, spec.num_actions);
  DSF_CHECK_EQ(model.feature_dim, spec.feature_dim);
}

void ExactLearner::BeginTask(std::span<const double> w) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(model_.feature_dim));
  if (order_.states.empty()) order_ = ModelSolveOrder(model_);
  solution_ = SolveOptimal(model_, w, gamma_, config_.tol, &order_);
  current_ = std::make_unique<TabularSfPolicy>(
      model_.num_states, model_.num_actions, model_.feature_dim,
      std::vector<double>(w.begin(), w.end()), solution_.psi);
}

const Policy& ExactLearner::Current() const { return current_policy(); }

const TabularSfPolicy& ExactLearner::current_policy() const {
  DSF_CHECK_MSG(current_ != nullptr, "no task in progress: call BeginTask");
  return *current_;
}

const OptimalSolution& ExactLearner::solution() const {
  DSF_CHECK_MSG(!solution_.policy.empty(), "no task solved: call BeginTask");
  return solution_;
}

std::unique_ptr<Policy> ExactLearner::FinishTask() {
  DSF_CHECK_MSG(current_ != nullptr, "FinishTask without BeginTask");
  return std::move(current_);
}

}  // namespace dsf
