#include "dsf/experiments/true_front.h"

#include <nlohmann/json.hpp>

#include "dsf/algorithms/ols.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/experiments/outer_eval.h"

namespace dsf {

StatusOr<std::optional<TrueFront>> KnownTrueFront(const RunConfig& resolved,
                                                  const Environment& env) {
  // the same test as the front recovery count of summary.json
  if (env.Spec().name.starts_with("deep_sea_treasure")) {
    TrueFront front{.source = "deep_sea_treasure_front"};
    for (const auto& p : DeepSeaTreasureFront(resolved.gamma)) {
      front.vectors.push_back({p[0], p[1]});
    }
    return std::optional<TrueFront>(std::move(front));
  }
  const TabularModel* model = env.Model();
  if (model == nullptr || resolved.learner.kind != "exact") {
    return std::optional<TrueFront>();
  }
  // OLS (Algorithm 2) with exact value vectors: each popped corner weight
  // is solved by value iteration and its policy's ψ at the start is the
  // value vector, so the queue empties with the exact CCS.
  const FeatureBox box = FeatureBoxFromModel(*model, resolved.gamma);
  OlsConfig config = resolved.ols;
  config.max_iterations = kMaxExactCcsSolves;
  Ols ols(model->feature_dim, config, box.lo, box.hi);
  while (const std::optional<std::vector<double>> w = ols.NextWeight()) {
    const OptimalSolution best = SolveOptimal(*model, *w, resolved.gamma);
    const std::vector<double> value = InitialPsi(
        *model, TabularPolicy::Deterministic(best.policy, model->num_actions),
        best.psi);
    DSF_RETURN_IF_ERROR(ols.AddPolicy(*w, value).status());
  }
  if (!ols.state().queue.empty()) {
    return Status::FailedPrecondition(
        "the exact CCS of " + env.Spec().name + " did not converge within " +
        std::to_string(kMaxExactCcsSolves) +
        " value-iteration solves; its IGD and maximum utility loss cannot be "
        "measured");
  }
  return std::optional<TrueFront>(
      TrueFront{.vectors = ols.state().vectors, .source = "exact_ccs"});
}

std::string TrueFrontJson(const TrueFront& front) {
  const nlohmann::json j = {{"source", front.source},
                            {"vectors", front.vectors}};
  return j.dump(2) + "\n";
}

}  // namespace dsf
