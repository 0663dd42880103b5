#include "dsf/distributional/quantile_loss.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// Scalarized quantiles live on the stack up to this many, on the heap beyond.
constexpr size_t kStackSize = 256;

class Scratch {
 public:
  explicit Scratch(size_t n) : n_(n) {
    if (n > kStackSize) heap_.resize(n);
    data_ = n > kStackSize ? heap_.data() : stack_.data();
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  double* data() { return data_; }
  std::span<double> span() { return {data_, n_}; }

 private:
  std::array<double, kStackSize> stack_;  // left uninitialised on purpose
  std::vector<double> heap_;
  double* data_;
  size_t n_;
};

// ρ^κ_τ(δ) and its derivative without the κ >= 0 check (done by callers).
inline double Rho(double delta, double tau, double kappa) {
  const double weight = delta < 0.0 ? 1.0 - tau : tau;  // |τ − 1{δ < 0}|
  const double a = std::abs(delta);
  if (kappa == 0.0) return weight * a;
  const double huber =
      a <= kappa ? 0.5 * delta * delta : kappa * (a - 0.5 * kappa);
  return weight * huber / kappa;
}

inline double RhoDerivative(double delta, double tau, double kappa) {
  if (delta == 0.0) return 0.0;
  const double weight = delta < 0.0 ? 1.0 - tau : tau;
  const double sign = delta < 0.0 ? -1.0 : 1.0;
  if (kappa == 0.0 || std::abs(delta) > kappa) return weight * sign;
  return weight * delta / kappa;
}

// J = Σ_j m_j Σ_k ρ^κ_{τ̂_k}(t_j − p_k) over strided arrays:
// p_k = pred[k * ps], t_j = target[j * ts], and, when grad is not null,
// grad[k * ps] = ∂J/∂p_k.
double LossKernel(const double* pred, size_t ps,
                  std::span<const double> tau_hat, const double* target,
                  size_t ts, std::span<const double> target_mass, double kappa,
                  double* grad) {
  const size_t n = tau_hat.size();
  const size_t m = target_mass.size();
  double loss = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double p = pred[k * ps];
    double loss_k = 0.0;
    double grad_k = 0.0;
    for (size_t j = 0; j < m; ++j) {
      // δ^{jk} = t_j − p_k
      const double delta = target[j * ts] - p;
      loss_k += target_mass[j] * Rho(delta, tau_hat[k], kappa);
      if (grad != nullptr) {
        grad_k += target_mass[j] * RhoDerivative(delta, tau_hat[k], kappa);
      }
    }
    loss += loss_k;
    // ∂δ/∂p = −1
    if (grad != nullptr) grad[k * ps] = -grad_k;
  }
  return loss;
}

}  // namespace

double QuantileHuber(double delta, double tau, double kappa) {
  DSF_CHECK_GE(kappa, 0.0);
  return Rho(delta, tau, kappa);
}

double QuantileHuberDerivative(double delta, double tau, double kappa) {
  DSF_CHECK_GE(kappa, 0.0);
  return RhoDerivative(delta, tau, kappa);
}

double QuantileHuberLoss(std::span<const double> pred,
                         std::span<const double> tau_hat,
                         std::span<const double> target,
                         std::span<const double> target_mass, double kappa,
                         std::span<double> grad) {
  DSF_CHECK_GE(kappa, 0.0);
  DSF_CHECK_EQ(pred.size(), tau_hat.size());        // [N]
  DSF_CHECK_EQ(target.size(), target_mass.size());  // [M]
  if (!grad.empty()) DSF_CHECK_EQ(grad.size(), pred.size());
  return LossKernel(pred.data(), 1, tau_hat, target.data(), 1, target_mass,
                    kappa, grad.empty() ? nullptr : grad.data());
}

double MarginalQuantileLoss(std::span<const double> pred,
                            std::span<const double> tau_hat,
                            std::span<const double> target,
                            std::span<const double> target_mass, int d,
                            double kappa, std::span<double> grad) {
  DSF_CHECK_GE(kappa, 0.0);
  DSF_CHECK_GT(d, 0);
  const size_t dd = static_cast<size_t>(d);
  DSF_CHECK_EQ(pred.size(), tau_hat.size() * dd);             // [N, D]
  DSF_CHECK_EQ(target.size(), target_mass.size() * dd);       // [M, D]
  if (!grad.empty()) DSF_CHECK_EQ(grad.size(), pred.size());  // [N, D]

  // Σ_i J(pred[:, i], target[:, i]): δ^{jk}_i = t_{j,i} − p_{k,i}
  double loss = 0.0;
  for (size_t i = 0; i < dd; ++i) {
    loss += LossKernel(pred.data() + i, dd, tau_hat, target.data() + i, dd,
                       target_mass, kappa,
                       grad.empty() ? nullptr : grad.data() + i);
  }
  return loss;
}

double ProjectedQuantileLoss(std::span<const double> pred,
                             std::span<const double> tau_hat,
                             std::span<const double> target,
                             std::span<const double> target_mass,
                             std::span<const double> w, double kappa,
                             std::span<double> grad) {
  DSF_CHECK_GE(kappa, 0.0);
  const size_t n = tau_hat.size();
  const size_t m = target_mass.size();
  const size_t d = w.size();
  DSF_CHECK_GT(d, 0u);
  DSF_CHECK_EQ(pred.size(), n * d);                           // [N, D]
  DSF_CHECK_EQ(target.size(), m * d);                         // [M, D]
  if (!grad.empty()) DSF_CHECK_EQ(grad.size(), pred.size());  // [N, D]

  // scalarize: z_pred [N] = pred·w, z_target [M] = target·w
  Scratch z_pred(n);
  Scratch z_target(m);
  for (size_t k = 0; k < n; ++k) {
    double s = 0.0;
    for (size_t i = 0; i < d; ++i) s += pred[k * d + i] * w[i];
    z_pred.data()[k] = s;
  }
  for (size_t j = 0; j < m; ++j) {
    double s = 0.0;
    for (size_t i = 0; i < d; ++i) s += target[j * d + i] * w[i];
    z_target.data()[j] = s;
  }

  // the paper's J_Z on the scalarized quantiles; ∂J/∂z_pred [N]
  Scratch grad_z(grad.empty() ? 0 : n);
  const double loss =
      LossKernel(z_pred.data(), 1, tau_hat, z_target.data(), 1, target_mass,
                 kappa, grad.empty() ? nullptr : grad_z.data());

  // chain rule: ∂J/∂pred_{k,i} = w_i ∂J/∂z_k   [N, D]
  if (!grad.empty()) {
    for (size_t k = 0; k < n; ++k) {
      for (size_t i = 0; i < d; ++i) grad[k * d + i] = w[i] * grad_z.data()[k];
    }
  }
  return loss;
}

void MarginalPinballGradientSortedTargets(std::span<const double> pred,
                                          std::span<const double> tau_hat,
                                          std::span<const double> target,
                                          int d, std::span<double> scratch,
                                          std::span<double> grad) {
  DSF_CHECK_GT(d, 0);
  const size_t n = tau_hat.size();
  const size_t m = target.size() / d;
  DSF_CHECK_EQ(pred.size(), n * d);
  DSF_CHECK_EQ(target.size(), m * d);
  DSF_CHECK_EQ(grad.size(), n * d);
  DSF_CHECK_GE(scratch.size(), m);
  DSF_CHECK_GT(m, 0u);
  const double inv_m = 1.0 / static_cast<double>(m);
  for (int i = 0; i < d; ++i) {
    // feature i's targets, contiguous for binary search [M]
    double* column = scratch.data();
    for (size_t j = 0; j < m; ++j) column[j] = target[j * d + i];
    DSF_CHECK_MSG(std::is_sorted(column, column + m),
                  "targets of feature " << i << " are not sorted");
    for (size_t k = 0; k < n; ++k) {
      const double p = pred[k * d + i];
      // targets equal to p_k have δ = 0 and contribute nothing
      const double below = static_cast<double>(
          std::lower_bound(column, column + m, p) - column);
      const double above = static_cast<double>(
          column + m - std::upper_bound(column, column + m, p));
      grad[k * d + i] =
          ((1.0 - tau_hat[k]) * below - tau_hat[k] * above) * inv_m;
    }
  }
}

}  // namespace dsf
