// Neural networks of the deep learners (docs/design.md §5.1, §5.2), in
// libtorch.
//
//   SfNetwork            MLP(obs → H → ... → H → A·D): successor features ψ.
//   DsfNetwork           IQN-style quantile network over τ: D_τ(s, a) ∈ R^D.
//   FractionProposalNet  FQF proposal of the fractions τ from the torso
//                        embedding (Yang et al. 2019).
//
// Shapes use the axis letters of docs/design.md §2: B batch, A actions, N
// fractions, D feature dim, H hidden width. Every forward checks the shapes
// (and float dtype) of its inputs on entry and aborts with the offending
// shape when they are wrong: a wrong shape is a programming error.
#ifndef DSF_NN_NETWORKS_H_
#define DSF_NN_NETWORKS_H_

#include <torch/nn.h>

#include <span>

#include "dsf/nn/network_config.h"

namespace dsf {

// cos(π i τ) for i = 1..n_cos (docs/design.md §5.2, IQN's embedding).
// REQUIRES: tau [B, N] float, n_cos >= 1. Returns [B, N, n_cos].
torch::Tensor CosineEmbedding(const torch::Tensor& tau, int n_cos = 64);

// ---------------------------------------------------------------------------
// SF network (SFDQN, Barreto et al. 2017).

class SfNetworkImpl : public torch::nn::Module {
 public:
  SfNetworkImpl(int obs_dim, int num_actions, int feature_dim,
                const SfNetworkConfig& config = {});

  // REQUIRES: obs [B, obs_dim] float. Returns ψ [B, A, D].
  torch::Tensor forward(const torch::Tensor& obs);

  int obs_dim() const { return obs_dim_; }
  int num_actions() const { return num_actions_; }
  int feature_dim() const { return feature_dim_; }
  const SfNetworkConfig& config() const { return config_; }

 private:
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  SfNetworkConfig config_;
  torch::nn::Sequential mlp_;
};
TORCH_MODULE(SfNetwork);

// ---------------------------------------------------------------------------
// DSF network (DSFDQN, docs/design.md §5.2):
//   e   = ReLU(torso(obs))                      [B, H]
//   c   = ReLU(tau_embedding(cos(π i τ)))       [B, N, H]
//   h   = ReLU(hidden(e ⊙ c))                   [B, N, H]
//   D_τ = head(h)                               [B, N, A, D]

class DsfNetworkImpl : public torch::nn::Module {
 public:
  DsfNetworkImpl(int obs_dim, int num_actions, int feature_dim,
                 const DsfNetworkConfig& config = {});

  // State torso embedding, the input of the FQF proposal net.
  // REQUIRES: obs [B, obs_dim] float. Returns [B, H].
  torch::Tensor Embed(const torch::Tensor& obs);

  // Quantiles from a torso embedding, so that one embedding serves both the
  // proposal net and the quantile head.
  // REQUIRES: embedding [B, H], tau [B, N] float. Returns D_τ [B, N, A, D].
  torch::Tensor Quantiles(const torch::Tensor& embedding,
                          const torch::Tensor& tau);

  // Quantiles(Embed(obs), tau).
  // REQUIRES: obs [B, obs_dim], tau [B, N] float. Returns D_τ [B, N, A, D].
  torch::Tensor forward(const torch::Tensor& obs, const torch::Tensor& tau);

  int obs_dim() const { return obs_dim_; }
  int num_actions() const { return num_actions_; }
  int feature_dim() const { return feature_dim_; }
  int hidden() const { return config_.hidden; }
  const DsfNetworkConfig& config() const { return config_; }

 private:
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  DsfNetworkConfig config_;
  torch::nn::Linear torso_{nullptr};
  torch::nn::Linear tau_embedding_{nullptr};
  torch::nn::Linear hidden_{nullptr};
  torch::nn::Linear head_{nullptr};
};
TORCH_MODULE(DsfNetwork);

// ---------------------------------------------------------------------------
// FQF fraction proposal net (Yang et al. 2019; docs/design.md §5.2):
// MLP(H → 128 → 128 → N) → softmax → cumulative fractions. It has its own
// optimizer and is trained only by the fraction loss, so it reads a detached
// copy of the torso embedding: no gradient flows from it into the torso.

struct ProposedFractions {
  torch::Tensor tau;      // [B, N+1] edges, τ_0 = 0 < τ_1 < ... < τ_N = 1
  torch::Tensor tau_hat;  // [B, N] midpoints (τ_k + τ_{k+1}) / 2
  torch::Tensor entropy;  // [B] entropy of the softmax, in [0, log N]
};

// Proposed edges tau [B, N+1] (float, on any device) in double on the CPU,
// as the risk operators take them: the edges into edges [B·(N+1)] and
// their bin midpoints (BinMidpoints of the double edges) into midpoints
// [B·N], row-major.
void ProposedFractionsInDouble(const torch::Tensor& tau,
                               std::span<double> edges,
                               std::span<double> midpoints);

class FractionProposalNetImpl : public torch::nn::Module {
 public:
  // `embedding_dim` is H of the DsfNetwork whose torso feeds it.
  FractionProposalNetImpl(int embedding_dim,
                          const FractionProposalConfig& config = {});

  // REQUIRES: embedding [B, embedding_dim] float (detached here).
  // τ_0 and τ_N are exactly 0 and 1; gradients reach the net through the
  // interior edges, the midpoints and the entropy.
  ProposedFractions forward(const torch::Tensor& embedding);

  int embedding_dim() const { return embedding_dim_; }
  int num_fractions() const { return config_.num_fractions; }
  int hidden() const { return config_.hidden; }

 private:
  int embedding_dim_;
  FractionProposalConfig config_;
  torch::nn::Sequential mlp_;
};
TORCH_MODULE(FractionProposalNet);

}  // namespace dsf

#endif  // DSF_NN_NETWORKS_H_
