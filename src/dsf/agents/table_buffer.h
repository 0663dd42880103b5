// TableBuffer: the owned storage of a tabular learner's table (ψ or
// quantiles).
//
// A FourRoom ψ table is ~58 MB, but an agent touches only the states it
// visits. A zero-filled buffer comes from calloc, whose fresh pages the OS
// maps lazily as zeros, so starting a task costs nothing for unvisited
// states (a std::vector would write every page up front).
#ifndef DSF_AGENTS_TABLE_BUFFER_H_
#define DSF_AGENTS_TABLE_BUFFER_H_

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <new>
#include <span>
#include <vector>

namespace dsf {

class TableBuffer {
 public:
  TableBuffer() = default;
  // n entries, each equal to init.
  TableBuffer(size_t n, double init) : size_(n) {
    void* p = init == 0.0 ? std::calloc(n == 0 ? 1 : n, sizeof(double))
                          : std::malloc((n == 0 ? 1 : n) * sizeof(double));
    if (p == nullptr) throw std::bad_alloc();
    data_.reset(static_cast<double*>(p));
    if (init != 0.0) std::fill(data_.get(), data_.get() + n, init);
  }
  // A copy of values.
  explicit TableBuffer(std::span<const double> values)
      : TableBuffer(values.size(), 0.0) {
    std::copy(values.begin(), values.end(), data_.get());
  }

  size_t size() const { return size_; }
  double* data() { return data_.get(); }
  const double* data() const { return data_.get(); }
  std::span<double> span() { return {data_.get(), size_}; }
  std::span<const double> span() const { return {data_.get(), size_}; }

 private:
  struct Free {
    void operator()(double* p) const { std::free(p); }
  };
  std::unique_ptr<double[], Free> data_;
  size_t size_ = 0;
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABLE_BUFFER_H_
