#include "dsf/risk/bin_weight_cache.h"

#include <algorithm>

#include "dsf/core/check.h"
#include "dsf/risk/scratch.h"

namespace dsf {

BinWeightCache::BinWeightCache(const RiskOperator& op,
                               std::span<const double> tau,
                               std::span<const double> tau_hat)
    : op_(&op),
      tau_(tau.begin(), tau.end()),
      tau_hat_(tau_hat.begin(), tau_hat.end()),
      weights_(tau_hat.size()) {
  DSF_CHECK_GT(tau_hat.size(), 0u);
  DSF_CHECK_EQ(tau.size(), tau_hat.size() + 1);
  if (op.IsLinear()) {
    op.BinWeights(tau_, tau_hat_, weights_);
  } else {
    for (size_t k = 0; k < weights_.size(); ++k) {
      weights_[k] = tau_[k + 1] - tau_[k];
    }
  }
}

double BinWeightCache::Evaluate(std::span<const double> z) const {
  DSF_CHECK_EQ(z.size(), weights_.size());
  if (!op_->IsLinear()) return op_->Evaluate(z, tau_, tau_hat_);
  double value = 0.0;
  for (size_t k = 0; k < z.size(); ++k) value += weights_[k] * z[k];
  return value;
}

double BinWeightCache::RiskValue(std::span<const double> q,
                                 std::span<const double> w) const {
  const size_t n = weights_.size();
  const size_t d = w.size();
  DSF_CHECK_EQ(q.size(), n * d);

  // z [N] = q [N, D] · w [D], sorted as the free RiskValue does
  internal::RiskScratch scratch(n);
  std::span<double> z = scratch.span();
  for (size_t k = 0; k < n; ++k) {
    double s = 0.0;
    for (size_t i = 0; i < d; ++i) s += q[k * d + i] * w[i];
    z[k] = s;
  }
  if (!std::is_sorted(z.begin(), z.end())) std::sort(z.begin(), z.end());
  return Evaluate(z);
}

void BinWeightCache::RiskAdjustedVector(std::span<const double> q, int d,
                                        std::span<double> out) const {
  const size_t n = weights_.size();
  DSF_CHECK_EQ(q.size(), n * d);
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(d));
  // ρ [D] = Σ_k c_k q_k
  std::fill(out.begin(), out.end(), 0.0);
  for (size_t k = 0; k < n; ++k) {
    for (int i = 0; i < d; ++i) out[i] += weights_[k] * q[k * d + i];
  }
}

}  // namespace dsf
