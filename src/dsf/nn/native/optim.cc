#include "dsf/nn/native/optim.h"

#include <algorithm>
#include <cmath>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

void AdamState::Reset() {
  std::fill(m.begin(), m.end(), 0.0f);
  std::fill(v.begin(), v.end(), 0.0f);
  step = 0;
}

DSF_NATIVE_CLONES
void AdamStep(const AdamSettings& settings, double lr,
              std::span<const float> grad, AdamState& state,
              std::span<float> params) {
  const size_t n = params.size();
  DSF_CHECK_EQ(grad.size(), n);
  DSF_CHECK_EQ(state.m.size(), n);
  DSF_CHECK_EQ(state.v.size(), n);
  ++state.step;
  const double t = static_cast<double>(state.step);
  const double correction1 = 1.0 - std::pow(settings.beta1, t);
  const double correction2 = 1.0 - std::pow(settings.beta2, t);
  // The scalars in float, as libtorch applies them to float tensors.
  const float beta1 = static_cast<float>(settings.beta1);
  const float beta2 = static_cast<float>(settings.beta2);
  const float one_minus_beta1 = static_cast<float>(1.0 - settings.beta1);
  const float one_minus_beta2 = static_cast<float>(1.0 - settings.beta2);
  // √v / √(1 − β2^t) as a multiply (torch divides; the two differ by
  // float rounding)
  const float inv_sqrt_correction2 =
      static_cast<float>(1.0 / std::sqrt(correction2));
  const float eps = static_cast<float>(settings.eps);
  const float step_size = static_cast<float>(lr / correction1);
  float* m = state.m.data();
  float* v = state.v.data();
  const float* g = grad.data();
  float* p = params.data();
  // Moments below kFlush become 0 (see optim.h).
  constexpr float kFlush = 1e-30f;
#pragma omp simd
  for (size_t i = 0; i < n; ++i) {
    const float mi = m[i] * beta1 + one_minus_beta1 * g[i];
    const float vi = v[i] * beta2 + one_minus_beta2 * g[i] * g[i];
    m[i] = std::fabs(mi) < kFlush ? 0.0f : mi;
    v[i] = vi < kFlush ? 0.0f : vi;
    const float denom = std::sqrt(v[i]) * inv_sqrt_correction2 + eps;
    p[i] -= step_size * (m[i] / denom);
  }
}

DSF_NATIVE_CLONES
double GlobalNorm(std::span<const float> grad) {
  double s = 0.0;
#pragma omp simd reduction(+ : s)
  for (size_t i = 0; i < grad.size(); ++i) {
    s += static_cast<double>(grad[i]) * grad[i];
  }
  return std::sqrt(s);
}

double ClipGlobalNorm(double max_norm, std::span<float> grad) {
  DSF_CHECK_GT(max_norm, 0.0);
  const double norm = GlobalNorm(grad);
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) {
    const float c = static_cast<float>(coef);
#pragma omp simd
    for (size_t i = 0; i < grad.size(); ++i) grad[i] *= c;
  }
  return norm;
}

DSF_NATIVE_CLONES
void PolyakAverage(double rate, std::span<const float> online,
                   std::span<float> target) {
  DSF_CHECK_EQ(online.size(), target.size());
  const float keep = static_cast<float>(1.0 - rate);
  const float take = static_cast<float>(rate);
  const float* o = online.data();
  float* t = target.data();
#pragma omp simd
  for (size_t i = 0; i < target.size(); ++i) t[i] = t[i] * keep + take * o[i];
}

double LinearDecayLr(double lr, double lr_end, int64_t decay_updates,
                     int64_t updates) {
  if (decay_updates <= 0) return lr;
  const double f = std::min(
      1.0, static_cast<double>(updates) / static_cast<double>(decay_updates));
  return lr + f * (lr_end - lr);
}

}  // namespace dsf::native
