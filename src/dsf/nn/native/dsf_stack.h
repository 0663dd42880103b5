// P native DSF networks of one shape at K shared fractions, stacked for
// (D)GPI over a library (docs/design.md §7, §10): acting over the library
// at batch 1 (GpiEvaluator) and the DSFDQN gpi target action at batch B
// (DsfEngine), both at the K midpoints.
//
// What depends on the parameters only is done once, by Assign: each
// network's τ-embedding c_p [K, H] = ReLU(cos(π i τ) W_eᵀ + b_e) of the K
// shared fractions (the cosines and the embedding layer, about half of a
// main-size network's FLOPs per state). A forward of B states then runs
//   e   [B, P·H]        every torso in one product of obs [B, O] by the
//                       stacked [P·H, O] (a gemv at B = 1),
// and per network p
//   h_p [B·K, H]        ReLU((e_p ⊙ c_p) W_hᵀ + b_h), rows state-major,
// with DsfFeatures' kernels, so h_p is what DsfTorso and DsfFeatures give
// row for row, up to the rounding of the one stacked torso product. Heads
// and risk values are the caller's, on params(p) (the stacked copy, in the
// flat layout of dsf_net.h). At batch 1 a forward reads every hidden and
// head weight once, so its cost grows with P as the bytes and FLOPs do.
//
// Buffers are allocated by Assign; Torso and Features allocate nothing.
#ifndef DSF_NN_NATIVE_DSF_STACK_H_
#define DSF_NN_NATIVE_DSF_STACK_H_

#include <span>
#include <vector>

#include "dsf/nn/native/dsf_net.h"

namespace dsf::native {

class DsfStack {
 public:
  // Copies the P = params.size() networks of `shape` (P may be 0) and
  // embeds tau [K] with each; buffers for up to max_states states.
  // REQUIRES: each params[p].size() == shape.NumParams(); K >= 1;
  // max_states >= 1.
  void Assign(const DsfShape& shape,
              std::span<const std::span<const float>> params,
              std::span<const float> tau, int max_states);

  // Whether `params` are, in order, exactly the stacked networks' values
  // at these fractions (compared in full, not by address): then the
  // stack is up to date.
  bool Holds(std::span<const std::span<const float>> params,
             std::span<const float> tau) const;

  // e [states, P·H] = every network's torso of obs [states, O].
  // REQUIRES: 1 <= states <= max_states(); size() >= 1.
  void Torso(const float* obs, int states);

  // Network p's features h [states·K, H] (row s·K + k: state s at
  // fraction k) from the last Torso of `states` states; valid until the
  // next Features call. REQUIRES: 0 <= p < size(); states as that Torso.
  const float* Features(int p, int states);

  // out [A·D] = network p's head at the mean over the K rows of one
  // state's features h [K, H] (Features at 1 state): with equal bin weights
  // the mean over K of every action's quantiles, as the affine head
  // commutes with the mean (DsfRiskValues' shortcut). REQUIRES: 0 <= p <
  // size().
  void MeanHead(int p, const float* h, float* out);

  int size() const { return num_; }
  int fractions() const { return k_; }  // K
  int max_states() const { return max_states_; }
  const DsfShape& shape() const { return shape_; }
  std::span<const float> tau() const { return tau_; }
  // Network p's stacked copy [NumParams()].
  std::span<const float> params(int p) const;
  // Its τ-embedding c_p [K, H].
  std::span<const float> embedding(int p) const;

 private:
  DsfShape shape_;
  int num_ = 0;
  int k_ = 0;
  int max_states_ = 0;
  std::vector<float> params_;     // [P, NumParams]
  std::vector<float> torso_w_;    // [P·H, O]
  std::vector<float> torso_b_;    // [P·H]
  std::vector<float> tau_;        // [K]
  std::vector<float> embedding_;  // [P, K, H]
  std::vector<float> e_;          // [max_states, P·H]
  std::vector<float> x_;          // [max_states·K, H] e_p ⊙ c_p
  std::vector<float> h_;          // [max_states·K, H]
  std::vector<float> mean_h_;     // [H]
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_DSF_STACK_H_
