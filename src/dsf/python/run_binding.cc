// dsf._dsf.SavedRun: the library of an outer-loop run loaded back
// (experiments/transfer.h), asked from Python what the C++ side computes:
// ψ, quantiles with their fractions, per-action (D)GPI values, the (D)GPI
// choice, and zero-shot transfer and re-evaluation (python/dsf/run.py
// wraps it).
//
// An observation from Python is either a state index (an int, for tabular
// environments: its x is the environment's encoding of it) or the vector x.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dsf/algorithms/gpi.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/tabular_env.h"
#include "dsf/experiments/transfer.h"
#include "dsf/python/bindings.h"
#include "dsf/risk/risk_operator.h"

namespace py = pybind11;

namespace dsf::python {
namespace {

class PySavedRun {
 public:
  explicit PySavedRun(const std::string& run_dir)
      : run_(ValueOrThrow(LoadSavedRun(run_dir))),
        evaluator_(run_.env->Spec().num_actions,
                   run_.env->Spec().feature_dim) {
    members_ = run_.library.Members();
    // the run's environment may be wrapped (a discount override); the
    // registry's own instance encodes its states
    if (spec().num_states > 0) {
      observer_ = ValueOrThrow(MakeEnvironment(run_.config.env));
    }
  }

  const EnvSpec& spec() const { return run_.env->Spec(); }
  int size() const { return run_.library.size(); }
  int iteration() const { return run_.iteration; }
  int num_quantiles() const { return run_.library.at(0).NumQuantiles(); }
  std::string risk_name() const { return run_.risk->Name(); }

  // [P, D]: the task each member was trained for.
  py::array_t<double> Tasks() const {
    const int p = size(), d = spec().feature_dim;
    py::array_t<double> out({p, d});
    double* o = out.mutable_data();
    for (int i = 0; i < p; ++i) {
      const std::span<const double> w = run_.library.at(i).Task();
      std::copy(w.begin(), w.end(), o + i * d);
    }
    return out;
  }

  // [P, A, D]: ψ_i(s, a) of every member (the mean of D_i for DSFs).
  py::array_t<double> Psi(py::handle obs) const {
    const Observation s = ObservationFrom(obs);
    const int p = size(), a = spec().num_actions, d = spec().feature_dim;
    py::array_t<double> out({p, a, d});
    for (int i = 0; i < p; ++i) {
      run_.library.at(i).Psi(
          s, std::span<double>(out.mutable_data() + i * a * d, a * d));
    }
    return out;
  }

  // (quantiles [P, A, N, D], tau [P, N+1], tau_hat [P, N]): each member's
  // sorted per-feature quantiles at its evaluation fractions for s.
  py::tuple Quantiles(py::handle obs) const {
    if (num_quantiles() == 0) {
      ThrowIfError(Status::InvalidArgument(
          "the library of '" + run_.run_dir + "' holds SF policies (learner "
          "\"" + run_.config.learner.kind + "\"), which have ψ but no "
          "quantiles; use psi(), or a distributional run (rdsfols, "
          "dgpi_wcpi)"));
    }
    const Observation s = ObservationFrom(obs);
    const int p = size(), a = spec().num_actions, d = spec().feature_dim;
    const int n = num_quantiles();
    py::array_t<double> q({p, a, n, d});
    py::array_t<double> tau({p, n + 1});
    py::array_t<double> tau_hat({p, n});
    Fractions f;
    for (int i = 0; i < p; ++i) {
      run_.library.at(i).QuantilesAt(
          s, std::span<double>(q.mutable_data() + i * a * n * d, a * n * d),
          &f);
      std::copy(f.tau.begin(), f.tau.end(), tau.mutable_data() + i * (n + 1));
      std::copy(f.tau_hat.begin(), f.tau_hat.end(),
                tau_hat.mutable_data() + i * n);
    }
    return py::make_tuple(q, tau, tau_hat);
  }

  // [P, A]: the value of each member and action for w under the risk
  // operator: ψ_i(s, a)ᵀw, or φ[D_i(s, a)ᵀw] for a distributional library.
  py::array_t<double> ActionValues(py::handle obs,
                                   const std::vector<double>& w,
                                   const std::optional<std::string>& risk) {
    const Observation s = ObservationFrom(obs);
    CheckTask(w);
    const RiskOperator& r = Risk(risk);
    const int p = size(), a = spec().num_actions;
    py::array_t<double> out({p, a});
    for (int i = 0; i < p; ++i) {
      evaluator_.ActionValues(run_.library.at(i), s, w, r,
                              std::span<double>(out.mutable_data() + i * a, a));
    }
    return out;
  }

  // (action, policy, value): the (D)GPI choice of the library at s.
  py::tuple Choose(py::handle obs, const std::vector<double>& w,
                   const std::optional<std::string>& risk) {
    const Observation s = ObservationFrom(obs);
    CheckTask(w);
    const GpiChoice c = evaluator_.Choose(members_, s, w, Risk(risk));
    return py::make_tuple(c.action, c.policy, c.value);
  }

  py::dict Transfer(const std::vector<double>& w,
                    const std::optional<std::string>& risk, int episodes,
                    std::optional<int64_t> seed) {
    TransferOptions options;
    options.w = w;
    options.risk = risk.value_or("");
    options.episodes = episodes;
    options.seed = seed;
    TransferResult t;
    {
      py::gil_scoped_release release;
      StatusOr<TransferResult> result = dsf::Transfer(run_, options);
      if (!result.ok()) {
        throw StatusError(result.status().WithContext(run_.run_dir));
      }
      t = std::move(result).value();
    }
    py::dict d;
    d["w"] = ToArray<double>(t.w);
    d["risk"] = t.risk;
    d["seed"] = t.seed;
    d["episodes"] = t.eval.episodes;
    d["predicted"] = t.eval.predicted;
    d["return"] = t.eval.scalar_return;
    d["bias"] = t.eval.bias;
    d["discounted_return"] = ToArray<double>(t.eval.discounted_return);
    d["undiscounted_return"] = ToArray<double>(t.eval.undiscounted_return);
    d["optimal_return"] = t.optimal_return.has_value()
                              ? py::object(py::float_(*t.optimal_return))
                              : py::object(py::none());
    return d;
  }

  // The run's evaluation protocol on the library (`dsf eval`): its rows in
  // eval.csv's format and the means.
  py::dict Evaluate(int episodes) {
    SavedRunEvaluation e;
    {
      py::gil_scoped_release release;
      StatusOr<SavedRunEvaluation> result = EvaluateSavedRun(run_, episodes);
      if (!result.ok()) {
        throw StatusError(result.status().WithContext(run_.run_dir));
      }
      e = std::move(result).value();
    }
    py::dict d;
    d["iteration"] = e.iteration;
    d["episodes"] = e.episodes;
    d["expected_return"] = e.expected_return;
    d["undiscounted_return"] = e.undiscounted_return;
    d["predicted"] = e.predicted;
    d["csv"] = EvaluationCsv(e);
    return d;
  }

 private:
  Observation ObservationFrom(py::handle obs) const {
    const EnvSpec& s = spec();
    Observation out;
    if (py::isinstance<py::int_>(obs)) {  // numpy integers: made int in run.py
      const auto* tabular = dynamic_cast<const TabularEnv*>(observer_.get());
      if (tabular == nullptr) {
        ThrowIfError(Status::InvalidArgument(
            s.name + " is not a tabular environment: pass the observation "
                     "vector x (" + std::to_string(s.obs_dim) +
            " numbers), not a state index"));
      }
      const int state = obs.cast<int>();
      if (state < 0 || state >= s.num_states) {
        ThrowIfError(Status::InvalidArgument(
            "state " + std::to_string(state) + " is not one of the " +
            std::to_string(s.num_states) + " states of " + s.name));
      }
      tabular->Observe(state, &out);
      return out;
    }
    const auto x = py::array_t<float, py::array::c_style |
                                          py::array::forcecast>::ensure(obs);
    if (!x || x.ndim() != 1 || x.shape(0) != s.obs_dim) {
      ThrowIfError(Status::InvalidArgument(
          "an observation of " + s.name + " is a vector of " +
          std::to_string(s.obs_dim) + " numbers" +
          (s.num_states > 0 ? " or a state index" : "")));
    }
    if (s.num_states > 0 && run_.library.at(0).NumStates() > 0) {
      ThrowIfError(Status::InvalidArgument(
          "the library of '" + run_.run_dir + "' holds tabular policies, "
          "which read the state index: pass the state (an int, the "
          "observation of dsf.make_env('" + s.name + "')), not x"));
    }
    out.x.assign(x.data(), x.data() + s.obs_dim);
    return out;
  }

  void CheckTask(const std::vector<double>& w) const {
    const int d = spec().feature_dim;
    bool finite = true;
    for (double v : w) finite = finite && std::isfinite(v);
    if (static_cast<int>(w.size()) != d || !finite) {
      ThrowIfError(Status::InvalidArgument(
          "w must be " + std::to_string(d) + " finite numbers (one per "
          "feature of " + spec().name + "), got " +
          std::to_string(w.size()) + (finite ? "" : " with a non-finite one")));
    }
  }

  // The risk operator of a spec (made once and kept: the evaluator caches
  // bin weights by its address); none = the run's.
  const RiskOperator& Risk(const std::optional<std::string>& spec) {
    const RiskOperator* r = run_.risk.get();
    if (spec.has_value() && !spec->empty()) {
      auto it = risks_.find(*spec);
      if (it == risks_.end()) {
        StatusOr<std::unique_ptr<RiskOperator>> made = MakeRiskOperator(*spec);
        if (!made.ok()) throw StatusError(made.status().WithContext("risk"));
        it = risks_.emplace(*spec, std::move(made).value()).first;
      }
      r = it->second.get();
    }
    if (r->Name() != "neutral" && num_quantiles() == 0) {
      ThrowIfError(Status::InvalidArgument(
          "risk " + r->Name() + ": the library of '" + run_.run_dir +
          "' holds SF policies (learner \"" + run_.config.learner.kind +
          "\"), which have no distribution to take a risk of; use neutral "
          "or a distributional run (rdsfols, dgpi_wcpi)"));
    }
    return *r;
  }

  SavedRun run_;
  std::unique_ptr<Environment> observer_;  // tabular runs: encodes states
  std::vector<const Policy*> members_;
  GpiEvaluator evaluator_;
  std::map<std::string, std::unique_ptr<RiskOperator>> risks_;
};

}  // namespace

void BindSavedRun(py::module_& m) {
  py::class_<PySavedRun>(m, "SavedRun",
                         "The library of an outer-loop run directory.")
      .def(py::init<const std::string&>(), py::arg("run_dir"))
      .def_property_readonly("size", &PySavedRun::size)
      .def_property_readonly("iteration", &PySavedRun::iteration)
      .def_property_readonly("num_quantiles", &PySavedRun::num_quantiles)
      .def_property_readonly("risk", &PySavedRun::risk_name)
      .def_property_readonly("tasks", &PySavedRun::Tasks)
      .def("psi", &PySavedRun::Psi, py::arg("obs"))
      .def("quantiles", &PySavedRun::Quantiles, py::arg("obs"))
      .def("action_values", &PySavedRun::ActionValues, py::arg("obs"),
           py::arg("w"), py::arg("risk") = py::none())
      .def("choose", &PySavedRun::Choose, py::arg("obs"), py::arg("w"),
           py::arg("risk") = py::none())
      .def("transfer", &PySavedRun::Transfer, py::arg("w"),
           py::arg("risk") = py::none(), py::arg("episodes") = 0,
           py::arg("seed") = py::none())
      .def("evaluate", &PySavedRun::Evaluate, py::arg("episodes") = 0);
}

}  // namespace dsf::python
