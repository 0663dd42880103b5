#include "dsf/algorithms/evaluate.h"

#include <vector>

#include "dsf/algorithms/gpi.h"
#include "dsf/core/check.h"

namespace dsf {

TaskEvaluation EvaluateTask(Environment& env,
                            std::span<const Policy* const> policies,
                            std::span<const double> w,
                            const RiskOperator& risk, int episodes, Rng& rng) {
  DSF_CHECK_MSG(!policies.empty(), "evaluation of an empty library");
  DSF_CHECK_GT(episodes, 0);
  const EnvSpec& spec = env.Spec();
  const int d = spec.feature_dim;
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  GpiEvaluator gpi(spec.num_actions, d);

  TaskEvaluation eval;
  eval.discounted_return.assign(d, 0.0);
  eval.undiscounted_return.assign(d, 0.0);
  eval.episodes = episodes;
  TimeStep ts;
  for (int e = 0; e < episodes; ++e) {
    // v̂(s0) = max_a max_i φ[D_i(s0, a)ᵀw]: the GPI value at the reset.
    env.Reset(rng, &ts);
    GpiChoice choice = gpi.Choose(policies, ts.obs, w, risk);
    eval.predicted += choice.value;

    // One greedy episode until termination or truncation.
    double discount = 1.0;
    while (true) {
      env.Step(choice.action, &ts);
      for (int i = 0; i < d; ++i) {
        eval.discounted_return[i] += discount * ts.phi[i];
        eval.undiscounted_return[i] += ts.phi[i];
      }
      discount *= spec.gamma;
      if (ts.terminated || ts.truncated) break;
      choice = gpi.Choose(policies, ts.obs, w, risk);
    }
  }

  // Means over episodes; bias = predicted − realised (Theorems 1-2).
  for (int i = 0; i < d; ++i) {
    eval.discounted_return[i] /= episodes;
    eval.undiscounted_return[i] /= episodes;
  }
  eval.predicted /= episodes;
  eval.scalar_return = 0.0;
  for (int i = 0; i < d; ++i) eval.scalar_return += w[i] * eval.discounted_return[i];
  eval.bias = eval.predicted - eval.scalar_return;
  return eval;
}

}  // namespace dsf
