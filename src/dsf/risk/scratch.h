// A per-call scratch array that lives on the stack for the quantile counts
// the hot paths use (N <= 256) and falls back to the heap beyond, so risk
// evaluation inside DGPI action selection never allocates.
#ifndef DSF_RISK_SCRATCH_H_
#define DSF_RISK_SCRATCH_H_

#include <array>
#include <cstddef>
#include <span>
#include <vector>

namespace dsf::internal {

class RiskScratch {
 public:
  static constexpr size_t kStackSize = 256;

  explicit RiskScratch(size_t n) : n_(n) {
    if (n > kStackSize) heap_.resize(n);
    data_ = n > kStackSize ? heap_.data() : stack_.data();
  }
  RiskScratch(const RiskScratch&) = delete;
  RiskScratch& operator=(const RiskScratch&) = delete;

  std::span<double> span() { return {data_, n_}; }

 private:
  std::array<double, kStackSize> stack_;  // left uninitialised on purpose
  std::vector<double> heap_;
  double* data_;
  size_t n_;
};

}  // namespace dsf::internal

#endif  // DSF_RISK_SCRATCH_H_
