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

FractionProposalNet FractionProposalNetFromNative(
    const native::ProposalShape& shape, std::span<const float> params) {
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  FractionProposalConfig config;
  config.hidden = shape.hidden;
  config.num_fractions = shape.fractions;
  PreserveTorchRng preserve_rng;  // construction draws initial weights
  FractionProposalNet net(shape.embedding, config);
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

void CopyProposalToNative(const FractionProposalNetImpl& net,
                          std::span<float> params) {
  int64_t offset = 0;
  for (const torch::Tensor& p : net.parameters()) {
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

NativeDsfPolicy::NativeDsfPolicy(const native::DsfShape& shape,
                                 std::span<const float> params,
                                 std::vector<double> task,
                                 const native::ProposalShape& proposal_shape,
                                 std::span<const float> proposal_params)
    : NativeDsfPolicy(shape, params, std::move(task),
                      proposal_shape.fractions) {
  native::CheckProposalShape(proposal_shape);
  DSF_CHECK_EQ(proposal_shape.embedding, shape.hidden);
  DSF_CHECK_EQ(static_cast<int64_t>(proposal_params.size()),
               proposal_shape.NumParams());
  proposal_shape_ = proposal_shape;
  proposal_params_ = proposal_params;
  proposal_ = std::make_unique<native::ProposalOutput>(proposal_shape, 1);
}

void NativeDsfPolicy::Own(std::shared_ptr<const std::vector<float>> params,
                          std::shared_ptr<const std::vector<float>> proposal) {
  DSF_CHECK(params != nullptr);
  DSF_CHECK_EQ(static_cast<int64_t>(params->size()), shape_.NumParams());
  DSF_CHECK_MSG((proposal != nullptr) == proposed(),
                "Own takes a proposal's parameters exactly when the policy "
                "has a proposal");
  owned_ = std::move(params);
  params_ = *owned_;
  if (proposal == nullptr) return;
  DSF_CHECK_EQ(static_cast<int64_t>(proposal->size()),
               proposal_shape_.NumParams());
  owned_proposal_ = std::move(proposal);
  proposal_params_ = *owned_proposal_;
}

const Fractions& NativeDsfPolicy::EvalFractions() const {
  DSF_CHECK_MSG(!proposed(),
                "an FQF policy's fractions depend on the state: read them "
                "with QuantilesAt");
  return eval_;
}

void NativeDsfPolicy::ResampleFractions(Rng& rng) {
  DSF_CHECK_MSG(!proposed(),
                "an FQF policy is evaluated at its proposal's fractions");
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
  if (!proposed()) {
    forward_.Quantiles(params_, s.x.data(), eval_tau_.data(), eval_.size(),
                       quantiles_.data());
    return;
  }
  // FQF: the proposal for s from the same torso embedding (detached), then
  // the quantiles at its midpoints
  const std::span<const float> e = forward_.Embed(params_, s.x.data());
  native::ProposeFractions(proposal_shape_, proposal_params_, e, *proposal_);
  forward_.QuantilesOfEmbedding(params_, proposal_->tau_hat().data(),
                                eval_.size(), quantiles_.data());
}

void NativeDsfPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int ad = shape_.out(), k = eval_.size();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(ad));
  Forward(s);
  if (proposed()) {
    // Σ_k (τ_{k+1} − τ_k) D(τ̂_k) with the proposal's bin masses for s, in
    // float
    const std::span<const float> mass = proposal_->mass();
    for (int j = 0; j < ad; ++j) {
      float sum = 0.0f;
      for (int q = 0; q < k; ++q) {
        sum += quantiles_[size_t{1} * q * ad + j] * mass[q];
      }
      out[j] = sum;
    }
    return;
  }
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
  if (!proposed()) {
    fractions->tau.assign(eval_.tau.begin(), eval_.tau.end());
    fractions->tau_hat.assign(eval_.tau_hat.begin(), eval_.tau_hat.end());
    return;
  }
  // the proposal's edges in double, their midpoints in double
  // (ProposedFractionsInDouble)
  const std::span<const float> tau = proposal_->tau();  // [K+1]
  fractions->tau.assign(tau.begin(), tau.end());
  fractions->tau_hat.resize(k);
  BinMidpoints(fractions->tau, fractions->tau_hat);
}

Status NativeDsfPolicy::WriteFileBody(PolicyWriter& out) const {
  // Kind 4's or 5's body as the libtorch policy of these parameters writes
  // it.
  if (proposed()) {
    const DsfNetPolicy as_torch(
        DsfNetworkFromNative(shape_, params_), task_,
        FractionProposalNetFromNative(proposal_shape_, proposal_params_));
    return as_torch.WriteFileBody(out);
  }
  const DsfNetPolicy as_torch(DsfNetworkFromNative(shape_, params_), task_,
                              eval_.size());
  return as_torch.WriteFileBody(out);
}

namespace {

// The native policy of a torch DSF policy read from a file body (kind 4
// or 5), with its own copies of the parameters.
std::unique_ptr<Policy> NativeOf(const DsfNetPolicy& torch_policy) {
  const DsfNetworkImpl& net = *torch_policy.network();
  const native::DsfShape shape{.obs = net.obs_dim(),
                               .actions = net.num_actions(),
                               .features = net.feature_dim(),
                               .hidden = net.config().hidden,
                               .cosines = net.config().num_cosines};
  auto params = std::make_shared<std::vector<float>>(shape.NumParams());
  CopyDsfToNative(net, *params);
  std::vector<double> task(torch_policy.Task().begin(),
                           torch_policy.Task().end());
  if (!torch_policy.FractionsDependOnState()) {
    auto policy = std::make_unique<NativeDsfPolicy>(
        shape, *params, std::move(task), torch_policy.NumQuantiles());
    policy->Own(std::move(params));
    return policy;
  }
  const FractionProposalNetImpl& proposal = *torch_policy.proposal();
  const native::ProposalShape proposal_shape{
      .embedding = proposal.embedding_dim(),
      .hidden = proposal.hidden(),
      .fractions = proposal.num_fractions()};
  auto proposal_params =
      std::make_shared<std::vector<float>>(proposal_shape.NumParams());
  CopyProposalToNative(proposal, *proposal_params);
  auto policy = std::make_unique<NativeDsfPolicy>(
      shape, *params, std::move(task), proposal_shape, *proposal_params);
  policy->Own(std::move(params), std::move(proposal_params));
  return policy;
}

}  // namespace

StatusOr<std::unique_ptr<Policy>> NativeDsfPolicy::ReadFileBody(
    PolicyReader& in) {
  StatusOr<std::unique_ptr<Policy>> read =
      DsfNetPolicy::ReadMidpointsFileBody(in);
  if (!read.ok()) return read.status();
  return NativeOf(static_cast<const DsfNetPolicy&>(**read));
}

StatusOr<std::unique_ptr<Policy>> NativeDsfPolicy::ReadProposedFileBody(
    PolicyReader& in) {
  StatusOr<std::unique_ptr<Policy>> read =
      DsfNetPolicy::ReadProposedFileBody(in);
  if (!read.ok()) return read.status();
  return NativeOf(static_cast<const DsfNetPolicy&>(**read));
}

}  // namespace dsf
