// Risk operators φ[·] (Section 3.2 and Appendix F.3 of the paper,
// docs/design.md §6): maps from a quantile representation of a distribution to
// a scalar.
//
// A distribution is given by values z_k at points τ̂_k of bins [τ_k, τ_{k+1}].
// Distortion operators (neutral, Wang, CPW, CVaR) return the distorted
// expectation Σ_k [g(τ_{k+1}) − g(τ_k)] z_k with exact bin masses; VaR
// interpolates the quantile function at β; mean-variance is E − β·std.
// Values must be sorted (see SortQuantiles) before they are evaluated.
#ifndef DSF_RISK_RISK_OPERATOR_H_
#define DSF_RISK_RISK_OPERATOR_H_

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

class RiskOperator {
 public:
  virtual ~RiskOperator() = default;

  // The registry string that makes this operator, e.g. "cvar(0.25)".
  virtual std::string Name() const = 0;

  // True when the value is Σ_k c_k z_k for weights c that depend only on
  // the fractions (every operator but mean-variance).
  virtual bool IsLinear() const { return true; }

  // The weights c [N] with value = Σ_k c_k z_k for sorted z.
  // tau: [N+1] edges; tau_hat: [N] non-decreasing points.
  // REQUIRES: IsLinear().
  virtual void BinWeights(std::span<const double> tau,
                          std::span<const double> tau_hat,
                          std::span<double> c) const = 0;

  // The value of sorted quantile values z [N] at the given fractions.
  // The default is Σ_k c_k z_k with BinWeights. The built-in operators
  // allocate nothing here for N <= 256.
  virtual double Evaluate(std::span<const double> z,
                          std::span<const double> tau,
                          std::span<const double> tau_hat) const;
};

// Makes an operator from "name" or "name(beta)", e.g. "neutral",
// "mean_variance(0.1)", "var(0.25)", "wang(0.75)", "cpw(0.71)", "cvar(0.25)".
// A name without a parameter takes the paper's risk-averse value. Unknown
// names or out-of-range parameters return an error listing the operators.
StatusOr<std::unique_ptr<RiskOperator>> MakeRiskOperator(std::string_view spec);

// One line per operator: name, parameter, meaning, paper values.
std::string RiskOperatorHelp();

// The registry's operator names, in table order ("neutral", ..., "cvar").
std::vector<std::string> RiskOperatorNames();

// Monotone rearrangement: sorts each feature's N quantiles along τ.
// q is [N*D] row-major (quantile, feature).
void SortQuantiles(std::span<double> q, int d);

// The risk-adjusted SF vector ρ_φ = Σ_k c_k D_{τ̂_k} [D] of sorted quantiles
// q [N*D] (docs/design.md §6). For mean-variance (not linear) it is the mean
// vector.
std::vector<double> RiskAdjustedVector(const RiskOperator& op,
                                       std::span<const double> q, int d,
                                       std::span<const double> tau,
                                       std::span<const double> tau_hat);

// The same, written into out [D] without allocating (for N <= 256).
void RiskAdjustedVector(const RiskOperator& op, std::span<const double> q,
                        int d, std::span<const double> tau,
                        std::span<const double> tau_hat, std::span<double> out);

// φ[Dᵀw] for sorted quantiles q [N*D]: exact for every operator, including
// mean-variance (evaluated on the scalarized quantiles). REQUIRES: w >= 0.
double RiskValue(const RiskOperator& op, std::span<const double> q,
                 std::span<const double> w, std::span<const double> tau,
                 std::span<const double> tau_hat);

}  // namespace dsf

#endif  // DSF_RISK_RISK_OPERATOR_H_
