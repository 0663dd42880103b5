// BinWeightCache: one risk operator at one fixed set of fractions, with its
// bin weights computed once.
//
// The tabular DSF learner and DGPI evaluation use the same K fixed fractions
// for every state and action, thousands of times per second; a distortion's
// weights c_k = g(τ_{k+1}) − g(τ_k) cost a Φ⁻¹ and a Φ per edge for Wang, a
// few pow for CPW. The cache pays that once, after which every value is a
// dot product. Sampled (IQN) or proposed (FQF) fractions change per call:
// use the free functions of risk_operator.h for those.
#ifndef DSF_RISK_BIN_WEIGHT_CACHE_H_
#define DSF_RISK_BIN_WEIGHT_CACHE_H_

#include <span>
#include <vector>

#include "dsf/risk/risk_operator.h"

namespace dsf {

class BinWeightCache {
 public:
  // tau: [N+1] edges; tau_hat: [N] non-decreasing points (copied).
  // REQUIRES: op outlives the cache.
  BinWeightCache(const RiskOperator& op, std::span<const double> tau,
                 std::span<const double> tau_hat);

  int size() const { return static_cast<int>(tau_hat_.size()); }
  const RiskOperator& op() const { return *op_; }
  std::span<const double> tau() const { return tau_; }
  std::span<const double> tau_hat() const { return tau_hat_; }

  // c [N]: the operator's bin weights when it is linear, the bin masses
  // τ_{k+1} − τ_k otherwise (what RiskAdjustedVector uses for mean-variance).
  std::span<const double> weights() const { return weights_; }

  // op.Evaluate(z, tau, tau_hat) for sorted z [N].
  double Evaluate(std::span<const double> z) const;

  // RiskValue(op, q, w, tau, tau_hat) for sorted q [N*D], w [D].
  // Allocates nothing for N <= 256.
  double RiskValue(std::span<const double> q, std::span<const double> w) const;

  // RiskAdjustedVector(op, q, d, tau, tau_hat) into out [D].
  void RiskAdjustedVector(std::span<const double> q, int d,
                          std::span<double> out) const;

 private:
  const RiskOperator* op_;
  std::vector<double> tau_;      // [N+1]
  std::vector<double> tau_hat_;  // [N]
  std::vector<double> weights_;  // [N]
};

}  // namespace dsf

#endif  // DSF_RISK_BIN_WEIGHT_CACHE_H_
