#include "dsf/agents/native_dsf_policy.h"

#include <algorithm>
#include <cstring>
#include <utility>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/policy_io.h"
#include "dsf/core/check.h"

namespace dsf {

DsfNetwork DsfNetworkFromNative(const native::DsfShape& shape,
                                std::span<const float> params) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  DsfNetworkConfig config;
  config.hidden = shape.hidden;
  config.num_cosines = shape.cosines;
  PreserveTorchRng preserve_rng;  // construction draws initial weights
  DsfNetwork net(shape.obs, shape.actions, shape.features, config);
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (torch::Tensor& p : net->parameters()) {
    std::memcpy(p.data_ptr<float>(), params.data() + offset,
                sizeof(float) * p.numel());
    offset += p.numel();
  }
  DSF_CHECK_EQ(offset, shape.NumParams());
  return net;
}

void CopyDsfToNative(const DsfNetworkImpl& network, std::span<float> params) {
  int64_t offset = 0;
  for (const torch::Tensor& p : network.parameters()) {
    const torch::Tensor c = p.detach().contiguous();
    DSF_CHECK_LE(offset + c.numel(), static_cast<int64_t>(params.size()));
    std::memcpy(params.data() + offset, c.data_ptr<float>(),
                sizeof(float) * c.numel());
    offset += c.numel();
  }
  DSF_CHECK_EQ(offset, static_cast<int64_t>(params.size()));
}

NativeDsfPolicy::NativeDsfPolicy(const native::DsfShape& shape,
                                 std::span<const float> params,
                                 std::vector<double> task, int eval_quantiles)
    : shape_(shape),
      params_(params),
      task_(std::move(task)),
      eval_(FixedFractions(eval_quantiles)),
      eval_tau_(eval_quantiles),
      forward_(shape, eval_quantiles),
      quantiles_(static_cast<size_t>(eval_quantiles) * shape.out()),
      column_(eval_quantiles) {
  native::CheckDsfShape(shape);
  DSF_CHECK_GE(eval_quantiles, 1);
  DSF_CHECK_EQ(static_cast<int>(task_.size()), shape.features);
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  for (int k = 0; k < eval_quantiles; ++k) {
    eval_tau_[k] = static_cast<float>(eval_.tau_hat[k]);
  }
}

void NativeDsfPolicy::Own(std::shared_ptr<const std::vector<float>> params) {
  DSF_CHECK(params != nullptr);
  DSF_CHECK_EQ(static_cast<int64_t>(params->size()), shape_.NumParams());
  owned_ = std::move(params);
  params_ = *owned_;
}

void NativeDsfPolicy::ResampleFractions(Rng& rng) {
  // SampledFractions(K, rng): K U(0,1) draws (redrawn at 0), sorted; the
  // edges k/K stay
  for (double& t : eval_.tau_hat) {
    do {
      t = rng.Uniform();
    } while (t == 0.0);
  }
  std::sort(eval_.tau_hat.begin(), eval_.tau_hat.end());
  for (int k = 0; k < eval_.size(); ++k) {
    eval_tau_[k] = static_cast<float>(eval_.tau_hat[k]);
  }
  at_midpoints_ = false;
}

void NativeDsfPolicy::Forward(const Observation& s) const {
  DSF_CHECK_EQ(s.x.size(), static_cast<size_t>(shape_.obs));
  forward_.Quantiles(params_, s.x.data(), eval_tau_.data(), eval_.size(),
                     quantiles_.data());
}

void NativeDsfPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int ad = shape_.out(), k = eval_.size();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(ad));
  Forward(s);
  // the mean of the K quantiles (q.mean(0) in float)
  for (int j = 0; j < ad; ++j) {
    float sum = 0.0f;
    for (int q = 0; q < k; ++q) sum += quantiles_[size_t{1} * q * ad + j];
    out[j] = sum / static_cast<float>(k);
  }
}

void NativeDsfPolicy::Quantiles(const Observation& s,
                                std::span<double> out) const {
  QuantilesAt(s, out, nullptr);
}

void NativeDsfPolicy::QuantilesAt(const Observation& s, std::span<double> out,
                                  Fractions* fractions) const {
  const int a = shape_.actions, d = shape_.features, ad = shape_.out();
  const int k = eval_.size();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a) * k * d);
  Forward(s);
  // [K, A, D] → [A, K, D], sorted along K per (action, feature)
  for (int act = 0; act < a; ++act) {
    for (int i = 0; i < d; ++i) {
      for (int q = 0; q < k; ++q) {
        column_[q] = quantiles_[size_t{1} * q * ad + act * d + i];
      }
      std::sort(column_.begin(), column_.end());
      for (int q = 0; q < k; ++q) {
        out[(size_t{1} * act * k + q) * d + i] = column_[q];
      }
    }
  }
  if (fractions == nullptr) return;
  fractions->tau.assign(eval_.tau.begin(), eval_.tau.end());
  fractions->tau_hat.assign(eval_.tau_hat.begin(), eval_.tau_hat.end());
}

Status NativeDsfPolicy::WriteFileBody(PolicyWriter& out) const {
  // Kind 4's body as the libtorch policy of these parameters writes it.
  const DsfNetPolicy as_torch(DsfNetworkFromNative(shape_, params_), task_,
                              eval_.size());
  return as_torch.WriteFileBody(out);
}

StatusOr<std::unique_ptr<Policy>> NativeDsfPolicy::ReadFileBody(
    PolicyReader& in) {
  StatusOr<std::unique_ptr<Policy>> read =
      DsfNetPolicy::ReadMidpointsFileBody(in);
  if (!read.ok()) return read.status();
  const auto& torch_policy = static_cast<const DsfNetPolicy&>(**read);
  const DsfNetworkImpl& net = *torch_policy.network();
  const native::DsfShape shape{.obs = net.obs_dim(),
                               .actions = net.num_actions(),
                               .features = net.feature_dim(),
                               .hidden = net.config().hidden,
                               .cosines = net.config().num_cosines};
  auto params = std::make_shared<std::vector<float>>(shape.NumParams());
  CopyDsfToNative(net, *params);
  auto policy = std::make_unique<NativeDsfPolicy>(
      shape, *params,
      std::vector<double>(torch_policy.Task().begin(),
                          torch_policy.Task().end()),
      torch_policy.NumQuantiles());
  policy->Own(std::move(params));
  return std::unique_ptr<Policy>(std::move(policy));
}

}  // namespace dsf
