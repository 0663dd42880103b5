#include "dsf/experiments/true_front.h"

#include <nlohmann/json.hpp>

#include "dsf/algorithms/ols.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/experiments/outer_eval.h"

namespace dsf {
namespace {

// Whether `previous` is the exact CCS of this environment and γ, with
// vectors of its feature dimension.
bool IsExactCcsOf(const TrueFront& previous, const std::string& env,
                  double gamma, int d) {
  if (previous.source != "exact_ccs" || previous.env != env ||
      previous.gamma != gamma || previous.vectors.empty()) {
    return false;
  }
  for (const std::vector<double>& v : previous.vectors) {
    if (v.size() != static_cast<size_t>(d)) return false;
  }
  return true;
}

}  // namespace

StatusOr<std::optional<TrueFront>> KnownTrueFront(
    const RunConfig& resolved, const Environment& env,
    const TrueFront* previous, const ExactCcsProgress& on_solve) {
  const std::string& name = env.Spec().name;
  // the same test as the front recovery count of summary.json
  if (name.starts_with("deep_sea_treasure")) {
    TrueFront front{.source = "deep_sea_treasure_front",
                    .env = name,
                    .gamma = resolved.gamma};
    for (const auto& p : DeepSeaTreasureFront(resolved.gamma)) {
      front.vectors.push_back({p[0], p[1]});
    }
    return std::optional<TrueFront>(std::move(front));
  }
  const TabularModel* model = env.Model();
  if (model == nullptr || resolved.learner.kind != "exact") {
    return std::optional<TrueFront>();
  }
  if (previous != nullptr &&
      IsExactCcsOf(*previous, name, resolved.gamma, model->feature_dim)) {
    return std::optional<TrueFront>(*previous);
  }
  // OLS (Algorithm 2) with exact value vectors: each popped corner weight
  // is solved by value iteration and its policy's ψ at the start is the
  // value vector, so the queue empties with the exact CCS. The solves
  // share the model's component order (SolveOrder) and compute ψ only on
  // the states the policy reaches from the start.
  const FeatureBox box = FeatureBoxFromModel(*model, resolved.gamma);
  OlsConfig config = resolved.ols;
  config.max_iterations = kMaxExactCcsSolves;
  Ols ols(model->feature_dim, config, box.lo, box.hi);
  const SolveOrder order = ModelSolveOrder(*model);
  int solves = 0;
  while (const std::optional<std::vector<double>> w = ols.NextWeight()) {
    const std::vector<double> value =
        OptimalInitialPsi(*model, *w, resolved.gamma, 1e-10, &order);
    DSF_RETURN_IF_ERROR(ols.AddPolicy(*w, value).status());
    ++solves;
    if (on_solve) {
      on_solve(solves, static_cast<int>(ols.state().vectors.size()));
    }
  }
  if (!ols.state().queue.empty()) {
    return Status::FailedPrecondition(
        "the exact CCS of " + name + " did not converge within " +
        std::to_string(kMaxExactCcsSolves) +
        " value-iteration solves; its IGD and maximum utility loss cannot be "
        "measured");
  }
  return std::optional<TrueFront>(TrueFront{.vectors = ols.state().vectors,
                                            .source = "exact_ccs",
                                            .env = name,
                                            .gamma = resolved.gamma});
}

std::string TrueFrontJson(const TrueFront& front) {
  const nlohmann::json j = {{"source", front.source},
                            {"env", front.env},
                            {"gamma", front.gamma},
                            {"vectors", front.vectors}};
  return j.dump(2) + "\n";
}

StatusOr<TrueFront> ParseTrueFrontJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  const auto invalid = [](const std::string& what) {
    return Status::InvalidArgument("true_front.json: " + what);
  };
  if (j.is_discarded() || !j.is_object()) return invalid("not a JSON object");
  TrueFront front;
  if (!j.contains("source") || !j["source"].is_string()) {
    return invalid("no \"source\" string");
  }
  front.source = j["source"].get<std::string>();
  if (!j.contains("env") || !j["env"].is_string()) {
    return invalid("no \"env\" string");
  }
  front.env = j["env"].get<std::string>();
  if (!j.contains("gamma") || !j["gamma"].is_number()) {
    return invalid("no \"gamma\" number");
  }
  front.gamma = j["gamma"].get<double>();
  if (!j.contains("vectors") || !j["vectors"].is_array()) {
    return invalid("no \"vectors\" array");
  }
  for (const nlohmann::json& v : j["vectors"]) {
    if (!v.is_array()) return invalid("a vector that is not an array");
    std::vector<double>& out = front.vectors.emplace_back();
    for (const nlohmann::json& x : v) {
      if (!x.is_number()) return invalid("a vector entry that is not a number");
      out.push_back(x.get<double>());
    }
  }
  return front;
}

}  // namespace dsf
