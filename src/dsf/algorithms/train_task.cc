#include "dsf/algorithms/train_task.h"

#include <chrono>
#include <utility>
#include <vector>

#include "dsf/core/check.h"

namespace dsf {

void TrainTaskConfig::Fields(FieldVisitor& v) {
  v.Field("steps", steps,
          {.help = "environment steps of Algorithm 1 for one task "
                   "(SFOLS reference on Reacher: 200000)",
           .min = 1.0});
  v.Field("epsilon", epsilon,
          {.help = "ε of ε-greedy exploration on the (D)GPI action "
                   "(Algorithm 1, line 5): constant, or the start of the "
                   "decay below (SFOLS reference: 1.0 decaying to 0.05)",
           .min = 0.0,
           .max = 1.0});
  v.Field("epsilon_final", epsilon_final,
          {.help = "ε after epsilon_decay_steps: ε falls linearly from "
                   "epsilon to this over the first epsilon_decay_steps "
                   "steps of every task (SFOLS reference: 0.05); -1 = no "
                   "decay",
           .min = -1.0,
           .max = 1.0});
  v.Field("epsilon_decay_steps", epsilon_decay_steps,
          {.help = "steps of every task over which ε decays to "
                   "epsilon_final; 0 = no decay",
           .min = 0.0});
  v.Field("log_every", log_every,
          {.help = "environment steps between progress reports", .min = 1.0});
}

double TrainTaskConfig::EpsilonAt(int64_t t) const {
  if (epsilon_decay_steps <= 0 || t >= epsilon_decay_steps) {
    return epsilon_decay_steps <= 0 ? epsilon : epsilon_final;
  }
  const double left = 1.0 - static_cast<double>(t) /
                                static_cast<double>(epsilon_decay_steps);
  return epsilon_final + (epsilon - epsilon_final) * left;
}

Status TrainTaskConfig::Validate() const {
  const bool final_set = epsilon_final != -1.0;
  if (final_set && epsilon_final < 0.0) {
    return Status::InvalidArgument(
        "train.epsilon_final = " + std::to_string(epsilon_final) +
        ": must be in [0, 1], or -1 for no decay");
  }
  if (final_set != (epsilon_decay_steps > 0)) {
    return Status::InvalidArgument(
        final_set ? "train.epsilon_final is set but train.epsilon_decay_steps "
                    "is 0: set the steps of the decay too (e.g. "
                    "train.epsilon_decay_steps = 50000), or remove "
                    "epsilon_final for a constant ε"
                  : "train.epsilon_decay_steps is set but "
                    "train.epsilon_final is not: set the ε it decays to "
                    "(e.g. train.epsilon_final = 0.05), or remove "
                    "epsilon_decay_steps for a constant ε");
  }
  return Status::Ok();
}

TrainTaskResult TrainTask(Environment& env, Learner& learner,
                          Library& library, std::span<const double> w,
                          const RiskOperator& risk,
                          const TrainTaskConfig& config, Rng& rng,
                          const std::function<void(const TrainProgress&)>&
                              on_progress) {
  const EnvSpec& spec = env.Spec();
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(spec.feature_dim));
  TrainTaskResult result;
  learner.UseLibrary(library.MutableMembers());
  const std::vector<const Policy*> members = library.Members();
  learner.BeginTask(w);
  if (!learner.LearnsFromExperience()) return result;

  // The GPI set: the library, then the policy being learned (line 6).
  std::vector<const Policy*> policies = members;
  policies.push_back(&learner.Current());
  GpiEvaluator gpi(spec.num_actions, spec.feature_dim);

  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&start] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                         start)
        .count();
  };
  const int d = spec.feature_dim;
  const double gamma = spec.gamma;

  // Line 2: an initial state from μ.
  TimeStep current;
  TimeStep next;
  env.Reset(rng, &current);
  double discount = 1.0;
  double episode_return = 0.0;
  double return_sum = 0.0;
  double last_return = 0.0;

  for (int64_t step = 0; step < config.steps; ++step) {
    // Lines 5-7: ε-greedy on the (D)GPI action.
    int action;
    int chosen = -1;  // the library member attaining the GPI choice
    const double epsilon = config.EpsilonAt(step);
    if (epsilon > 0.0 && rng.Bernoulli(epsilon)) {
      action = rng.UniformInt(spec.num_actions);
    } else {
      const Policy& acting = learner.ActingPolicy(rng);
      GpiChoice choice;
      if (&acting == &learner.Current()) {
        // one (D)GPI set, library + Current(): a network library is one
        // batched call that re-copies only the learner's changed slot
        policies.back() = &acting;
        choice = gpi.Choose(policies, current.obs, w, risk);
      } else {
        // IQN: the library at its midpoints (batched, its stack untouched),
        // the policy being learned apart at its fresh fractions
        choice = gpi.Choose(members, acting, current.obs, w, risk);
      }
      action = choice.action;
      // the policy being learned is the last of both sets
      if (choice.policy < static_cast<int>(members.size())) {
        chosen = choice.policy;
      }
    }

    // Lines 8-9 and 13-16: act, learn from the transition. A truncated
    // step is passed as non-terminal, so the learner bootstraps through it.
    env.Step(action, &next);
    learner.Observe(Transition{current.obs, action, next.phi, next.obs,
                               next.terminated, chosen},
                    rng);
    double reward = 0.0;
    for (int i = 0; i < d; ++i) reward += next.phi[i] * w[i];
    episode_return += discount * reward;
    discount *= gamma;

    // Lines 10-12: continue, or start a new episode.
    if (next.terminated || next.truncated) {
      ++result.episodes;
      return_sum += episode_return;
      last_return = episode_return;
      episode_return = 0.0;
      discount = 1.0;
      env.Reset(rng, &current);
    } else {
      std::swap(current, next);
    }

    if (on_progress && (step + 1) % config.log_every == 0) {
      const double seconds = elapsed();
      on_progress(TrainProgress{
          .step = step + 1,
          .total_steps = config.steps,
          .episodes = result.episodes,
          .last_episode_return = last_return,
          .steps_per_second = seconds > 0.0 ? (step + 1) / seconds : 0.0});
    }
  }

  result.steps = config.steps;
  result.seconds = elapsed();
  result.mean_episode_return =
      result.episodes > 0 ? return_sum / result.episodes : 0.0;
  return result;
}

}  // namespace dsf
