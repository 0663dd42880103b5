// The quantile Huber loss ρ^κ_τ (Section 4 of the paper, Dabney et al. 2018)
// and its two DSF forms (docs/design.md §5.2), as pure functions on arrays.
//
// ρ^κ_τ(δ) = |τ − 1{δ < 0}| · L_κ(δ) / κ, with L_κ the Huber loss
// (½δ² for |δ| ≤ κ, κ(|δ| − ½κ) otherwise). κ = 0 is the plain quantile
// (pinball) loss |τ − 1{δ < 0}| · |δ|, its κ → 0 limit.
// δ = target − prediction throughout; every function REQUIRES kappa >= 0
// and overwrites a non-empty grad.
#ifndef DSF_DISTRIBUTIONAL_QUANTILE_LOSS_H_
#define DSF_DISTRIBUTIONAL_QUANTILE_LOSS_H_

#include <span>

namespace dsf {

// ρ^κ_τ(δ).
double QuantileHuber(double delta, double tau, double kappa);
// ∂ρ^κ_τ(δ)/∂δ.
double QuantileHuberDerivative(double delta, double tau, double kappa);

// J = Σ_j m_j Σ_k ρ^κ_{τ̂_k}(t_j − p_k) for one distribution:
// prediction p [N] at fractions tau_hat [N], targets t [M] with masses m [M]
// (the paper's J_Z uses m_j = τ_{j+1} − τ_j). If grad is non-empty it gets
// ∂J/∂p [N].
double QuantileHuberLoss(std::span<const double> pred,
                         std::span<const double> tau_hat,
                         std::span<const double> target,
                         std::span<const double> target_mass, double kappa,
                         std::span<double> grad = {});

// Marginal form: Σ_i over features of the loss of feature i's quantiles.
// pred [N*D] and target [M*D] are row-major (quantile, feature).
// grad, if non-empty, gets ∂J/∂pred [N*D].
double MarginalQuantileLoss(std::span<const double> pred,
                            std::span<const double> tau_hat,
                            std::span<const double> target,
                            std::span<const double> target_mass, int d,
                            double kappa, std::span<double> grad = {});

// Projected form (the paper's J_Z): the loss of the scalarized quantiles
// pred·w [N] against target·w [M]. grad, if non-empty, gets ∂J/∂pred [N*D].
double ProjectedQuantileLoss(std::span<const double> pred,
                             std::span<const double> tau_hat,
                             std::span<const double> target,
                             std::span<const double> target_mass,
                             std::span<const double> w, double kappa,
                             std::span<double> grad = {});

// ∂J/∂pred [N*D] of the marginal pinball loss (κ = 0) with M equally
// weighted targets sorted ascending in every feature, as a distributional
// Bellman target φ + γ·D(s', a') of sorted quantiles is. Equals the gradient
// of MarginalQuantileLoss(pred, tau_hat, target, 1/M each, d, 0) in
// O(N·D·log M) instead of O(N·M·D): ∂J/∂p_k = (1 − τ̂_k)·F_<(p_k) −
// τ̂_k·F_>(p_k), with F_< and F_> the fractions of targets below and above
// p_k. `scratch` needs M entries. REQUIRES: each target column sorted.
void MarginalPinballGradientSortedTargets(std::span<const double> pred,
                                          std::span<const double> tau_hat,
                                          std::span<const double> target,
                                          int d, std::span<double> scratch,
                                          std::span<double> grad);

}  // namespace dsf

#endif  // DSF_DISTRIBUTIONAL_QUANTILE_LOSS_H_
