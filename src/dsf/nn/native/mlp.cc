#include "dsf/nn/native/mlp.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

int64_t MlpShape::WeightOffset(int layer) const {
  DSF_CHECK_GE(layer, 0);
  DSF_CHECK_LE(layer, hidden_layers);
  // W_0, b_0: H·in + H; every further hidden layer H·H + H.
  if (layer == 0) return 0;
  return int64_t{hidden} * (in + 1) +
         int64_t{layer - 1} * hidden * (hidden + 1);
}

int64_t MlpShape::BiasOffset(int layer) const {
  return WeightOffset(layer) + int64_t{FanOut(layer)} * FanIn(layer);
}

int64_t MlpShape::NumParams() const { return BiasOffset(hidden_layers) + out; }

void CheckMlpShape(const MlpShape& shape) {
  DSF_CHECK_GE(shape.in, 1);
  DSF_CHECK_GE(shape.hidden, 1);
  DSF_CHECK_GE(shape.hidden_layers, 1);
  DSF_CHECK_GE(shape.out, 1);
}

void InitMlp(const MlpShape& shape, Rng& rng, std::span<float> params) {
  CheckMlpShape(shape);
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  for (int l = 0; l < shape.layers(); ++l) {
    // kaiming_uniform(a = √5): gain √(2/(1 + a²)) = √(1/3), bound gain·√(3 /
    // fan_in) = 1/√fan_in; Linear's bias uses the same bound.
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

MlpActivations::MlpActivations(const MlpShape& shape, int max_rows)
    : hidden_layers_(shape.hidden_layers),
      width_(shape.hidden),
      max_rows_(max_rows),
      data_(static_cast<size_t>(shape.hidden_layers) * max_rows *
            shape.hidden) {
  CheckMlpShape(shape);
  DSF_CHECK_GE(max_rows, 1);
}

int64_t MlpActivations::Offset(int layer) const {
  DSF_CHECK_GE(layer, 0);
  DSF_CHECK_LT(layer, hidden_layers_);
  return int64_t{layer} * max_rows_ * width_;
}

DSF_NATIVE_CLONES
void MlpHiddenForward(const MlpShape& shape, std::span<const float> params,
                      const float* x, int rows, MlpActivations& acts) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_GE(rows, 1);
  DSF_CHECK_LE(rows, acts.max_rows());
  const int h = shape.hidden;
  const float* input = x;  // [rows, FanIn(l)]
  for (int l = 0; l < shape.hidden_layers; ++l) {
    float* z = acts.hidden(l);  // [rows, H]
    // z = input W_lᵀ, then ReLU(z + b_l) in one pass
    Gemm(false, true, rows, h, shape.FanIn(l), 1.0f, input,
         params.data() + shape.WeightOffset(l), 0.0f, z);
    BiasRelu(params.data() + shape.BiasOffset(l), z, rows, h);
    input = z;
  }
}

void MlpOutputForward(const MlpShape& shape, std::span<const float> params,
                      const float* h, int rows, float* out) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  const int last = shape.hidden_layers;
  Gemm(false, true, rows, shape.out, shape.hidden, 1.0f, h,
       params.data() + shape.WeightOffset(last), 0.0f, out);  // [rows, out]
  Bias(params.data() + shape.BiasOffset(last), out, rows, shape.out);
}

DSF_NATIVE_CLONES
void MlpHiddenBackward(const MlpShape& shape, std::span<const float> params,
                       const float* x, int rows, const MlpActivations& acts,
                       float* d_last, float* scratch, std::span<float> grad) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_EQ(static_cast<int64_t>(grad.size()), shape.NumParams());
  DSF_CHECK_LE(rows, acts.max_rows());
  const int h = shape.hidden;
  float* dh = d_last;      // [rows, H] ∂loss/∂h_l
  float* other = scratch;  // [rows, H]
  for (int l = shape.hidden_layers - 1; l >= 0; --l) {
    // Through the ReLU: dz = dh ⊙ [h_l > 0], and ∂b_l = Σ_rows dz, one pass.
    const float* act = acts.hidden(l);
    float* db = grad.data() + shape.BiasOffset(l);  // [H]
    for (int j = 0; j < h; ++j) db[j] = 0.0f;
    for (int r = 0; r < rows; ++r) {
      float* dz = dh + int64_t{r} * h;
      const float* a = act + int64_t{r} * h;
#pragma omp simd
      for (int j = 0; j < h; ++j) {
        dz[j] = a[j] > 0.0f ? dz[j] : 0.0f;
        db[j] += dz[j];
      }
    }
    // ∂W_l [H, fan_in] = dzᵀ input
    const int fan_in = shape.FanIn(l);
    const float* input = l == 0 ? x : acts.hidden(l - 1);  // [rows, fan_in]
    Gemm(true, false, h, fan_in, rows, 1.0f, dh, input, 0.0f,
         grad.data() + shape.WeightOffset(l));
    // ∂h_{l−1} [rows, H] = dz W_l
    if (l > 0) {
      Gemm(false, false, rows, h, h, 1.0f, dh,
           params.data() + shape.WeightOffset(l), 0.0f, other);
      std::swap(dh, other);
    }
  }
}

DSF_NATIVE_CLONES
void MlpForwardOne(const MlpShape& shape, std::span<const float> params,
                   const float* x, std::span<float> scratch, float* out) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DSF_CHECK_GE(static_cast<int64_t>(scratch.size()), 2 * int64_t{shape.hidden});
  const int h = shape.hidden;
  float* cur = scratch.data();
  float* next = scratch.data() + h;
  const float* input = x;
  for (int l = 0; l < shape.hidden_layers; ++l) {
    Gemv(h, shape.FanIn(l), params.data() + shape.WeightOffset(l), input, cur);
    BiasRelu(params.data() + shape.BiasOffset(l), cur, 1, h);
    input = cur;
    std::swap(cur, next);
  }
  const int last = shape.hidden_layers;
  Gemv(shape.out, h, params.data() + shape.WeightOffset(last), input, out);
  Bias(params.data() + shape.BiasOffset(last), out, 1, shape.out);
}

void StackedMlp::Assign(const MlpShape& shape,
                        std::span<const std::span<const float>> params) {
  CheckMlpShape(shape);
  shape_ = shape;
  num_ = static_cast<int>(params.size());
  weight_.resize(shape.layers());
  bias_.resize(shape.layers());
  for (int l = 0; l < shape.layers(); ++l) {
    const int64_t w_len = int64_t{shape.FanOut(l)} * shape.FanIn(l);
    const int64_t b_len = shape.FanOut(l);
    weight_[l].resize(static_cast<size_t>(num_ * w_len));
    bias_[l].resize(static_cast<size_t>(num_ * b_len));
    for (int p = 0; p < num_; ++p) {
      DSF_CHECK_EQ(static_cast<int64_t>(params[p].size()), shape.NumParams());
      std::copy_n(params[p].data() + shape.WeightOffset(l), w_len,
                  weight_[l].data() + p * w_len);
      std::copy_n(params[p].data() + shape.BiasOffset(l), b_len,
                  bias_[l].data() + p * b_len);
    }
  }
  a_.resize(static_cast<size_t>(num_) * shape.hidden);
  b_.resize(static_cast<size_t>(num_) * shape.hidden);
}

DSF_NATIVE_CLONES
void StackedMlp::ForwardOne(const float* x, std::span<float> out) {
  DSF_CHECK_GE(num_, 1);
  DSF_CHECK_EQ(static_cast<int64_t>(out.size()), int64_t{num_} * shape_.out);
  const int h = shape_.hidden;
  // first layer: every network's rows against the one input
  Gemv(num_ * h, shape_.in, weight_[0].data(), x, a_.data());
  BiasRelu(bias_[0].data(), a_.data(), 1, num_ * h);
  float* cur = a_.data();
  float* next = b_.data();
  for (int l = 1; l <= shape_.hidden_layers; ++l) {
    const int fan_out = shape_.FanOut(l);
    const int64_t block = int64_t{fan_out} * h;
    float* y = l == shape_.hidden_layers ? out.data() : next;
    for (int p = 0; p < num_; ++p) {
      Gemv(fan_out, h, weight_[l].data() + p * block, cur + int64_t{p} * h,
           y + int64_t{p} * fan_out);
    }
    if (l == shape_.hidden_layers) {
      Bias(bias_[l].data(), y, 1, num_ * fan_out);
    } else {
      BiasRelu(bias_[l].data(), y, 1, num_ * fan_out);
      std::swap(cur, next);
    }
  }
}

}  // namespace dsf::native
