// The native FQF fraction proposal (Yang et al. 2019; docs/design.md §5.2,
// §10): FractionProposalNetImpl of nn/networks.h and the proposal's part of
// the "proposed" FractionStrategy (agents/dsfdqn_fractions.cc), on
// preallocated float32 buffers:
//   logits = MLP(e)                      [B, N]  H → hidden → hidden → N, ReLU
//   log p  = log_softmax(logits)         [B, N]
//   τ_0 = 0, τ_i = min(Σ_{j<i} p_j, 1), τ_N = 1   [B, N+1]
//   τ̂_k = (τ_k + τ_{k+1}) / 2            [B, N]
//   H(p) = −Σ_k p_k log p_k              [B]
// where e is the DSF torso embedding ReLU(torso(s)), read detached: no
// gradient of the proposal reaches the torso, so there is no input
// gradient.
//
// Training (ProposedStrategy::Objective, nn/dsf_loss.h FractionLoss): the
// proposal's loss is
//   L = (1/B) Σ_b Σ_{i=1}^{N−1} g_bi τ_bi − entropy_coef · (1/B) Σ_b H_b,
//   g_bi = 2 Z_b(τ_i) − Z_b(τ̂_i) − Z_b(τ̂_{i−1})     (FQF Proposition 1),
// Z = D_τ(s_b, a_b)ᵀw of the online DSF network at the sample's taken
// action a_b, with w the task being learned, computed without gradient.
// The proposal has its own Adam (lr 1e-5, torch's defaults otherwise), with
// no clipping and no step-size schedule, stepped after the quantile
// network's.
//
// Parameters live in one flat buffer in the order and layout of
// FractionProposalNetImpl's libtorch parameters(): mlp.0.weight [hidden,
// H], mlp.0.bias, mlp.2.weight [hidden, hidden], mlp.2.bias, mlp.4.weight
// [N, hidden], mlp.4.bias [N], row-major: the MlpShape {in H, hidden, 2
// hidden layers, out N} of nn/native/mlp.h. Copying to and from libtorch
// (the proposal archive of a policy file of kind 5, the learner state) is
// one memcpy per tensor. No heap allocation after construction
// (fraction_proposal_allocation_test.cc).
#ifndef DSF_NN_NATIVE_FRACTION_PROPOSAL_H_
#define DSF_NN_NATIVE_FRACTION_PROPOSAL_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/native/optim.h"

namespace dsf::native {

// The sizes of a proposal net (FractionProposalConfig and the DSF net's H).
struct ProposalShape {
  int embedding = 1;  // H, width of the torso embedding it reads
  int hidden = 128;   // width of its two hidden layers
  int fractions = 1;  // N, fractions proposed per state
  bool operator==(const ProposalShape&) const = default;

  // {in H, hidden, 2 hidden layers, out N}: the parameter layout.
  MlpShape mlp() const;
  int64_t NumParams() const { return mlp().NumParams(); }
};

// Aborts unless every size is >= 1.
void CheckProposalShape(const ProposalShape& shape);

// One forward's results for up to max_rows states, and what the backward
// reads. Row b of every array is state b.
class ProposalOutput {
 public:
  ProposalOutput(const ProposalShape& shape, int max_rows);

  int rows() const { return rows_; }  // states of the last forward, 0 before
  int max_rows() const { return max_rows_; }
  int fractions() const { return n_; }
  // [rows, N+1] edges τ_0 = 0 ≤ τ_1 ≤ ... ≤ τ_N = 1
  std::span<const float> tau() const { return Rows(tau_, n_ + 1); }
  // [rows, N−1] the interior edges τ_1..τ_{N−1}, contiguous: where the
  // quantile net is queried for the fraction loss
  std::span<const float> interior() const { return Rows(interior_, n_ - 1); }
  // [rows, N] midpoints τ̂_k = (τ_k + τ_{k+1}) / 2
  std::span<const float> tau_hat() const { return Rows(tau_hat_, n_); }
  // [rows, N] bin masses τ_{k+1} − τ_k (the target masses, tau.diff(1, 1))
  std::span<const float> mass() const { return Rows(mass_, n_); }
  // [rows] H(p) = −Σ p log p
  std::span<const float> entropy() const { return Rows(entropy_, 1); }
  // [rows, N] log_softmax(logits) and p = exp(log p)
  std::span<const float> log_p() const { return Rows(log_p_, n_); }
  std::span<const float> p() const { return Rows(p_, n_); }
  // [rows, N−1] Σ_{j<i} p_j before the clamp at 1, i = 1..N−1
  std::span<const float> cumulative() const { return Rows(cum_, n_ - 1); }

 private:
  friend void ProposeFractions(const ProposalShape&, std::span<const float>,
                               std::span<const float>, ProposalOutput&);
  friend class FractionProposal;
  std::span<const float> Rows(const std::vector<float>& v, int width) const {
    return std::span<const float>(v).first(static_cast<size_t>(rows_) * width);
  }

  ProposalShape shape_;
  int n_;
  int max_rows_;
  int rows_ = 0;
  MlpActivations acts_;          // [rows, hidden] twice
  std::vector<float> log_p_;     // [rows, N] logits, then log p in place
  std::vector<float> p_;         // [rows, N]
  std::vector<float> cum_;       // [rows, N−1]
  std::vector<float> tau_;       // [rows, N+1]
  std::vector<float> interior_;  // [rows, N−1]
  std::vector<float> tau_hat_;   // [rows, N]
  std::vector<float> mass_;      // [rows, N]
  std::vector<float> entropy_;   // [rows]
};

// The proposal of the parameters `params` (layout above) for the states
// whose torso embeddings are `embedding` [rows, H] row-major, into out, as
// FractionProposalNetImpl::forward computes it: log_softmax with the row's
// maximum subtracted, p = exp(log p), the cumulative sums accumulated in
// double and rounded to float (as libtorch's CPU cumsum), the interior
// edges clamped at 1 (the float masses can sum past 1), τ_0 and τ_N
// exactly 0 and 1.
// REQUIRES (aborts with the sizes otherwise): params.size() ==
// shape.NumParams(); embedding.size() a multiple of H; 1 <= rows <=
// out.max_rows(); out made for this shape.
void ProposeFractions(const ProposalShape& shape, std::span<const float> params,
                      std::span<const float> embedding, ProposalOutput& out);

// ∂L/∂τ_i for the interior edges, as autograd forms it from FractionLoss:
//   d_interior_bi = (1/B) · ((2 z_edges_bi − z_hat_b,i) − z_hat_b,i−1),
// i = 1..N−1, with B = rows. z_hat [B, N] are the quantile net's scalarized
// values at the midpoints τ̂_0..τ̂_{N−1} (the prediction of the quantile
// loss, pred·w); z_edges its values at the interior edges τ_1..τ_{N−1},
// [B, N−1], as the torch path queries it, or at all edges τ_0..τ_N, [B,
// N+1], whose two ends are not read. Both are values of the online
// network at the taken action, detached.
// REQUIRES: z_hat [B·N], B >= 1; z_edges [B·(N−1)] or [B·(N+1)];
// d_interior [B·(N−1)].
void FractionLossGradient(std::span<const float> z_edges,
                          std::span<const float> z_hat, int n,
                          std::span<float> d_interior);

// ∂L/∂logits [rows, N] of a forward `fwd`, for
//   L = Σ_b Σ_i d_interior_bi τ_bi − entropy_coef · (1/B) Σ_b H_b,
// through the clamp (no gradient where the unclamped sum exceeds 1, as
// clamp_max), the cumulative sum, exp and log_softmax, B = fwd.rows().
// REQUIRES: d_interior [B·(N−1)], d_logits [B·N], entropy_coef >= 0.
void FractionsBackward(const ProposalOutput& fwd,
                       std::span<const float> d_interior, double entropy_coef,
                       std::span<float> d_logits);

// Everything the proposal of one task needs (FractionProposalConfig, the
// DSF net's H and the batch size).
struct FractionProposalSettings {
  int embedding_dim = 256;    // H of the DSF torso
  int hidden = 128;           // width of its two hidden layers
  int num_fractions = 32;     // N
  int batch_size = 256;       // B, states per training forward (at most)
  double lr = 1e-5;           // its own Adam step size (FQF paper)
  double entropy_coef = 0.0;  // weight of the entropy bonus; 0 = off
  AdamSettings adam;          // torch's Adam defaults
};

// The proposal net of one task with its gradient, its Adam and the buffers
// of a training forward and backward. Not thread-safe.
class FractionProposal {
 public:
  // Allocates everything. REQUIRES: every size >= 1, lr > 0,
  // entropy_coef >= 0.
  explicit FractionProposal(const FractionProposalSettings& settings);

  // A fresh task: parameters drawn from rng as torch::nn::Linear draws them
  // (InitMlp), a fresh Adam.
  void Reset(Rng& rng);

  // The training forward on the torso embeddings [rows, H] of the sampled
  // states (1 <= rows <= batch_size), kept (a copy of the embedding
  // included) for Backward. Returns its output.
  const ProposalOutput& Forward(std::span<const float> embedding);

  // The proposal of these parameters for other states (s', acting) into
  // out; the training forward is left alone.
  void Evaluate(std::span<const float> embedding, ProposalOutput& out) const;

  // grad() ← ∂L/∂θ (overwritten) of the last Forward, L as in
  // FractionsBackward with the settings' entropy_coef; d_interior
  // [rows·(N−1)] is ∂L/∂τ_i (FractionLossGradient).
  void Backward(std::span<const float> d_interior);

  // One Adam step of grad() at settings().lr.
  void Step();

  const FractionProposalSettings& settings() const { return settings_; }
  const ProposalShape& shape() const { return shape_; }
  const ProposalOutput& output() const { return train_; }
  // Parameters in the layout above; writable for checkpoints and tests.
  std::span<float> params() { return params_; }
  std::span<const float> params() const { return params_; }
  std::span<float> grad() { return grad_; }
  std::span<const float> grad() const { return grad_; }
  AdamState& adam() { return adam_; }
  const AdamState& adam() const { return adam_; }

 private:
  FractionProposalSettings settings_;
  ProposalShape shape_;
  std::vector<float> params_;  // [P]
  std::vector<float> grad_;    // [P]
  AdamState adam_;
  ProposalOutput train_;          // the last Forward
  std::vector<float> embedding_;  // [B, H] its input
  std::vector<float> d_logits_;   // [B, N]
  std::vector<float> d_hidden_;   // [B, hidden]
  std::vector<float> d_scratch_;  // [B, hidden]
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_FRACTION_PROPOSAL_H_
