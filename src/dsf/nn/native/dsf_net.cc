#include "dsf/nn/native/dsf_net.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {
namespace {

// cos(x) of a float angle in float arithmetic, branch-free so that a loop
// of it vectorizes 8 (AVX2) or 16 (AVX-512) lanes wide (glibc's cosf is
// called one float at a time: it took 42% of a main-size update; the
// double-precision reduction and polynomials before this one, 18% on the
// 2-core AMD EPYC). Cody–Waite reduction x = kπ/2 + r with π/2 in three
// parts (k·C1 exact for |k| < 2^16, i.e. |x| < 10^5; the τ-embedding's
// largest is π·4096) and Cephes's sinf/cosf minimax polynomials on
// |r| <= π/4: within 2 ulp of the correctly rounded cos (the test compares
// with std::cos in double over the embedding's range).
DSF_NATIVE_INLINE float CosOfFloat(float x) {
  // k = round(x · 2/π), by adding and subtracting 1.5 · 2^23
  const float k = (x * 0.636619772f + 12582912.0f) - 12582912.0f;
  float r = x - k * 1.5703125f;
  r = r - k * 4.837512969970703125e-4f;
  r = r - k * 7.54978995489188216e-8f;
  const float r2 = r * r;
  const float sin_r =
      r + r * r2 *
              (-1.6666654611e-1f +
               r2 * (8.3321608736e-3f + r2 * -1.9515295891e-4f));
  const float cos_r =
      1.0f - 0.5f * r2 +
      r2 * r2 *
          (4.166664568298827e-2f +
           r2 * (-1.388731625493765e-3f + r2 * 2.443315711809948e-5f));
  // the quadrant k mod 4: cos r, −sin r, −cos r, sin r, selected by
  // arithmetic (GCC turns a ?: here into a branch and the loop scalar);
  // odd·sin_r + (1 − odd)·cos_r with odd ∈ {0, 1} is exact, where
  // cos_r + odd·(sin_r − cos_r) would lose sin_r's low bits
  const int quadrant = static_cast<int>(k) & 3;
  const float odd = static_cast<float>(quadrant & 1);
  const float sign = 1.0f - static_cast<float>((quadrant + 1) & 2);
  return sign * (odd * sin_r + (1.0f - odd) * cos_r);
}

}  // namespace

int DsfShape::FanIn(int layer) const {
  switch (layer) {
    case kTorso:
      return obs;
    case kEmbedding:
      return cosines;
    default:
      return hidden;
  }
}

int DsfShape::FanOut(int layer) const {
  return layer == kHead ? out() : hidden;
}

int64_t DsfShape::WeightOffset(int layer) const {
  DSF_CHECK_GE(layer, 0);
  DSF_CHECK_LT(layer, kLayers);
  int64_t offset = 0;
  for (int l = 0; l < layer; ++l) {
    offset += int64_t{FanOut(l)} * (FanIn(l) + 1);
  }
  return offset;
}

int64_t DsfShape::BiasOffset(int layer) const {
  return WeightOffset(layer) + int64_t{FanOut(layer)} * FanIn(layer);
}

int64_t DsfShape::NumParams() const { return BiasOffset(kHead) + out(); }

void CheckDsfShape(const DsfShape& shape) {
  DSF_CHECK_GE(shape.obs, 1);
  DSF_CHECK_GE(shape.actions, 1);
  DSF_CHECK_GE(shape.features, 1);
  DSF_CHECK_GE(shape.hidden, 1);
  DSF_CHECK_GE(shape.cosines, 1);
}

void InitDsfNet(const DsfShape& shape, Rng& rng, std::span<float> params) {
  CheckDsfShape(shape);
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  for (int l = 0; l < DsfShape::kLayers; ++l) {
    // kaiming_uniform(a = √5) and Linear's bias: U(±1/√fan_in) (mlp.h)
    const double bound = 1.0 / std::sqrt(static_cast<double>(shape.FanIn(l)));
    const int64_t n = int64_t{shape.FanOut(l)} * shape.FanIn(l);
    float* w = params.data() + shape.WeightOffset(l);
    for (int64_t i = 0; i < n; ++i) {
      w[i] = static_cast<float>(rng.Uniform(-bound, bound));
    }
    float* b = params.data() + shape.BiasOffset(l);
    for (int j = 0; j < shape.FanOut(l); ++j) {
      b[j] = static_cast<float>(rng.Uniform(-bound, bound));
    }
  }
}

// ---------------------------------------------------------------------------

DsfActivations::DsfActivations(const DsfShape& shape, int max_rows)
    : max_rows_(max_rows),
      cos_(size_t{1} * max_rows * shape.cosines),
      c_(size_t{1} * max_rows * shape.hidden),
      x_(size_t{1} * max_rows * shape.hidden),
      h_(size_t{1} * max_rows * shape.hidden) {
  CheckDsfShape(shape);
  DSF_CHECK_GE(max_rows, 1);
}

DsfBackwardScratch::DsfBackwardScratch(const DsfShape& shape, int max_states,
                                       int max_rows)
    : max_rows_(max_rows),
      max_states_(max_states),
      a_(size_t{1} * max_rows * shape.hidden),
      b_(size_t{1} * max_rows * shape.hidden),
      e_(size_t{1} * max_states * shape.hidden) {
  CheckDsfShape(shape);
  DSF_CHECK_GE(max_states, 1);
  DSF_CHECK_GE(max_rows, 1);
}

// ---------------------------------------------------------------------------

DSF_NATIVE_CLONES
void DsfTorso(const DsfShape& shape, std::span<const float> params,
              const float* x, int rows, float* e) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_GE(rows, 1);
  const int t = DsfShape::kTorso;
  Gemm(false, true, rows, shape.hidden, shape.obs, 1.0f, x,
       params.data() + shape.WeightOffset(t), 0.0f, e);  // [rows, H]
  BiasRelu(params.data() + shape.BiasOffset(t), e, rows, shape.hidden);
}

DSF_NATIVE_CLONES
void DsfTauEmbedding(const DsfShape& shape, std::span<const float> params,
                     const float* tau, int rows, DsfActivations& acts) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_GE(rows, 1);
  DSF_CHECK_LE(rows, acts.max_rows());
  const int h = shape.hidden;
  const int nc = shape.cosines;
  // cos(π i τ), i = 1..C, with CosineEmbedding's float rounding (π τ) i
  float* cos = acts.cos();  // [R, C]
  for (int r = 0; r < rows; ++r) {
    const float pt = std::numbers::pi_v<float> * tau[r];
    float* row = cos + int64_t{r} * nc;
#pragma omp simd
    for (int i = 0; i < nc; ++i) {
      row[i] = CosOfFloat(pt * static_cast<float>(i + 1));
    }
  }
  // c = ReLU(cos W_eᵀ + b_e)  [R, H]
  const int emb = DsfShape::kEmbedding;
  float* c = acts.embedding();
  Gemm(false, true, rows, h, nc, 1.0f, cos,
       params.data() + shape.WeightOffset(emb), 0.0f, c);
  BiasRelu(params.data() + shape.BiasOffset(emb), c, rows, h);
}

namespace {

// The features h [states·n, H] from torso embeddings e [states, H] and the
// τ-embedding c: x = e ⊙ c with e broadcast over each state's n rows, and
// c's rows for state s starting at c + s·c_state_stride (n·H when every
// state has its own fractions, 0 when they share them); then
// h = ReLU(x W_hᵀ + b_h), into acts.
DSF_NATIVE_INLINE void FeaturesOfEmbedding(const DsfShape& shape,
                                           std::span<const float> params,
                                           const float* e, const float* c,
                                           int64_t c_state_stride, int states,
                                           int n, DsfActivations& acts) {
  const int h = shape.hidden;
  float* x = acts.product();
  for (int s = 0; s < states; ++s) {
    const float* es = e + int64_t{s} * h;
    const float* cs = c + s * c_state_stride;
    for (int k = 0; k < n; ++k) {
      float* xr = x + (int64_t{s} * n + k) * h;
      const float* cr = cs + int64_t{k} * h;
#pragma omp simd
      for (int j = 0; j < h; ++j) xr[j] = es[j] * cr[j];
    }
  }
  const int rows = states * n;
  const int hid = DsfShape::kHidden;
  float* f = acts.features();
  Gemm(false, true, rows, h, h, 1.0f, x,
       params.data() + shape.WeightOffset(hid), 0.0f, f);
  BiasRelu(params.data() + shape.BiasOffset(hid), f, rows, h);
}

}  // namespace

DSF_NATIVE_CLONES
void DsfFeatures(const DsfShape& shape, std::span<const float> params,
                 const float* e, const float* tau, int states, int n,
                 DsfActivations& acts) {
  DSF_CHECK_GE(states, 1);
  DSF_CHECK_GE(n, 1);
  DsfTauEmbedding(shape, params, tau, states * n, acts);
  FeaturesOfEmbedding(shape, params, e, acts.embedding(),
                      int64_t{n} * shape.hidden, states, n, acts);
}

DSF_NATIVE_CLONES
void DsfFeaturesSharedFractions(const DsfShape& shape,
                                std::span<const float> params, const float* e,
                                const float* tau, int states, int n,
                                DsfActivations& acts) {
  DSF_CHECK_GE(states, 1);
  DSF_CHECK_GE(n, 1);
  DSF_CHECK_LE(states * n, acts.max_rows());
  DsfTauEmbedding(shape, params, tau, n, acts);
  FeaturesOfEmbedding(shape, params, e, acts.embedding(), 0, states, n, acts);
}

void DsfHeadAll(const DsfShape& shape, std::span<const float> params,
                const float* h, int rows, float* out) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  const int o = DsfShape::kHead;
  Gemm(false, true, rows, shape.out(), shape.hidden, 1.0f, h,
       params.data() + shape.WeightOffset(o), 0.0f, out);  // [R, A·D]
  Bias(params.data() + shape.BiasOffset(o), out, rows, shape.out());
}

DSF_NATIVE_CLONES
void DsfHeadTaken(const DsfShape& shape, std::span<const float> params,
                  const float* h, int states, int n, const int64_t* action,
                  float* out) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  const int d = shape.features;
  const int hd = shape.hidden;
  const int o = DsfShape::kHead;
  const float* weight = params.data() + shape.WeightOffset(o);  // [A·D, H]
  const float* bias = params.data() + shape.BiasOffset(o);      // [A·D]
  for (int s = 0; s < states; ++s) {
    DSF_CHECK_MSG(
        action[s] >= 0 && action[s] < shape.actions,
        "action " << action[s] << " outside [0, " << shape.actions << ")");
    const int64_t row0 = action[s] * d;
    for (int k = 0; k < n; ++k) {
      const int64_t r = int64_t{s} * n + k;
      float* or_ = out + r * d;
      DotRows(weight + row0 * hd, d, h + r * hd, hd, or_);
      for (int i = 0; i < d; ++i) or_[i] += bias[row0 + i];
    }
  }
}

DSF_NATIVE_CLONES
void DsfBackwardTaken(const DsfShape& shape, std::span<const float> params,
                      const float* x, const float* e, int states, int n,
                      const int64_t* action, const DsfActivations& acts,
                      const float* g, DsfBackwardScratch& scratch,
                      std::span<float> grad) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_EQ(static_cast<int64_t>(grad.size()), shape.NumParams());
  const int rows = states * n;
  DSF_CHECK_LE(rows, acts.max_rows());
  DSF_CHECK_LE(rows, scratch.max_rows());
  DSF_CHECK_LE(states, scratch.max_states());
  const int d = shape.features;
  const int hd = shape.hidden;
  const int nc = shape.cosines;
  const float* p = params.data();
  float* gp = grad.data();

  // Head: only the taken action's D rows carry a gradient;
  // ∂h [R, H] = Σ_i g_ri W_o[a·D + i, :].
  const int o = DsfShape::kHead;
  const float* head_w = p + shape.WeightOffset(o);
  float* d_head_w = gp + shape.WeightOffset(o);  // [A·D, H]
  float* d_head_b = gp + shape.BiasOffset(o);    // [A·D]
  std::fill(d_head_w, d_head_w + int64_t{shape.out()} * hd, 0.0f);
  std::fill(d_head_b, d_head_b + shape.out(), 0.0f);
  const float* h = acts.features();
  float* dh = scratch.rows_a();  // [R, H]
  for (int s = 0; s < states; ++s) {
    const int64_t row0 = action[s] * d;
    for (int k = 0; k < n; ++k) {
      const int64_t r = int64_t{s} * n + k;
      const float* gr = g + r * d;
      const float* hr = h + r * hd;
      for (int i = 0; i < d; ++i) {
        d_head_b[row0 + i] += gr[i];
        Axpy(gr[i], hr, d_head_w + (row0 + i) * hd, hd);
      }
      CombineRows(head_w + row0 * hd, gr, d, hd, dh + r * hd);
    }
  }

  // Hidden layer: dz = ∂h ⊙ [h > 0], ∂b_h = Σ_r dz, ∂W_h = dzᵀ x,
  // ∂x = dz W_h.
  const int hid = DsfShape::kHidden;
  float* d_hid_b = gp + shape.BiasOffset(hid);
  std::fill(d_hid_b, d_hid_b + hd, 0.0f);
  for (int r = 0; r < rows; ++r) {
    float* dz = dh + int64_t{r} * hd;
    const float* a = h + int64_t{r} * hd;
#pragma omp simd
    for (int j = 0; j < hd; ++j) {
      dz[j] = a[j] > 0.0f ? dz[j] : 0.0f;
      d_hid_b[j] += dz[j];
    }
  }
  Gemm(true, false, hd, hd, rows, 1.0f, dh, acts.product(), 0.0f,
       gp + shape.WeightOffset(hid));
  float* dx = scratch.rows_b();  // [R, H]
  Gemm(false, false, rows, hd, hd, 1.0f, dh, p + shape.WeightOffset(hid), 0.0f,
       dx);

  // Hadamard product: ∂c = ∂x ⊙ e, ∂e = Σ_k ∂x ⊙ c; then through the
  // embedding's ReLU, dz = ∂c ⊙ [c > 0] (in place of ∂x).
  const float* c = acts.embedding();
  float* de = scratch.states();  // [B, H]
  const int emb = DsfShape::kEmbedding;
  float* d_emb_b = gp + shape.BiasOffset(emb);
  std::fill(d_emb_b, d_emb_b + hd, 0.0f);
  for (int s = 0; s < states; ++s) {
    const float* es = e + int64_t{s} * hd;
    float* des = de + int64_t{s} * hd;
    std::fill(des, des + hd, 0.0f);
    for (int k = 0; k < n; ++k) {
      const int64_t off = (int64_t{s} * n + k) * hd;
      float* dxr = dx + off;
      const float* cr = c + off;
      // Two loops: as one, GCC 12 vectorized it for AVX-512 only (its
      // AVX2 and baseline clones stayed scalar, "control flow in loop",
      // 85% of the backward's own time on the AMD EPYC); the mask loop has
      // the hidden layer's form above, which every clone vectorizes.
#pragma omp simd
      for (int j = 0; j < hd; ++j) {
        des[j] += dxr[j] * cr[j];
        dxr[j] *= es[j];
      }
#pragma omp simd
      for (int j = 0; j < hd; ++j) {
        dxr[j] = cr[j] > 0.0f ? dxr[j] : 0.0f;
        d_emb_b[j] += dxr[j];
      }
    }
  }
  Gemm(true, false, hd, nc, rows, 1.0f, dx, acts.cos(), 0.0f,
       gp + shape.WeightOffset(emb));

  // Torso: dz = ∂e ⊙ [e > 0], ∂W_t = dzᵀ x, ∂b_t = Σ_s dz.
  const int t = DsfShape::kTorso;
  float* d_torso_b = gp + shape.BiasOffset(t);
  std::fill(d_torso_b, d_torso_b + hd, 0.0f);
  for (int s = 0; s < states; ++s) {
    float* dz = de + int64_t{s} * hd;
    const float* a = e + int64_t{s} * hd;
#pragma omp simd
    for (int j = 0; j < hd; ++j) {
      dz[j] = a[j] > 0.0f ? dz[j] : 0.0f;
      d_torso_b[j] += dz[j];
    }
  }
  Gemm(true, false, hd, shape.obs, states, 1.0f, de, x, 0.0f,
       gp + shape.WeightOffset(t));
}

// ---------------------------------------------------------------------------

DsfSingleForward::DsfSingleForward(const DsfShape& shape, int max_fractions)
    : shape_(shape), e_(shape.hidden), acts_(shape, max_fractions) {}

void DsfSingleForward::Quantiles(std::span<const float> params,
                                 const float* obs, const float* tau, int k,
                                 float* out) {
  Embed(params, obs);
  QuantilesOfEmbedding(params, tau, k, out);
}

std::span<const float> DsfSingleForward::Embed(std::span<const float> params,
                                               const float* obs) {
  DsfTorso(shape_, params, obs, 1, e_.data());
  return e_;
}

void DsfSingleForward::QuantilesOfEmbedding(std::span<const float> params,
                                            const float* tau, int k,
                                            float* out) {
  DSF_CHECK_GE(k, 1);
  DSF_CHECK_LE(k, acts_.max_rows());
  DsfFeatures(shape_, params, e_.data(), tau, 1, k, acts_);
  DsfHeadAll(shape_, params, acts_.features(), k, out);
}

}  // namespace dsf::native
