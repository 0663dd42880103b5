// What the native engine's tests share: the libtorch SfNetwork as the
// oracle with the native parameters copied in, and tensor-by-tensor
// comparisons that name the tensor that differs.
#ifndef DSF_NN_NATIVE_TORCH_TEST_UTIL_H_
#define DSF_NN_NATIVE_TORCH_TEST_UTIL_H_

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/networks.h"

namespace dsf::native::testing {

// The SfNetwork of this shape (out = A·D) with the native parameters.
inline SfNetwork TorchSfNetwork(const MlpShape& shape, int num_actions,
                                std::span<const float> params) {
  SfNetworkConfig config;
  config.hidden = shape.hidden;
  config.hidden_layers = shape.hidden_layers;
  SfNetwork net(shape.in, num_actions, shape.out / num_actions, config);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> p = net->parameters();  // W_0, b_0, W_1, ...
  EXPECT_EQ(p.size(), static_cast<size_t>(2 * shape.layers()));
  for (int l = 0; l < shape.layers(); ++l) {
    torch::Tensor& w = p[2 * l];
    torch::Tensor& b = p[2 * l + 1];
    EXPECT_EQ(w.numel(), int64_t{shape.FanOut(l)} * shape.FanIn(l));
    EXPECT_EQ(b.numel(), shape.FanOut(l));
    std::memcpy(w.data_ptr<float>(), params.data() + shape.WeightOffset(l),
                sizeof(float) * w.numel());
    std::memcpy(b.data_ptr<float>(), params.data() + shape.BiasOffset(l),
                sizeof(float) * b.numel());
  }
  return net;
}

// A flat buffer of the torch tensors' values (parameters, or their
// gradients with `grads`), in mlp.h's layout.
inline std::vector<float> Flatten(const std::vector<torch::Tensor>& tensors,
                                  bool grads = false) {
  std::vector<float> out;
  for (const torch::Tensor& t : tensors) {
    const torch::Tensor v = (grads ? t.grad() : t).contiguous();
    const float* p = v.data_ptr<float>();
    out.insert(out.end(), p, p + v.numel());
  }
  return out;
}

// max |a − b| / max |b|: the error relative to the tensor's scale.
inline double RelativeError(std::span<const float> a,
                            std::span<const float> b) {
  double diff = 0.0;
  double scale = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff = std::max(diff, std::fabs(double(a[i]) - double(b[i])));
    scale = std::max(scale, std::fabs(double(b[i])));
  }
  return scale > 0.0 ? diff / scale : diff;
}

// Expects native ≈ oracle within `rel` of the oracle's largest magnitude.
inline void ExpectCloseRelative(const std::string& name,
                                std::span<const float> native,
                                const torch::Tensor& oracle, double rel) {
  const torch::Tensor t = oracle.detach().contiguous();
  ASSERT_EQ(static_cast<int64_t>(native.size()), t.numel()) << name;
  const std::span<const float> b(t.data_ptr<float>(), t.numel());
  EXPECT_LE(RelativeError(native, b), rel)
      << name << ": native differs from libtorch by more than " << rel
      << " of its scale (max |native − libtorch| / max |libtorch| = "
      << RelativeError(native, b) << ")";
}

// Expects |native − oracle| <= tol elementwise.
inline void ExpectCloseAbsolute(const std::string& name,
                                std::span<const float> native,
                                const torch::Tensor& oracle, double tol) {
  const torch::Tensor t = oracle.detach().contiguous();
  ASSERT_EQ(static_cast<int64_t>(native.size()), t.numel()) << name;
  const float* b = t.data_ptr<float>();
  double worst = 0.0;
  int64_t at = 0;
  for (size_t i = 0; i < native.size(); ++i) {
    const double diff = std::fabs(double(native[i]) - double(b[i]));
    if (diff > worst) {
      worst = diff;
      at = static_cast<int64_t>(i);
    }
  }
  EXPECT_LE(worst, tol) << name << "[" << at << "]: native " << native[at]
                        << ", libtorch " << b[at];
}

// Each parameter tensor of the native layout against the named tensors of
// a libtorch network (parameters, or gradients with `grads`).
inline void ExpectParametersClose(const MlpShape& shape,
                                  std::span<const float> native,
                                  const torch::nn::Module& net, bool grads,
                                  double tol, bool relative) {
  const auto named = net.named_parameters();
  ASSERT_EQ(named.size(), static_cast<size_t>(2 * shape.layers()));
  for (int l = 0; l < shape.layers(); ++l) {
    for (int k = 0; k < 2; ++k) {
      const auto& item = named[2 * l + k];
      const int64_t offset =
          k == 0 ? shape.WeightOffset(l) : shape.BiasOffset(l);
      const torch::Tensor& t = grads ? item.value().grad() : item.value();
      ASSERT_TRUE(t.defined()) << item.key() << " has no gradient";
      const std::string name =
          (grads ? "grad of " : "") + std::string(item.key());
      const std::span<const float> part = native.subspan(offset, t.numel());
      if (relative) {
        ExpectCloseRelative(name, part, t, tol);
      } else {
        ExpectCloseAbsolute(name, part, t, tol);
      }
    }
  }
}

// n uniform draws in [lo, hi).
inline std::vector<float> RandomVector(Rng& rng, size_t n, double lo = -1.0,
                                       double hi = 1.0) {
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Uniform(lo, hi));
  return v;
}

inline torch::Tensor View(std::span<const float> v,
                          std::vector<int64_t> sizes) {
  return torch::from_blob(const_cast<float*>(v.data()), sizes, torch::kFloat)
      .clone();
}

}  // namespace dsf::native::testing

#endif  // DSF_NN_NATIVE_TORCH_TEST_UTIL_H_
