// Test helpers for the deep learners (tests only).
#ifndef DSF_AGENTS_DEEP_TEST_UTIL_H_
#define DSF_AGENTS_DEEP_TEST_UTIL_H_

#include <torch/torch.h>

#include <algorithm>
#include <vector>

namespace dsf::testing {

// How far `update` moves a network: the largest |θ_after − θ_before| over
// every parameter of `module`.
template <typename F>
double MaxParameterChange(const torch::nn::Module& module, F&& update) {
  std::vector<torch::Tensor> before;
  for (const torch::Tensor& p : module.parameters()) {
    before.push_back(p.detach().clone());
  }
  update();
  double change = 0.0;
  const std::vector<torch::Tensor> after = module.parameters();
  for (size_t i = 0; i < before.size(); ++i) {
    change =
        std::max(change, (after[i] - before[i]).abs().max().item<double>());
  }
  return change;
}

}  // namespace dsf::testing

#endif  // DSF_AGENTS_DEEP_TEST_UTIL_H_
