// What the native DSF engine's tests share: the libtorch DsfNetwork with
// native parameters copied in, and per-tensor comparisons that name the
// parameter that differs.
#ifndef DSF_NN_NATIVE_DSF_TORCH_TEST_UTIL_H_
#define DSF_NN_NATIVE_DSF_TORCH_TEST_UTIL_H_

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstring>
#include <span>
#include <string>

#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/networks.h"

namespace dsf::native::testing {

// The DsfNetwork of this shape holding the native parameters.
inline DsfNetwork TorchDsfNetwork(const DsfShape& shape,
                                  std::span<const float> params) {
  DsfNetworkConfig config;
  config.hidden = shape.hidden;
  config.num_cosines = shape.cosines;
  DsfNetwork net(shape.obs, shape.actions, shape.features, config);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> p = net->parameters();
  EXPECT_EQ(p.size(), size_t{2} * DsfShape::kLayers);
  for (int l = 0; l < DsfShape::kLayers; ++l) {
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

// Each native tensor against the named libtorch parameter (values, or
// gradients with `grads`), within `rel` of that tensor's largest magnitude.
inline void ExpectDsfTensorsClose(const DsfShape& shape,
                                  std::span<const float> native,
                                  const torch::nn::Module& net, bool grads,
                                  double rel) {
  const auto named = net.named_parameters();
  ASSERT_EQ(named.size(), size_t{2} * DsfShape::kLayers);
  for (int l = 0; l < DsfShape::kLayers; ++l) {
    for (int k = 0; k < 2; ++k) {
      const auto& item = named[2 * l + k];
      const int64_t offset =
          k == 0 ? shape.WeightOffset(l) : shape.BiasOffset(l);
      const torch::Tensor& t = grads ? item.value().grad() : item.value();
      ASSERT_TRUE(t.defined()) << item.key() << " has no gradient";
      ExpectCloseRelative((grads ? "grad of " : "") + std::string(item.key()),
                          native.subspan(offset, t.numel()), t, rel);
    }
  }
}

// Each native parameter tensor within tol of the named libtorch one,
// elementwise.
inline void ExpectDsfAbsoluteClose(const DsfShape& shape,
                                   std::span<const float> native,
                                   const torch::nn::Module& net, double tol) {
  const auto named = net.named_parameters();
  ASSERT_EQ(named.size(), size_t{2} * DsfShape::kLayers);
  for (int l = 0; l < DsfShape::kLayers; ++l) {
    for (int k = 0; k < 2; ++k) {
      const auto& item = named[2 * l + k];
      const int64_t offset =
          k == 0 ? shape.WeightOffset(l) : shape.BiasOffset(l);
      ExpectCloseAbsolute(item.key(),
                          native.subspan(offset, item.value().numel()),
                          item.value(), tol);
    }
  }
}

inline void ExpectDsfGradientsClose(const DsfShape& shape,
                                    std::span<const float> native,
                                    const torch::nn::Module& net, double rel) {
  ExpectDsfTensorsClose(shape, native, net, /*grads=*/true, rel);
}

}  // namespace dsf::native::testing

#endif  // DSF_NN_NATIVE_DSF_TORCH_TEST_UTIL_H_
