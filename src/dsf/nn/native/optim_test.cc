#include "dsf/nn/native/optim.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/threads.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseAbsolute;
using testing::RandomVector;
using testing::View;

class OptimTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

// Two parameter tensors [5, 7] and [7] as one flat buffer.
constexpr int64_t kRows = 5, kCols = 7;
constexpr int64_t kN = kRows * kCols + kCols;

std::vector<torch::Tensor> TorchParams(const std::vector<float>& flat) {
  std::span<const float> f(flat);
  torch::Tensor w = View(f.first(kRows * kCols), {kRows, kCols});
  torch::Tensor b = View(f.subspan(kRows * kCols), {kCols});
  w.set_requires_grad(true);
  b.set_requires_grad(true);
  return {w, b};
}

void SetTorchGrads(std::vector<torch::Tensor>& params,
                   const std::vector<float>& flat) {
  std::span<const float> f(flat);
  params[0].mutable_grad() = View(f.first(kRows * kCols), {kRows, kCols});
  params[1].mutable_grad() = View(f.subspan(kRows * kCols), {kCols});
}

torch::Tensor Cat(const std::vector<torch::Tensor>& t) {
  return torch::cat({t[0].detach().flatten(), t[1].detach().flatten()});
}

// Gradients of every magnitude: where |g| is near ε the placement of ε
// (after v's bias correction, as torch) changes the step by ~50%.
std::vector<float> Gradients(Rng& rng) {
  std::vector<float> g = RandomVector(rng, kN);
  for (int64_t i = 0; i < kN; i += 3) g[i] *= 1e-8f;
  for (int64_t i = 1; i < kN; i += 5) g[i] *= 1e-4f;
  g[2] = 0.0f;
  return g;
}

TEST_F(OptimTest, AdamStepsEqualTorchOptimAdam) {
  Rng rng(1);
  std::vector<float> params = RandomVector(rng, kN);
  std::vector<torch::Tensor> tp = TorchParams(params);
  torch::optim::Adam torch_adam(tp, torch::optim::AdamOptions(1e-3));
  AdamState state(kN);
  AdamSettings settings;
  // Four steps with fresh gradients, the step size changing as under a
  // schedule, so the moments and both bias corrections are past step 1.
  const double lrs[4] = {1e-3, 8e-4, 6e-4, 4e-4};
  for (int step = 0; step < 4; ++step) {
    SCOPED_TRACE(::testing::Message() << "step " << step + 1);
    const std::vector<float> g = Gradients(rng);
    SetTorchGrads(tp, g);
    for (auto& group : torch_adam.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lrs[step]);
    }
    torch_adam.step();
    AdamStep(settings, lrs[step], g, state, params);
    ExpectCloseAbsolute("params", params, Cat(tp), 1e-6);
  }
  EXPECT_EQ(state.step, 4);
  // and the moments, as torch's optimizer state holds them
  for (int k = 0; k < 2; ++k) {
    const auto& s =
        static_cast<const torch::optim::AdamParamState&>(*torch_adam.state().at(
            c10::guts::to_string(tp[k].unsafeGetTensorImpl())));
    EXPECT_EQ(s.step(), 4);
    const int64_t offset = k == 0 ? 0 : kRows * kCols;
    ExpectCloseAbsolute(
        "exp_avg",
        std::span<const float>(state.m).subspan(offset, tp[k].numel()),
        s.exp_avg(), 1e-7);
    ExpectCloseAbsolute(
        "exp_avg_sq",
        std::span<const float>(state.v).subspan(offset, tp[k].numel()),
        s.exp_avg_sq(), 1e-9);
  }
}

TEST_F(OptimTest, AdamResetIsAFreshOptimizer) {
  AdamState state(3);
  std::vector<float> p = {1.0f, 2.0f, 3.0f};
  const std::vector<float> g = {0.5f, -0.5f, 0.1f};
  AdamStep({}, 0.1, g, state, p);
  state.Reset();
  EXPECT_EQ(state.step, 0);
  std::vector<float> fresh = {1.0f, 2.0f, 3.0f};
  AdamState fresh_state(3);
  std::vector<float> q = p;
  AdamStep({}, 0.1, g, state, q);
  AdamStep({}, 0.1, g, fresh_state, p);
  EXPECT_EQ(p, q);
}

TEST_F(OptimTest, ClipGlobalNormEqualsTorchClipGradNorm) {
  Rng rng(2);
  for (double max_norm : {0.5, 1e3}) {  // clipped, and left alone
    SCOPED_TRACE(::testing::Message() << "max_norm " << max_norm);
    std::vector<float> g = RandomVector(rng, kN);
    std::vector<torch::Tensor> tp = TorchParams(RandomVector(rng, kN));
    SetTorchGrads(tp, g);
    const double torch_norm = torch::nn::utils::clip_grad_norm_(tp, max_norm);
    const double norm = ClipGlobalNorm(max_norm, g);
    EXPECT_NEAR(norm, torch_norm, 1e-6 * torch_norm);
    ExpectCloseAbsolute("clipped grad", g,
                        torch::cat({tp[0].grad().flatten(), tp[1].grad()}),
                        1e-7);
  }
}

TEST_F(OptimTest, ClipGlobalNormScalesToTheLimit) {
  std::vector<float> g = {3.0f, 4.0f};  // norm 5
  EXPECT_DOUBLE_EQ(ClipGlobalNorm(1.0, g), 5.0);
  EXPECT_NEAR(g[0], 0.6f, 1e-6);
  EXPECT_NEAR(g[1], 0.8f, 1e-6);
}

TEST_F(OptimTest, PolyakAverageEqualsTheTorchTargetUpdate) {
  Rng rng(3);
  const std::vector<float> online = RandomVector(rng, kN);
  std::vector<float> target = RandomVector(rng, kN);
  torch::Tensor t = View(target, {kN});
  const torch::Tensor o = View(online, {kN});
  // agents/deep_training.cc PolyakUpdate
  t.mul_(1.0 - 0.005).add_(o, 0.005);
  PolyakAverage(0.005, online, target);
  ExpectCloseAbsolute("target", target, t, 1e-7);
}

TEST_F(OptimTest, LinearDecayLrFallsLinearlyThenStays) {
  EXPECT_DOUBLE_EQ(LinearDecayLr(1e-3, 1e-4, 0, 50), 1e-3);
  EXPECT_DOUBLE_EQ(LinearDecayLr(1e-3, 1e-4, 100, 0), 1e-3);
  EXPECT_NEAR(LinearDecayLr(1e-3, 1e-4, 100, 50), 5.5e-4, 1e-15);
  EXPECT_NEAR(LinearDecayLr(1e-3, 1e-4, 100, 100), 1e-4, 1e-15);
  EXPECT_NEAR(LinearDecayLr(1e-3, 1e-4, 100, 1000), 1e-4, 1e-15);
}

}  // namespace
}  // namespace dsf::native
