// The native DSF network (docs/design.md §5.2, §10): DsfNetworkImpl of
// nn/networks.h on preallocated float32 buffers with direct sgemm calls,
//   e   = ReLU(x W_tᵀ + b_t)                        [B, H]   torso
//   c   = ReLU(cos(π i τ) W_eᵀ + b_e), i = 1..C     [B·N, H] τ-embedding
//   h   = ReLU((e ⊙ c) W_hᵀ + b_h)                  [B·N, H] hidden layer
//   D_τ = h W_oᵀ + b_o                              [B·N, A·D] head
// with row b·N + k the state b at its k-th fraction.
//
// Parameters live in one flat buffer in the order and layout of
// DsfNetworkImpl's libtorch parameters(): torso.weight [H, O], torso.bias
// [H], tau_embedding.weight [H, C], tau_embedding.bias [H], hidden.weight
// [H, H], hidden.bias [H], head.weight [A·D, H], head.bias [A·D], row-major,
// so copying to and from libtorch is one memcpy per tensor.
#ifndef DSF_NN_NATIVE_DSF_NET_H_
#define DSF_NN_NATIVE_DSF_NET_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/rng.h"

namespace dsf::native {

struct DsfShape {
  int obs = 1;       // O
  int actions = 1;   // A
  int features = 1;  // D
  int hidden = 1;    // H, torso, τ-embedding and hidden layer width
  int cosines = 64;  // C, cos(π i τ) for i = 1..C
  bool operator==(const DsfShape&) const = default;

  int out() const { return actions * features; }
  // The four Linear layers, in parameters() order.
  enum Layer { kTorso = 0, kEmbedding = 1, kHidden = 2, kHead = 3 };
  static constexpr int kLayers = 4;
  int FanIn(int layer) const;
  int FanOut(int layer) const;
  // Offsets of a layer's weight [FanOut, FanIn] and bias [FanOut] in the
  // flat buffer, and its length.
  int64_t WeightOffset(int layer) const;
  int64_t BiasOffset(int layer) const;
  int64_t NumParams() const;
};

// Aborts unless every size is >= 1.
void CheckDsfShape(const DsfShape& shape);

// Fresh parameters as torch::nn::Linear's reset_parameters draws them
// (InitMlp's rule, layer by layer in parameters() order) from rng.
// REQUIRES: params.size() == shape.NumParams().
void InitDsfNet(const DsfShape& shape, Rng& rng, std::span<float> params);

// What a forward keeps for the backward: the post-ReLU embedding c, the
// Hadamard product x = e ⊙ c and the post-ReLU hidden features h of up to
// max_rows rows (state, fraction), and the cosines.
class DsfActivations {
 public:
  DsfActivations(const DsfShape& shape, int max_rows);
  int max_rows() const { return max_rows_; }
  float* cos() { return cos_.data(); }  // [R, C]
  const float* cos() const { return cos_.data(); }
  float* embedding() { return c_.data(); }  // [R, H]
  const float* embedding() const { return c_.data(); }
  float* product() { return x_.data(); }  // [R, H]
  const float* product() const { return x_.data(); }
  float* features() { return h_.data(); }  // [R, H]
  const float* features() const { return h_.data(); }

 private:
  int max_rows_;
  std::vector<float> cos_, c_, x_, h_;
};

// e [rows, H] = ReLU(x W_tᵀ + b_t) for x [rows, O].
void DsfTorso(const DsfShape& shape, std::span<const float> params,
              const float* x, int rows, float* e);

// The τ-embedding c [rows, H] = ReLU(cos(π i τ) W_eᵀ + b_e) of tau [rows],
// the cosines into acts.cos() and c into acts.embedding() (what DsfFeatures
// computes first; at fractions shared by every state it depends on the
// parameters only, nn/native/dsf_stack.h). REQUIRES: 1 <= rows <=
// acts.max_rows().
void DsfTauEmbedding(const DsfShape& shape, std::span<const float> params,
                     const float* tau, int rows, DsfActivations& acts);

// The features h of `states` states with torso embeddings e [states, H] at
// n fractions each, tau [states·n] (state-major), into acts.
// REQUIRES: 1 <= states·n <= acts.max_rows().
void DsfFeatures(const DsfShape& shape, std::span<const float> params,
                 const float* e, const float* tau, int states, int n,
                 DsfActivations& acts);

// DsfFeatures at n fractions tau [n] that every state shares (the K
// evaluation midpoints): the τ-embedding is computed for the n fractions
// once, not for each state, so acts.embedding() holds n rows [n, H] (and
// acts.cos() n rows), acts.product() and acts.features() states·n rows.
// The same features as DsfFeatures with tau repeated per state, up to the
// rounding of the embedding product (a differently blocked sgemm), so not
// for a backward pass, which reads the embedding per row.
// REQUIRES: 1 <= states·n <= acts.max_rows().
void DsfFeaturesSharedFractions(const DsfShape& shape,
                                std::span<const float> params, const float* e,
                                const float* tau, int states, int n,
                                DsfActivations& acts);

// out [states·n, A·D] = h W_oᵀ + b_o: every action's quantiles.
void DsfHeadAll(const DsfShape& shape, std::span<const float> params,
                const float* h, int rows, float* out);

// out [states·n, D] = D_τ(s_b, action_b): the head's D rows of each
// state's action only. REQUIRES: action [states] in [0, A).
void DsfHeadTaken(const DsfShape& shape, std::span<const float> params,
                  const float* h, int states, int n, const int64_t* action,
                  float* out);

// Scratch of DsfBackwardTaken for up to max_rows rows and max_states
// states.
class DsfBackwardScratch {
 public:
  DsfBackwardScratch(const DsfShape& shape, int max_states, int max_rows);
  float* rows_a() { return a_.data(); }  // [R, H]
  float* rows_b() { return b_.data(); }  // [R, H]
  float* states() { return e_.data(); }  // [B, H]
  int max_rows() const { return max_rows_; }
  int max_states() const { return max_states_; }

 private:
  int max_rows_, max_states_;
  std::vector<float> a_, b_, e_;
};

// The gradient of a loss of D_τ(s_b, action_b) through the whole network:
// g [states·n, D] = ∂loss/∂out of DsfHeadTaken on a forward of x [states,
// O] (torso embedding e [states, H], features in acts). Writes every
// parameter's gradient into grad (overwritten; the head's rows of actions
// no state took are 0).
void DsfBackwardTaken(const DsfShape& shape, std::span<const float> params,
                      const float* x, const float* e, int states, int n,
                      const int64_t* action, const DsfActivations& acts,
                      const float* g, DsfBackwardScratch& scratch,
                      std::span<float> grad);

// One observation's quantiles at up to max_fractions fractions, for acting
// and evaluation (a policy's batch-1 forward), on buffers allocated once.
class DsfSingleForward {
 public:
  DsfSingleForward(const DsfShape& shape, int max_fractions);
  // out [k, A·D] = D_τ(s, ·) of obs [O] at tau [k] (rows along τ).
  // REQUIRES: 1 <= k <= max_fractions.
  void Quantiles(std::span<const float> params, const float* obs,
                 const float* tau, int k, float* out);
  // Quantiles in two halves, for a caller that reads the torso embedding
  // in between (the FQF policy's proposal): e [H] of obs, kept; then out
  // [k, A·D] of that embedding at tau [k]. REQUIRES (the second): an Embed
  // with the same params before it; 1 <= k <= max_fractions.
  std::span<const float> Embed(std::span<const float> params, const float* obs);
  void QuantilesOfEmbedding(std::span<const float> params, const float* tau,
                            int k, float* out);
  const DsfShape& shape() const { return shape_; }

 private:
  DsfShape shape_;
  std::vector<float> e_;  // [H]
  DsfActivations acts_;   // max_fractions rows
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_DSF_NET_H_
