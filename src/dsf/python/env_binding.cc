// dsf._dsf.Environment: one environment of the registry stepped from Python
// (python/dsf/env.py gives it the Gymnasium API).
//
// Seeds as `dsf rollout --seed S` does (experiments/rollout.cc): reset(S)
// makes Rng(S), splits the random-action stream off it, and every episode's
// reset draws from what remains; a reset without a seed continues that
// stream. So the same seed and actions give the same episodes, φ and flags
// as the rollout's CSV.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>

#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/tabular_env.h"
#include "dsf/python/bindings.h"

namespace py = pybind11;

namespace dsf::python {
namespace {

class PyEnvironment {
 public:
  explicit PyEnvironment(const std::string& spec)
      : env_(ValueOrThrow(MakeEnvironment(spec))) {}

  py::dict Spec() const {
    const EnvSpec& s = env_->Spec();
    py::dict d;
    d["name"] = s.name;
    d["obs_dim"] = s.obs_dim;
    d["num_actions"] = s.num_actions;
    d["feature_dim"] = s.feature_dim;
    d["num_states"] = s.num_states;
    d["max_steps"] = s.max_steps;
    d["gamma"] = s.gamma;
    return d;
  }

  // (x, state): the first observation of an episode.
  py::tuple Reset(std::optional<uint64_t> seed) {
    if (seed.has_value() || !seeded_) {
      const uint64_t s = seed.has_value() ? *seed : std::random_device{}();
      rng_ = Rng(s);
      rng_.Split();  // the rollout's random-action stream, unused here
      seeded_ = true;
    }
    env_->Reset(rng_, &ts_);
    running_ = true;
    return py::make_tuple(ToArray<float>(ts_.obs.x), ts_.obs.state);
  }

  // (x, phi, terminated, truncated, state) after one action.
  py::tuple Step(int action) {
    if (!running_) {
      ThrowIfError(Status::FailedPrecondition(
          seeded_ ? "step after the episode ended: call reset() first"
                  : "step before the first reset: call reset() first"));
    }
    const int n = env_->Spec().num_actions;
    if (action < 0 || action >= n) {
      ThrowIfError(Status::InvalidArgument(
          "action " + std::to_string(action) + " is not one of the " +
          std::to_string(n) + " actions 0.." + std::to_string(n - 1)));
    }
    env_->Step(action, &ts_);
    running_ = !(ts_.terminated || ts_.truncated);
    return py::make_tuple(ToArray<float>(ts_.obs.x), ToArray<double>(ts_.phi),
                          ts_.terminated, ts_.truncated, ts_.obs.state);
  }

  // The observation vector of a tabular state (what a step into it gives).
  py::array_t<float> Observe(int state) const {
    const auto* tabular = dynamic_cast<const TabularEnv*>(env_.get());
    if (tabular == nullptr) {
      ThrowIfError(Status::InvalidArgument(
          env_->Spec().name + " is not a tabular environment: it has no "
                              "state indices to observe"));
    }
    const int n = env_->Spec().num_states;
    if (state < 0 || state >= n) {
      ThrowIfError(Status::InvalidArgument(
          "state " + std::to_string(state) + " is not one of the " +
          std::to_string(n) + " states 0.." + std::to_string(n - 1)));
    }
    Observation obs;
    tabular->Observe(state, &obs);
    return ToArray<float>(obs.x);
  }

  // The control vector of an action; empty for the tabular environments.
  py::array_t<double> ControlOf(int action) const {
    const int n = env_->Spec().num_actions;
    if (action < 0 || action >= n) {
      ThrowIfError(Status::InvalidArgument(
          "action " + std::to_string(action) + " is not one of the " +
          std::to_string(n) + " actions 0.." + std::to_string(n - 1)));
    }
    return ToArray<double>(env_->ControlOf(action));
  }

 private:
  std::unique_ptr<Environment> env_;
  Rng rng_{0};
  bool seeded_ = false;
  bool running_ = false;
  TimeStep ts_;
};

}  // namespace

void BindEnvironment(py::module_& m) {
  py::class_<PyEnvironment>(m, "Environment",
                            "An environment of dsf's registry (`dsf envs`).")
      .def(py::init<const std::string&>(), py::arg("spec"))
      .def_property_readonly("spec", &PyEnvironment::Spec)
      .def("reset", &PyEnvironment::Reset, py::arg("seed") = py::none(),
           "Starts an episode: (x, state). A seed seeds it as `dsf rollout "
           "--seed` does; without one the episodes continue the stream.")
      .def("step", &PyEnvironment::Step, py::arg("action"),
           "One step: (x, phi, terminated, truncated, state).")
      .def("observe", &PyEnvironment::Observe, py::arg("state"),
           "The observation vector x of a tabular state.")
      .def("control_of", &PyEnvironment::ControlOf, py::arg("action"),
           "The control vector an action applies (empty when actions are "
           "not controls).");
}

}  // namespace dsf::python
