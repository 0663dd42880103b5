#include "dsf/nn/native/dsf_stack.h"

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

void DsfStack::Assign(const DsfShape& shape,
                      std::span<const std::span<const float>> params,
                      std::span<const float> tau, int max_states) {
  CheckDsfShape(shape);
  DSF_CHECK_GE(tau.size(), 1u);
  DSF_CHECK_GE(max_states, 1);
  shape_ = shape;
  num_ = static_cast<int>(params.size());
  k_ = static_cast<int>(tau.size());
  max_states_ = max_states;
  const int64_t n = shape.NumParams();
  const int h = shape.hidden, o = shape.obs;
  tau_.assign(tau.begin(), tau.end());
  params_.resize(static_cast<size_t>(num_ * n));
  torso_w_.resize(static_cast<size_t>(int64_t{num_} * h * o));
  torso_b_.resize(static_cast<size_t>(int64_t{num_} * h));
  embedding_.resize(static_cast<size_t>(int64_t{num_} * k_ * h));
  e_.resize(static_cast<size_t>(int64_t{max_states} * num_ * h));
  x_.resize(static_cast<size_t>(int64_t{max_states} * k_ * h));
  h_.resize(x_.size());
  mean_h_.resize(h);
  // the copies, the torsos back to back, and each τ-embedding of tau
  DsfActivations acts(shape, k_);
  for (int p = 0; p < num_; ++p) {
    DSF_CHECK_EQ(static_cast<int64_t>(params[p].size()), n);
    std::copy_n(params[p].data(), n, params_.data() + p * n);
    const float* own = params_.data() + p * n;
    std::copy_n(own + shape.WeightOffset(DsfShape::kTorso), int64_t{h} * o,
                torso_w_.data() + int64_t{p} * h * o);
    std::copy_n(own + shape.BiasOffset(DsfShape::kTorso), h,
                torso_b_.data() + int64_t{p} * h);
    DsfTauEmbedding(shape, this->params(p), tau_.data(), k_, acts);
    std::copy_n(acts.embedding(), int64_t{k_} * h,
                embedding_.data() + int64_t{p} * k_ * h);
  }
}

bool DsfStack::Holds(std::span<const std::span<const float>> params,
                     std::span<const float> tau) const {
  if (static_cast<int>(params.size()) != num_ ||
      !std::ranges::equal(tau, tau_)) {
    return false;
  }
  const int64_t n = shape_.NumParams();
  for (int p = 0; p < num_; ++p) {
    if (static_cast<int64_t>(params[p].size()) != n ||
        std::memcmp(params[p].data(), params_.data() + p * n,
                    sizeof(float) * n) != 0) {
      return false;
    }
  }
  return true;
}

std::span<const float> DsfStack::params(int p) const {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_);
  const int64_t n = shape_.NumParams();
  return std::span<const float>(params_).subspan(p * n, n);
}

std::span<const float> DsfStack::embedding(int p) const {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_);
  const int64_t len = int64_t{k_} * shape_.hidden;
  return std::span<const float>(embedding_).subspan(p * len, len);
}

void DsfStack::Torso(const float* obs, int states) {
  DSF_CHECK_GE(num_, 1);
  DSF_CHECK_GE(states, 1);
  DSF_CHECK_LE(states, max_states_);
  const int ph = num_ * shape_.hidden;
  // e [states, P·H] = ReLU(obs W_tᵀ + b_t) with W_t [P·H, O] stacked
  if (states == 1) {
    Gemv(ph, shape_.obs, torso_w_.data(), obs, e_.data());
  } else {
    Gemm(false, true, states, ph, shape_.obs, 1.0f, obs, torso_w_.data(), 0.0f,
         e_.data());
  }
  BiasRelu(torso_b_.data(), e_.data(), states, ph);
}

DSF_NATIVE_CLONES
const float* DsfStack::Features(int p, int states) {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_);
  DSF_CHECK_GE(states, 1);
  DSF_CHECK_LE(states, max_states_);
  const int h = shape_.hidden, k = k_;
  const int64_t ph = int64_t{num_} * h;
  const float* c = embedding_.data() + int64_t{p} * k * h;  // [K, H]
  // x = e_p ⊙ c_p, e_p broadcast over each state's K rows  [B·K, H]
  float* x = x_.data();
  for (int s = 0; s < states; ++s) {
    const float* es = e_.data() + s * ph + int64_t{p} * h;
    for (int q = 0; q < k; ++q) {
      float* xr = x + (int64_t{s} * k + q) * h;
      const float* cr = c + int64_t{q} * h;
#pragma omp simd
      for (int j = 0; j < h; ++j) xr[j] = es[j] * cr[j];
    }
  }
  // h = ReLU(x W_hᵀ + b_h)  [B·K, H]
  const float* own = params_.data() + p * shape_.NumParams();
  const int rows = states * k;
  Gemm(false, true, rows, h, h, 1.0f, x,
       own + shape_.WeightOffset(DsfShape::kHidden), 0.0f, h_.data());
  BiasRelu(own + shape_.BiasOffset(DsfShape::kHidden), h_.data(), rows, h);
  return h_.data();
}

DSF_NATIVE_CLONES
void DsfStack::MeanHead(int p, const float* h, float* out) {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_);
  const int hd = shape_.hidden, k = k_;
  // mean_k h [H]
  float* m = mean_h_.data();
  std::copy_n(h, hd, m);
  for (int q = 1; q < k; ++q) Axpy(1.0f, h + int64_t{q} * hd, m, hd);
  const float inv_k = 1.0f / static_cast<float>(k);
#pragma omp simd
  for (int j = 0; j < hd; ++j) m[j] *= inv_k;
  // out = W_o mean + b_o  [A·D]
  const float* own = params_.data() + p * shape_.NumParams();
  Gemv(shape_.out(), hd, own + shape_.WeightOffset(DsfShape::kHead), m, out);
  Bias(own + shape_.BiasOffset(DsfShape::kHead), out, 1, shape_.out());
}

}  // namespace dsf::native
