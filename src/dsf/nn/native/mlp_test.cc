#include "dsf/nn/native/mlp.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/threads.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseRelative;
using testing::ExpectParametersClose;
using testing::RandomVector;
using testing::TorchSfNetwork;
using testing::View;

class MlpTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

MlpShape Shape(int in, int hidden, int layers, int out) {
  MlpShape s;
  s.in = in;
  s.hidden = hidden;
  s.hidden_layers = layers;
  s.out = out;
  return s;
}

TEST_F(MlpTest, LayoutIsTheOrderOfSfNetworkParameters) {
  const MlpShape shape = Shape(6, 8, 3, 9 * 4);
  SfNetworkConfig config;
  config.hidden = 8;
  config.hidden_layers = 3;
  SfNetwork net(6, 9, 4, config);
  int64_t offset = 0;
  const auto named = net->named_parameters();
  ASSERT_EQ(named.size(), 8u);
  for (int l = 0; l < shape.layers(); ++l) {
    EXPECT_EQ(shape.WeightOffset(l), offset) << named[2 * l].key();
    offset += named[2 * l].value().numel();
    EXPECT_EQ(shape.BiasOffset(l), offset) << named[2 * l + 1].key();
    offset += named[2 * l + 1].value().numel();
  }
  EXPECT_EQ(shape.NumParams(), offset);
}

TEST_F(MlpTest, InitDrawsTorchLinearBoundsAndMoments) {
  // U(−1/√fan_in, 1/√fan_in): mean 0, variance bound²/3.
  const MlpShape shape = Shape(16, 400, 1, 300);
  std::vector<float> params(shape.NumParams());
  Rng rng(3);
  InitMlp(shape, rng, params);
  for (int l = 0; l < shape.layers(); ++l) {
    const double bound = 1.0 / std::sqrt(double(shape.FanIn(l)));
    const int64_t n = int64_t{shape.FanOut(l)} * shape.FanIn(l);
    const float* w = params.data() + shape.WeightOffset(l);
    double sum = 0.0, sq = 0.0;
    for (int64_t i = 0; i < n; ++i) {
      ASSERT_LE(std::fabs(w[i]), bound) << "layer " << l << " weight " << i;
      sum += w[i];
      sq += double(w[i]) * w[i];
    }
    const double var = bound * bound / 3.0;
    // 4 standard errors of the mean and of the variance estimate
    EXPECT_NEAR(sum / n, 0.0, 4.0 * std::sqrt(var / n)) << "layer " << l;
    EXPECT_NEAR(sq / n, var, 4.0 * var * std::sqrt(0.8 / n)) << "layer " << l;
    const float* b = params.data() + shape.BiasOffset(l);
    for (int j = 0; j < shape.FanOut(l); ++j) {
      ASSERT_LE(std::fabs(b[j]), bound) << "layer " << l << " bias " << j;
    }
  }
}

TEST_F(MlpTest, InitMatchesLibtorchsOwnDrawsInDistribution) {
  // The bound each layer's libtorch draws reach is the one InitMlp uses.
  const MlpShape shape = Shape(6, 64, 2, 36);
  torch::manual_seed(1);
  SfNetworkConfig config;
  config.hidden = 64;
  SfNetwork net(6, 9, 4, config);
  const auto named = net->named_parameters();
  for (int l = 0; l < shape.layers(); ++l) {
    const double bound = 1.0 / std::sqrt(double(shape.FanIn(l)));
    for (int k = 0; k < 2; ++k) {
      const float max_abs = named[2 * l + k].value().abs().max().item<float>();
      EXPECT_LE(max_abs, bound) << named[2 * l + k].key();
      EXPECT_GT(max_abs, 0.8 * bound) << named[2 * l + k].key();
    }
  }
}

TEST_F(MlpTest, InitIsAFunctionOfTheRngStream) {
  const MlpShape shape = Shape(6, 16, 2, 12);
  std::vector<float> a(shape.NumParams()), b(a.size()), c(a.size());
  Rng r1(5), r2(5), r3(6);
  InitMlp(shape, r1, a);
  InitMlp(shape, r2, b);
  InitMlp(shape, r3, c);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

// The forward of [rows, O] inputs against SfNetwork's, at several depths.
TEST_F(MlpTest, ForwardEqualsLibtorch) {
  for (int layers : {1, 2, 3}) {
    SCOPED_TRACE(::testing::Message() << layers << " hidden layers");
    const int rows = 17, a = 5, d = 3;
    const MlpShape shape = Shape(7, 24, layers, a * d);
    Rng rng(10 + layers);
    std::vector<float> params(shape.NumParams());
    InitMlp(shape, rng, params);
    const std::vector<float> x = RandomVector(rng, rows * 7, -2.0, 2.0);

    MlpActivations acts(shape, rows);
    MlpHiddenForward(shape, params, x.data(), rows, acts);
    std::vector<float> out(rows * shape.out);
    MlpOutputForward(shape, params, acts.hidden(layers - 1), rows, out.data());

    SfNetwork net = TorchSfNetwork(shape, a, params);
    torch::NoGradGuard no_grad;
    const torch::Tensor psi = net->forward(View(x, {rows, 7}));  // [B, A, D]
    ExpectCloseRelative("psi [B, A, D]", out, psi, 1e-5);
  }
}

TEST_F(MlpTest, ForwardOfOneInputEqualsLibtorch) {
  const int a = 9, d = 4;
  const MlpShape shape = Shape(6, 32, 2, a * d);
  Rng rng(4);
  std::vector<float> params(shape.NumParams());
  InitMlp(shape, rng, params);
  const std::vector<float> x = RandomVector(rng, 6);
  std::vector<float> scratch(2 * 32), out(a * d);
  MlpForwardOne(shape, params, x.data(), scratch, out.data());
  SfNetwork net = TorchSfNetwork(shape, a, params);
  torch::NoGradGuard no_grad;
  ExpectCloseRelative("psi [1, A, D]", out, net->forward(View(x, {1, 6})),
                      1e-5);
}

// ∂loss/∂θ of the hidden layers for loss = Σ h_{L−1} ⊙ R (so ∂loss/∂h_{L−1}
// = R), against autograd through the same SfNetwork parameters.
TEST_F(MlpTest, HiddenBackwardEqualsLibtorchAutograd) {
  for (int layers : {1, 2, 3}) {
    SCOPED_TRACE(::testing::Message() << layers << " hidden layers");
    const int rows = 19, in = 5, h = 20, a = 3, d = 2;
    const MlpShape shape = Shape(in, h, layers, a * d);
    Rng rng(20 + layers);
    std::vector<float> params(shape.NumParams());
    InitMlp(shape, rng, params);
    const std::vector<float> x = RandomVector(rng, rows * in, -2.0, 2.0);
    const std::vector<float> r = RandomVector(rng, rows * h);

    // Native: forward (of more rows than the backward reads), backward.
    MlpActivations acts(shape, 2 * rows);
    std::vector<float> x2 = x;
    x2.insert(x2.end(), x.begin(), x.end());
    MlpHiddenForward(shape, params, x2.data(), 2 * rows, acts);
    std::vector<float> d_last = r, scratch(rows * h);
    std::vector<float> grad(shape.NumParams(), 0.0f);
    MlpHiddenBackward(shape, params, x2.data(), rows, acts, d_last.data(),
                      scratch.data(), grad);

    // libtorch: the same Linear + ReLU ops on the network's parameters.
    SfNetwork net = TorchSfNetwork(shape, a, params);
    const std::vector<torch::Tensor> p = net->parameters();
    torch::Tensor hidden = View(x, {rows, in});
    for (int l = 0; l < layers; ++l) {
      hidden = torch::relu(
          torch::nn::functional::linear(hidden, p[2 * l], p[2 * l + 1]));
    }
    (hidden * View(r, {rows, h})).sum().backward();
    const auto named = net->named_parameters();
    for (int l = 0; l < layers; ++l) {
      for (int k = 0; k < 2; ++k) {
        const int64_t offset =
            k == 0 ? shape.WeightOffset(l) : shape.BiasOffset(l);
        const torch::Tensor& g = named[2 * l + k].value().grad();
        ExpectCloseRelative(
            "grad of " + named[2 * l + k].key(),
            std::span<const float>(grad).subspan(offset, g.numel()), g, 1e-5);
      }
    }
  }
}

}  // namespace
}  // namespace dsf::native
