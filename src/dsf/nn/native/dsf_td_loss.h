// The DSFDQN quantile Huber loss of nn/dsf_loss.h (docs/design.md §5.2) on
// float32 buffers, with its gradient: the native engine's loss.
//
// For one sample b with predictions p [N, D] at fractions τ̂ [N], targets
// t [M, D] with masses m [M], ρ^κ_τ(δ) = |τ − 1{δ < 0}| · L_κ(δ)/κ
// (κ = 0: |τ − 1{δ < 0}|·|δ|) and δ = target − prediction:
//   marginal   L_b = Σ_i Σ_j m_j Σ_k ρ_{τ̂_k}(t_{j,i} − p_{k,i}),
//   projected  L_b = Σ_j m_j Σ_k ρ_{τ̂_k}(t_jᵀw − p_kᵀw),
//   both       their sum;
// the minibatch loss (1/B) Σ_b weight_b L_b (WeightedMeanLoss).
#ifndef DSF_NN_NATIVE_DSF_TD_LOSS_H_
#define DSF_NN_NATIVE_DSF_TD_LOSS_H_

#include <cstdint>
#include <span>

namespace dsf::native {

// Which terms the loss has (DsfLossKind of nn/dsf_loss.h).
enum class DsfTdLossKind { kBoth, kMarginal, kProjected };

struct DsfTdLossShape {
  int batch = 1;      // B
  int fractions = 1;  // N, predictions per sample
  int targets = 1;    // M, targets per sample
  int features = 1;   // D
  // Floats of scratch DsfTdLoss needs: [D, M] + [M] + [N].
  int64_t ScratchSize() const {
    return int64_t{features} * targets + targets + fractions;
  }
};

// The loss of `kind` and its gradient. Inputs: pred [B, N, D], tau_hat [B,
// N], target [B, M, D], mass [B, M], w [D], weights [B] (importance
// weights), kappa >= 0. Writes sample_loss [B] (L_b, the priorities),
// grad [B, N, D] = ∂loss/∂pred, and uses scratch (ScratchSize()). Returns
// the minibatch loss. Allocates nothing.
double DsfTdLoss(DsfTdLossKind kind, const DsfTdLossShape& shape,
                 std::span<const float> pred, std::span<const float> tau_hat,
                 std::span<const float> target, std::span<const float> mass,
                 std::span<const float> w, std::span<const float> weights,
                 double kappa, std::span<float> sample_loss,
                 std::span<float> grad, std::span<float> scratch);

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_DSF_TD_LOSS_H_
