// The module dsf._dsf (docs/design.md §12). Errors cross into Python as
// the exception class of their Status code, defined in python/dsf/_errors.py,
// with the message the CLI prints after "error: ".
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/envs/registry.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/provenance.h"
#include "dsf/experiments/run.h"
#include "dsf/experiments/sweep/sweep.h"
#include "dsf/python/bindings.h"
#include "dsf/risk/risk_operator.h"

namespace py = pybind11;

namespace dsf::python {
namespace {

const char* ExceptionName(StatusCode code) {
  switch (code) {
    case StatusCode::kInvalidArgument: return "InvalidArgument";
    case StatusCode::kNotFound: return "NotFound";
    case StatusCode::kFailedPrecondition: return "FailedPrecondition";
    case StatusCode::kIoError: return "IoError";
    case StatusCode::kInternal:
    case StatusCode::kOk: break;
  }
  return "Internal";
}

// The config of one run as `dsf train CONFIG --set ... --out OUT` reads it,
// validated whole: its run directory and resolved TOML.
py::dict CheckConfig(const std::string& path,
                     const std::vector<std::string>& sets,
                     const std::string& out_dir) {
  const RunConfig config =
      ValueOrThrow(LoadConfigOfOneRun(path, sets, out_dir));
  StatusOr<RunConfig> resolved = ResolveRunConfig(config);
  if (!resolved.ok()) throw StatusError(resolved.status().WithContext(path));
  py::dict d;
  d["run_dir"] = resolved->out_dir + "/" + RunName(*resolved);
  d["algorithm"] = resolved->algorithm;
  d["toml"] = WriteToml(FieldsOf(*resolved));
  return d;
}

// A sweep file as `dsf sweep FILE --out OUT` reads it: its directory and
// run names, in order.
py::dict CheckSweep(const std::string& path, const std::string& out_dir) {
  const SweepPlan plan = ValueOrThrow(LoadSweep(path, out_dir));
  std::vector<std::string> runs;
  for (const SweepRun& run : plan.runs) runs.push_back(run.name);
  py::dict d;
  d["dir"] = plan.dir;
  d["runs"] = runs;
  return d;
}

py::list Environments() {
  py::list out;
  for (const EnvInfo& info : ListEnvironments()) {
    py::dict d;
    d["name"] = info.name;
    d["help"] = info.help;
    d["parameters"] = info.parameters;
    out.append(d);
  }
  return out;
}

py::list Learners() {
  py::list out;
  for (const LearnerInfo& info : ListLearners()) {
    py::dict d;
    d["kind"] = info.kind;
    d["distributional"] = info.distributional;
    d["help"] = info.help;
    out.append(d);
  }
  return out;
}

}  // namespace
}  // namespace dsf::python

PYBIND11_MODULE(_dsf, m) {
  using namespace dsf::python;
  m.doc() = "dsf's C++ library; use it through the package dsf.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const StatusError& e) {
      const py::object errors = py::module_::import("dsf._errors");
      const py::object type = errors.attr(ExceptionName(e.code()));
      PyErr_SetObject(type.ptr(), py::str(e.what()).ptr());
    }
  });
  BindEnvironment(m);
  BindSavedRun(m);
  m.def("check_config", &CheckConfig, py::arg("path"), py::arg("sets"),
        py::arg("out_dir"));
  m.def("check_sweep", &CheckSweep, py::arg("path"), py::arg("out_dir"));
  m.def("environments", &Environments);
  m.def("learners", &Learners);
  m.def("risk_help", &dsf::RiskOperatorHelp);
  m.def("version_text", &dsf::VersionText);
  m.attr("__version__") = DSF_VERSION;
}
