// P networks of one architecture stacked along a leading P axis, evaluated
// for a batch of observations with one batched matmul per layer (docs/design.md
// §7: the library is evaluated in one call, not P separate forwards).
//
//   StackedSfNetworks   P SfNetworks:  obs [B, O]          → ψ   [P, B, A, D]
//   StackedDsfNetworks  P DsfNetworks: obs [B, O], τ [·, K] → D_τ [P, B, K, A,
//   D]
//
// Every linear layer y = x Wᵀ + b of the source networks is held as one
// weight [P, in, out] (Wᵀ per slot, so a batched matmul needs no transpose)
// and one bias [P, 1, out]. Set(p, net) copies one network into slot p
// (copy_, no reallocation). Inference only: everything runs under
// c10::InferenceMode, so results are inference tensors (no autograd).
//
// Forwards write into buffers owned by the object and return views of them:
// a result stays valid until the next call of the same method (or of one
// that calls it). Buffers are reallocated only when B grows. Not
// thread-safe: one object per thread.
#ifndef DSF_NN_STACKED_NETWORKS_H_
#define DSF_NN_STACKED_NETWORKS_H_

#include <torch/torch.h>

#include <vector>

#include "dsf/nn/networks.h"

namespace dsf {

class StackedSfNetworks {
 public:
  // P slots with the architecture of `like` (all zero until Set).
  // REQUIRES: num_networks >= 1.
  StackedSfNetworks(int num_networks, const SfNetwork& like);

  int size() const { return num_networks_; }
  int obs_dim() const { return obs_dim_; }
  int num_actions() const { return num_actions_; }
  int feature_dim() const { return feature_dim_; }

  // Whether `net` has this architecture (dimensions and every layer shape).
  bool Matches(const SfNetwork& net) const;

  // Copies net's parameters into slot p.
  // REQUIRES: 0 <= p < size(), Matches(net).
  void Set(int p, const SfNetwork& net);

  // ψ of every slot. REQUIRES: obs [B, obs_dim] float, B >= 1.
  // Returns [P, B, A, D] (contiguous).
  torch::Tensor Forward(const torch::Tensor& obs);

 private:
  int num_networks_;
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  std::vector<torch::Tensor> weight_;  // per layer [P, in, out]
  std::vector<torch::Tensor> bias_;    // per layer [P, 1, out]
  std::vector<torch::Tensor> act_;     // per layer output buffer [P, B, out]
};

class StackedDsfNetworks {
 public:
  // P slots with the architecture of `like` (all zero until Set).
  // REQUIRES: num_networks >= 1.
  StackedDsfNetworks(int num_networks, const DsfNetwork& like);

  int size() const { return num_networks_; }
  int obs_dim() const { return obs_dim_; }
  int num_actions() const { return num_actions_; }
  int feature_dim() const { return feature_dim_; }
  int hidden() const { return hidden_; }
  int num_cosines() const { return num_cosines_; }

  // Whether `net` has this architecture (dimensions, H and n_cos).
  bool Matches(const DsfNetwork& net) const;

  // Copies net's parameters into slot p.
  // REQUIRES: 0 <= p < size(), Matches(net).
  void Set(int p, const DsfNetwork& net);

  // State torso of every slot, ReLU(torso(obs)).
  // REQUIRES: obs [B, obs_dim] float. Returns e [P, B, H].
  torch::Tensor Embed(const torch::Tensor& obs);

  // τ-embedding of every slot, ReLU(Linear(cos(π i τ))); the cosines are
  // computed once for all slots. tau [T, K] is either one row per
  // observation (T = B) or one row shared by every observation (T = 1, e.g.
  // the K evaluation midpoints), which costs K rows instead of B·K.
  // REQUIRES: tau [T, K] float. Returns c [P, T, K, H].
  torch::Tensor TauEmbedding(const torch::Tensor& tau);

  // τ-embedding of every slot at its own fractions (FQF: each policy's
  // proposal for each observation).
  // REQUIRES: tau [P, B, K] float. Returns c [P, B, K, H].
  torch::Tensor SlotTauEmbedding(const torch::Tensor& tau);

  // D_τ from a torso and a τ-embedding of these parameters:
  // head(ReLU(hidden(e ⊙ c))).
  // REQUIRES: e [P, B, H]; c [P, T, K, H] with T = B or T = 1; both float
  // and not views of this object's own Quantiles result.
  // Returns [P, B, K, A, D] (contiguous).
  torch::Tensor Quantiles(const torch::Tensor& e, const torch::Tensor& c);

  // Quantiles(Embed(obs), TauEmbedding(tau)).
  // REQUIRES: obs [B, obs_dim], tau [B, K] or [1, K] float.
  // Returns [P, B, K, A, D].
  torch::Tensor Forward(const torch::Tensor& obs, const torch::Tensor& tau);

 private:
  int num_networks_;
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  int hidden_;
  int num_cosines_;
  // Layers torso, tau_embedding, hidden, head, as [P, in, out] / [P, 1, out].
  torch::Tensor torso_w_, torso_b_;
  torch::Tensor embed_w_, embed_b_;
  torch::Tensor hidden_w_, hidden_b_;
  torch::Tensor head_w_, head_b_;
  // Output buffers.
  torch::Tensor e_;    // [P, B, H]
  torch::Tensor c_;    // [P, T·K, H]
  torch::Tensor x_;    // [P, B, K, H]
  torch::Tensor h_;    // [P, B·K, H]
  torch::Tensor out_;  // [P, B·K, A·D]
};

}  // namespace dsf

#endif  // DSF_NN_STACKED_NETWORKS_H_
