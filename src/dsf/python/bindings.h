// The compiled half of the Python package `dsf` (docs/design.md §12): the
// module dsf._dsf, which python/dsf/ wraps in the Gymnasium API and in
// plain Python objects. One binding file per thing bound:
//
//   env_binding.cc   an Environment stepped from Python
//   run_binding.cc   a saved run's library: (D)GPI, ψ, quantiles, transfer
//   module.cc        the module, its errors, the registries and config check
#ifndef DSF_PYTHON_BINDINGS_H_
#define DSF_PYTHON_BINDINGS_H_

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <span>
#include <stdexcept>
#include <string>

#include "dsf/core/status.h"

namespace dsf::python {

// A failed Status on its way to Python: module.cc translates it into the
// exception class of its code (python/dsf/_errors.py) with the Status's
// message, the text the CLI prints after "error: ".
class StatusError : public std::runtime_error {
 public:
  explicit StatusError(const Status& status)
      : std::runtime_error(status.message()), code_(status.code()) {}
  StatusCode code() const { return code_; }

 private:
  StatusCode code_;
};

// Throws StatusError when status is not OK.
inline void ThrowIfError(const Status& status) {
  if (!status.ok()) throw StatusError(status);
}

// The value of a StatusOr, or a StatusError.
template <typename T>
T ValueOrThrow(StatusOr<T> result) {
  ThrowIfError(result.status());
  return std::move(result).value();
}

// A new 1-D numpy array holding a copy of x.
template <typename T>
pybind11::array_t<T> ToArray(std::span<const T> x) {
  pybind11::array_t<T> out(static_cast<pybind11::ssize_t>(x.size()));
  std::copy(x.begin(), x.end(), out.mutable_data());
  return out;
}

void BindEnvironment(pybind11::module_& m);
void BindSavedRun(pybind11::module_& m);

}  // namespace dsf::python

#endif  // DSF_PYTHON_BINDINGS_H_
