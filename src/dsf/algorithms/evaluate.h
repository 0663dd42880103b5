// The evaluation protocol's inner step (docs/design.md §8): greedy (D)GPI
// episodes of a library on one task, and the predicted value at the start
// state for the bias report.
#ifndef DSF_ALGORITHMS_EVALUATE_H_
#define DSF_ALGORITHMS_EVALUATE_H_

#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

struct TaskEvaluation {
  std::vector<double> discounted_return;    // [D] mean over episodes of Σ γ^t φ_t
  std::vector<double> undiscounted_return;  // [D] mean of Σ φ_t
  double scalar_return = 0;    // wᵀ discounted_return: the realised value
  double predicted = 0;        // mean over episodes of v̂(s0) = max_a max_i φ[D_i(s0,a)ᵀw]
  double bias = 0;             // predicted − scalar_return (negative: underestimation)
  int episodes = 0;
};

// Runs `episodes` greedy (D)GPI episodes of `policies` (non-empty) for task
// w, each until termination or truncation.
TaskEvaluation EvaluateTask(Environment& env,
                            std::span<const Policy* const> policies,
                            std::span<const double> w,
                            const RiskOperator& risk, int episodes, Rng& rng);

}  // namespace dsf

#endif  // DSF_ALGORITHMS_EVALUATE_H_
