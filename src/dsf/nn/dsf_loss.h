// The DSFDQN losses on tensors (Section 4 and Algorithm 1 of the paper,
// docs/design.md §5.2): the quantile Huber loss in its marginal (per-feature)
// and projected (scalarized with w) forms, and the FQF fraction loss that
// trains the proposal net (Yang et al. 2019, Proposition 1).
//
// Batched counterparts of distributional/quantile_loss.h, with the same
// semantics: ρ^κ_τ(δ) = |τ − 1{δ < 0}| · L_κ(δ) / κ (κ = 0: the pinball
// loss |τ − 1{δ < 0}|·|δ|), δ = target − prediction, and for one sample
//   J = Σ_j m_j Σ_k ρ^κ_{τ̂_k}(t_j − p_k)
// with target masses m_j (1/M for fixed and sampled fractions, the bin
// masses τ_{j+1} − τ_j for proposed ones). Pure functions: no state, no
// parameters; every public function checks its shapes on entry and aborts
// (DSF_CHECK) on a mismatch, a programming error.
#ifndef DSF_NN_DSF_LOSS_H_
#define DSF_NN_DSF_LOSS_H_

#include <string>
#include <string_view>

#include <torch/torch.h>

#include "dsf/core/status.h"

namespace dsf {

// ρ^κ_τ(δ) elementwise. REQUIRES: kappa >= 0; tau broadcasts to delta.
torch::Tensor QuantileHuberRho(const torch::Tensor& delta,
                               const torch::Tensor& tau, double kappa);

// Pairwise per-feature TD errors δ^{jk}_i = target_{j,i} − pred_{k,i}.
// REQUIRES: pred [B, N, D], target [B, M, D]. Returns [B, M, N, D].
torch::Tensor MarginalTdErrors(const torch::Tensor& pred,
                               const torch::Tensor& target);

// Per-sample marginal loss Σ_i J(pred[:, :, i], target[:, :, i]) [B]: each
// feature's quantiles regressed on that feature's targets (what keeps D
// transferable to any w'). REQUIRES: pred [B, N, D] at tau_hat [B, N],
// target [B, M, D] with target_mass [B, M], kappa >= 0.
torch::Tensor MarginalQuantileLoss(const torch::Tensor& pred,
                                   const torch::Tensor& tau_hat,
                                   const torch::Tensor& target,
                                   const torch::Tensor& target_mass,
                                   double kappa);

// Per-sample projected loss J(pred·w, target·w) [B]: the paper's J_Z on the
// scalarized quantiles. Shapes as MarginalQuantileLoss; w [D].
torch::Tensor ProjectedQuantileLoss(const torch::Tensor& pred,
                                    const torch::Tensor& tau_hat,
                                    const torch::Tensor& target,
                                    const torch::Tensor& target_mass,
                                    const torch::Tensor& w, double kappa);

// Which terms the DSF loss has (docs/design.md §5.2), named as in configs.
enum class DsfLossKind { kBoth, kMarginal, kProjected };
StatusOr<DsfLossKind> ParseDsfLossKind(std::string_view name);

// The per-sample loss of `kind` [B]: marginal, projected, or their sum.
torch::Tensor DsfSampleLoss(DsfLossKind kind, const torch::Tensor& pred,
                            const torch::Tensor& tau_hat,
                            const torch::Tensor& target,
                            const torch::Tensor& target_mass,
                            const torch::Tensor& w, double kappa);

// The minibatch loss (1/B) Σ_b weights_b · sample_loss_b (a scalar), with
// importance weights [B] (all 1 for uniform replay).
// REQUIRES: sample_loss [B], weights [B].
torch::Tensor WeightedMeanLoss(const torch::Tensor& sample_loss,
                               const torch::Tensor& weights);

// The FQF fraction loss (Yang et al. 2019, Proposition 1) on scalarized
// quantiles Z = Dᵀw of the taken action:
//   ∂W1/∂τ_i = 2 F⁻¹(τ_i) − F⁻¹(τ̂_i) − F⁻¹(τ̂_{i−1}),  i = 1..N−1,
// as the surrogate (1/B) Σ_b Σ_i g_i·τ_i whose τ-gradient is that, minus
// entropy_coef · mean entropy (a bonus that keeps the bins from collapsing).
// z_edges are the quantile net's values at the interior edges τ_1..τ_{N−1}
// and z_hat at the midpoints τ̂_0..τ̂_{N−1}; both are detached here, so
// gradients reach only whatever made tau and entropy (the proposal net).
// REQUIRES: tau [B, N+1], z_edges [B, N−1], z_hat [B, N], entropy [B],
// entropy_coef >= 0. Returns a scalar.
torch::Tensor FractionLoss(const torch::Tensor& tau,
                           const torch::Tensor& z_edges,
                           const torch::Tensor& z_hat,
                           const torch::Tensor& entropy, double entropy_coef);

}  // namespace dsf

#endif  // DSF_NN_DSF_LOSS_H_
