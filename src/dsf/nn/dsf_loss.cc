#include "dsf/nn/dsf_loss.h"

#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// Aborts unless t is a defined float tensor with sizes `want` (-1 matches
// any size); the message names the tensor and shows its shape.
void CheckShape(const torch::Tensor& t, std::initializer_list<int64_t> want,
                const char* name) {
  bool ok = t.defined() && t.scalar_type() == torch::kFloat &&
            t.dim() == static_cast<int64_t>(want.size());
  int64_t axis = 0;
  for (int64_t w : want) {
    if (ok && w != -1 && t.size(axis) != w) ok = false;
    ++axis;
  }
  if (ok) return;
  std::ostringstream msg;
  msg << name << " has shape "
      << (t.defined() ? t.sizes() : torch::IntArrayRef{}) << "; expected [";
  const char* sep = "";
  for (int64_t w : want) {
    msg << sep << (w == -1 ? std::string("*") : std::to_string(w));
    sep = ", ";
  }
  msg << "] float";
  internal::CheckFailed(__FILE__, __LINE__, msg.str());
}

// J per sample from TD errors delta [B, M, N, ...] with τ̂ broadcast along
// N and masses along M: Σ over every axis but B of m_j ρ_{τ̂_k}(δ).
torch::Tensor MassWeightedRhoSum(const torch::Tensor& delta,
                                 const torch::Tensor& tau_hat,
                                 const torch::Tensor& target_mass,
                                 double kappa) {
  const int64_t extra = delta.dim() - 3;  // 1 for [B, M, N, D], 0 for [B, M, N]
  std::vector<int64_t> tau_shape = {tau_hat.size(0), 1, tau_hat.size(1)};
  std::vector<int64_t> mass_shape = {target_mass.size(0), target_mass.size(1),
                                     1};
  for (int64_t e = 0; e < extra; ++e) {
    tau_shape.push_back(1);
    mass_shape.push_back(1);
  }
  const torch::Tensor rho =
      QuantileHuberRho(delta, tau_hat.view(tau_shape), kappa);  // [B, M, N(, D)]
  const torch::Tensor weighted = rho * target_mass.view(mass_shape);
  return weighted.flatten(1).sum(1);  // [B]
}

void CheckLossShapes(const torch::Tensor& pred, const torch::Tensor& tau_hat,
                     const torch::Tensor& target,
                     const torch::Tensor& target_mass) {
  CheckShape(pred, {-1, -1, -1}, "pred");
  const int64_t b = pred.size(0), n = pred.size(1), d = pred.size(2);
  CheckShape(tau_hat, {b, n}, "tau_hat");
  CheckShape(target, {b, -1, d}, "target");
  CheckShape(target_mass, {b, target.size(1)}, "target_mass");
}

}  // namespace

torch::Tensor QuantileHuberRho(const torch::Tensor& delta,
                               const torch::Tensor& tau, double kappa) {
  DSF_CHECK_GE(kappa, 0.0);
  // |τ − 1{δ < 0}|
  const torch::Tensor weight = (tau - (delta < 0).to(delta.scalar_type())).abs();
  const torch::Tensor a = delta.abs();
  if (kappa == 0.0) return weight * a;
  // L_κ(δ) / κ: ½δ²/κ inside [−κ, κ], |δ| − ½κ outside
  const torch::Tensor huber =
      torch::where(a <= kappa, (0.5 / kappa) * delta * delta, a - 0.5 * kappa);
  return weight * huber;
}

torch::Tensor MarginalTdErrors(const torch::Tensor& pred,
                               const torch::Tensor& target) {
  CheckShape(pred, {-1, -1, -1}, "pred");
  CheckShape(target, {pred.size(0), -1, pred.size(2)}, "target");
  return target.unsqueeze(2) - pred.unsqueeze(1);  // [B, M, N, D]
}

torch::Tensor MarginalQuantileLoss(const torch::Tensor& pred,
                                   const torch::Tensor& tau_hat,
                                   const torch::Tensor& target,
                                   const torch::Tensor& target_mass,
                                   double kappa) {
  CheckLossShapes(pred, tau_hat, target, target_mass);
  // δ^{jk}_i = t_{j,i} − p_{k,i}, summed over features and pairs
  const torch::Tensor delta = MarginalTdErrors(pred, target);  // [B, M, N, D]
  return MassWeightedRhoSum(delta, tau_hat, target_mass, kappa);  // [B]
}

torch::Tensor ProjectedQuantileLoss(const torch::Tensor& pred,
                                    const torch::Tensor& tau_hat,
                                    const torch::Tensor& target,
                                    const torch::Tensor& target_mass,
                                    const torch::Tensor& w, double kappa) {
  CheckLossShapes(pred, tau_hat, target, target_mass);
  CheckShape(w, {pred.size(2)}, "w");
  // scalarize: Z = Dᵀw
  const torch::Tensor z_pred = torch::matmul(pred, w);      // [B, N]
  const torch::Tensor z_target = torch::matmul(target, w);  // [B, M]
  // δ^{jk} = z_target_j − z_pred_k
  const torch::Tensor delta =
      z_target.unsqueeze(2) - z_pred.unsqueeze(1);  // [B, M, N]
  return MassWeightedRhoSum(delta, tau_hat, target_mass, kappa);  // [B]
}

StatusOr<DsfLossKind> ParseDsfLossKind(std::string_view name) {
  if (name == "both") return DsfLossKind::kBoth;
  if (name == "marginal") return DsfLossKind::kMarginal;
  if (name == "projected") return DsfLossKind::kProjected;
  return Status::InvalidArgument("unknown DSF loss \"" + std::string(name) +
                                 "\"; use both, marginal or projected");
}

torch::Tensor DsfSampleLoss(DsfLossKind kind, const torch::Tensor& pred,
                            const torch::Tensor& tau_hat,
                            const torch::Tensor& target,
                            const torch::Tensor& target_mass,
                            const torch::Tensor& w, double kappa) {
  switch (kind) {
    case DsfLossKind::kMarginal:
      return MarginalQuantileLoss(pred, tau_hat, target, target_mass,
                                  kappa);  // [B]
    case DsfLossKind::kProjected:
      return ProjectedQuantileLoss(pred, tau_hat, target, target_mass, w,
                                   kappa);  // [B]
    case DsfLossKind::kBoth:
      break;
  }
  return MarginalQuantileLoss(pred, tau_hat, target, target_mass, kappa) +
         ProjectedQuantileLoss(pred, tau_hat, target, target_mass, w,
                               kappa);  // [B]
}

torch::Tensor WeightedMeanLoss(const torch::Tensor& sample_loss,
                               const torch::Tensor& weights) {
  CheckShape(sample_loss, {-1}, "sample_loss");
  CheckShape(weights, {sample_loss.size(0)}, "weights");
  return (sample_loss * weights).mean();  // []
}

torch::Tensor FractionLoss(const torch::Tensor& tau,
                           const torch::Tensor& z_edges,
                           const torch::Tensor& z_hat,
                           const torch::Tensor& entropy, double entropy_coef) {
  CheckShape(tau, {-1, -1}, "tau");
  const int64_t b = tau.size(0);
  const int64_t n = tau.size(1) - 1;
  DSF_CHECK_GE(n, 1);
  DSF_CHECK_GE(entropy_coef, 0.0);
  CheckShape(z_edges, {b, n - 1}, "z_edges");
  CheckShape(z_hat, {b, n}, "z_hat");
  CheckShape(entropy, {b}, "entropy");
  // g_i = 2 F⁻¹(τ_i) − F⁻¹(τ̂_i) − F⁻¹(τ̂_{i−1}), i = 1..N−1 (no gradient)
  const torch::Tensor zh = z_hat.detach();
  const torch::Tensor g = 2.0 * z_edges.detach() - zh.narrow(1, 1, n - 1) -
                          zh.narrow(1, 0, n - 1);  // [B, N−1]
  // Σ_i g_i τ_i has ∂/∂τ_i = g_i
  const torch::Tensor interior = tau.narrow(1, 1, n - 1);  // [B, N−1]
  torch::Tensor loss = (g * interior).sum(1).mean();       // []
  if (entropy_coef > 0.0) loss = loss - entropy_coef * entropy.mean();
  return loss;
}

}  // namespace dsf
