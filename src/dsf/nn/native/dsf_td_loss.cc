#include "dsf/nn/native/dsf_td_loss.h"

#include <cmath>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {
namespace {

// ρ's constants in QuantileHuberRho's float rounding.
struct Rho {
  explicit Rho(double k)
      : kappa(static_cast<float>(k)),
        half_over_kappa(k > 0.0 ? static_cast<float>(0.5 / k) : 0.0f),
        half_kappa(static_cast<float>(0.5 * k)) {}
  float kappa;
  float half_over_kappa;  // (0.5/κ) of ½δ²/κ
  float half_kappa;       // ½κ of |δ| − ½κ
};

// Σ_j m_j ρ_τ(t_j − p) into *loss and −Σ_j m_j ρ'_τ(t_j − p) = ∂/∂p into
// *dp, over targets t [count] with masses m [count].
DSF_NATIVE_INLINE void RhoSum(const Rho& rho, const float* t, const float* m,
                              int count, float p, float tau, float* loss,
                              float* dp) {
  float l = 0.0f, g = 0.0f;
  if (rho.kappa == 0.0f) {
#pragma omp simd reduction(+ : l, g)
    for (int j = 0; j < count; ++j) {
      const float delta = t[j] - p;
      const float weight = std::fabs(tau - (delta < 0.0f ? 1.0f : 0.0f));
      const float sign = delta > 0.0f ? 1.0f : (delta < 0.0f ? -1.0f : 0.0f);
      l += m[j] * (weight * std::fabs(delta));
      g += m[j] * (weight * sign);
    }
  } else {
    const float two_half_over_kappa = 2.0f * rho.half_over_kappa;
#pragma omp simd reduction(+ : l, g)
    for (int j = 0; j < count; ++j) {
      const float delta = t[j] - p;
      const float weight = std::fabs(tau - (delta < 0.0f ? 1.0f : 0.0f));
      const float a = std::fabs(delta);
      const bool inside = a <= rho.kappa;
      const float sign = delta > 0.0f ? 1.0f : (delta < 0.0f ? -1.0f : 0.0f);
      const float huber =
          inside ? rho.half_over_kappa * delta * delta : a - rho.half_kappa;
      const float slope = inside ? two_half_over_kappa * delta : sign;
      l += m[j] * (weight * huber);
      g += m[j] * (weight * slope);
    }
  }
  *loss += l;
  *dp -= g;
}

}  // namespace

DSF_NATIVE_CLONES
double DsfTdLoss(DsfTdLossKind kind, const DsfTdLossShape& shape,
                 std::span<const float> pred, std::span<const float> tau_hat,
                 std::span<const float> target, std::span<const float> mass,
                 std::span<const float> w, std::span<const float> weights,
                 double kappa, std::span<float> sample_loss,
                 std::span<float> grad, std::span<float> scratch) {
  const int b = shape.batch, n = shape.fractions, m = shape.targets,
            d = shape.features;
  DSF_CHECK_GE(b, 1);
  DSF_CHECK_GE(n, 1);
  DSF_CHECK_GE(m, 1);
  DSF_CHECK_GE(d, 1);
  DSF_CHECK_GE(kappa, 0.0);
  DSF_CHECK_EQ(pred.size(), size_t{1} * b * n * d);
  DSF_CHECK_EQ(tau_hat.size(), size_t{1} * b * n);
  DSF_CHECK_EQ(target.size(), size_t{1} * b * m * d);
  DSF_CHECK_EQ(mass.size(), size_t{1} * b * m);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(weights.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(sample_loss.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(grad.size(), pred.size());
  DSF_CHECK_GE(static_cast<int64_t>(scratch.size()), shape.ScratchSize());
  const bool marginal = kind != DsfTdLossKind::kProjected;
  const bool projected = kind != DsfTdLossKind::kMarginal;
  const Rho rho(kappa);
  float* t_by_feature = scratch.data();             // [D, M]
  float* z_target = t_by_feature + int64_t{d} * m;  // [M]
  float* z_pred = z_target + m;                     // [N]
  const float inv_b = 1.0f / static_cast<float>(b);
  double total = 0.0;
  for (int s = 0; s < b; ++s) {
    const float* p = pred.data() + int64_t{s} * n * d;    // [N, D]
    const float* t = target.data() + int64_t{s} * m * d;  // [M, D]
    const float* ms = mass.data() + int64_t{s} * m;       // [M]
    const float* taus = tau_hat.data() + int64_t{s} * n;  // [N]
    float* gs = grad.data() + int64_t{s} * n * d;         // [N, D]
    const float scale = weights[s] * inv_b;
    float loss = 0.0f;
    for (int64_t k = 0; k < int64_t{n} * d; ++k) gs[k] = 0.0f;
    if (marginal) {
      // each feature's M targets contiguous
      for (int j = 0; j < m; ++j) {
        for (int i = 0; i < d; ++i) {
          t_by_feature[int64_t{i} * m + j] = t[int64_t{j} * d + i];
        }
      }
      for (int k = 0; k < n; ++k) {
        for (int i = 0; i < d; ++i) {
          RhoSum(rho, t_by_feature + int64_t{i} * m, ms, m,
                 p[int64_t{k} * d + i], taus[k], &loss,
                 &gs[int64_t{k} * d + i]);
        }
      }
    }
    if (projected) {
      // Z = Dᵀw of targets and predictions
      for (int j = 0; j < m; ++j)
        z_target[j] = Dot(t + int64_t{j} * d, w.data(), d);
      for (int k = 0; k < n; ++k)
        z_pred[k] = Dot(p + int64_t{k} * d, w.data(), d);
      for (int k = 0; k < n; ++k) {
        float dz = 0.0f;
        RhoSum(rho, z_target, ms, m, z_pred[k], taus[k], &loss, &dz);
        // ∂/∂p_{k,i} = w_i ∂/∂z_k
        for (int i = 0; i < d; ++i) gs[int64_t{k} * d + i] += dz * w[i];
      }
    }
    for (int64_t k = 0; k < int64_t{n} * d; ++k) gs[k] *= scale;
    sample_loss[s] = loss;
    total += static_cast<double>(loss) * weights[s];
  }
  return total / static_cast<double>(b);
}

}  // namespace dsf::native
