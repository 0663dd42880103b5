#include "dsf/agents/deep_policy.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>
#include <utility>

#include "dsf/agents/deep_training.h"
#include "dsf/agents/policy_io.h"
#include "dsf/core/check.h"

namespace dsf {

torch::Tensor ObservationTensor(const Observation& obs) {
  return torch::from_blob(const_cast<float*>(obs.x.data()),
                          {1, static_cast<int64_t>(obs.x.size())},
                          torch::kFloat32);
}

SfNetPolicy::SfNetPolicy(SfNetwork network, std::vector<double> task)
    : network_(std::move(network)),
      device_(ModuleDevice(*network_)),
      task_(std::move(task)) {
  DSF_CHECK_EQ(static_cast<int>(task_.size()), network_->feature_dim());
}

void SfNetPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int a = NumActions();
  const int d = FeatureDim();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * d));
  torch::NoGradGuard no_grad;
  const torch::Tensor psi = const_cast<SfNetwork&>(network_)
                                ->forward(ObservationTensor(s).to(device_))
                                .to(torch::kCPU)
                                .contiguous();  // [1, A, D]
  const float* p = psi.data_ptr<float>();
  for (int i = 0; i < a * d; ++i) out[i] = p[i];
}

void SfNetPolicy::Quantiles(const Observation&, std::span<double>) const {
  DSF_CHECK_MSG(false, "an SF policy has no quantiles (NumQuantiles() == 0)");
}

const Fractions& SfNetPolicy::EvalFractions() const {
  DSF_CHECK_MSG(false, "an SF policy has no fractions (NumQuantiles() == 0)");
  static const Fractions kNone;
  return kNone;
}

SfNetwork SfNetworkFromNative(const native::MlpShape& shape, int num_actions,
                              std::span<const float> params) {
  DSF_CHECK_GE(num_actions, 1);
  DSF_CHECK_EQ(shape.out % num_actions, 0);
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
  SfNetworkConfig config;
  config.hidden = shape.hidden;
  config.hidden_layers = shape.hidden_layers;
  PreserveTorchRng preserve_rng;  // construction draws initial weights
  SfNetwork net(shape.in, num_actions, shape.out / num_actions, config);
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (torch::Tensor& p : net->parameters()) {  // W_0, b_0, W_1, ...
    std::memcpy(p.data_ptr<float>(), params.data() + offset,
                sizeof(float) * p.numel());
    offset += p.numel();
  }
  DSF_CHECK_EQ(offset, shape.NumParams());
  return net;
}

void CopyToNative(const SfNetworkImpl& network, std::span<float> params) {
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

NativeSfPolicy::NativeSfPolicy(const native::MlpShape& shape, int num_actions,
                               std::span<const float> params,
                               std::vector<double> task)
    : shape_(shape),
      num_actions_(num_actions),
      params_(params),
      task_(std::move(task)),
      scratch_(2 * static_cast<size_t>(shape.hidden)),
      out_(shape.out) {
  native::CheckMlpShape(shape);
  DSF_CHECK_EQ(shape.out, num_actions * static_cast<int>(task_.size()));
  DSF_CHECK_EQ(static_cast<int64_t>(params.size()), shape.NumParams());
}

void NativeSfPolicy::Own(std::shared_ptr<const std::vector<float>> params) {
  DSF_CHECK(params != nullptr);
  DSF_CHECK_EQ(static_cast<int64_t>(params->size()), shape_.NumParams());
  owned_ = std::move(params);
  params_ = *owned_;
}

void NativeSfPolicy::Psi(const Observation& s, std::span<double> out) const {
  DSF_CHECK_EQ(s.x.size(), static_cast<size_t>(shape_.in));
  DSF_CHECK_EQ(out.size(), out_.size());
  native::MlpForwardOne(shape_, params_, s.x.data(), scratch_, out_.data());
  for (size_t i = 0; i < out_.size(); ++i) out[i] = out_[i];
}

void NativeSfPolicy::Quantiles(const Observation&, std::span<double>) const {
  DSF_CHECK_MSG(false, "an SF policy has no quantiles (NumQuantiles() == 0)");
}

const Fractions& NativeSfPolicy::EvalFractions() const {
  DSF_CHECK_MSG(false, "an SF policy has no fractions (NumQuantiles() == 0)");
  static const Fractions kNone;
  return kNone;
}

Status NativeSfPolicy::WriteFileBody(PolicyWriter& out) const {
  // Kind 3's body as the libtorch policy of these parameters writes it.
  const SfNetPolicy as_torch(SfNetworkFromNative(shape_, num_actions_, params_),
                             task_);
  return as_torch.WriteFileBody(out);
}

DsfNetPolicy::DsfNetPolicy(DsfNetwork network, std::vector<double> task,
                           int eval_quantiles)
    : network_(std::move(network)),
      device_(ModuleDevice(*network_)),
      task_(std::move(task)),
      eval_(FixedFractions(eval_quantiles)) {
  DSF_CHECK_GE(eval_quantiles, 1);
  DSF_CHECK_EQ(static_cast<int>(task_.size()), network_->feature_dim());
  eval_tau_ = torch::empty({1, eval_quantiles}, torch::kFloat32);
  WriteEvalTau();
}

DsfNetPolicy::DsfNetPolicy(DsfNetwork network, std::vector<double> task,
                           FractionProposalNet proposal)
    : DsfNetPolicy(std::move(network), std::move(task),
                   proposal->num_fractions()) {
  DSF_CHECK_EQ(proposal->embedding_dim(), network_->hidden());
  DSF_CHECK_MSG(ModuleDevice(*proposal) == device_,
                "the proposal net is on " << ModuleDevice(*proposal)
                                          << ", the network on " << device_);
  proposal_ = std::move(proposal);
}

const Fractions& DsfNetPolicy::EvalFractions() const {
  DSF_CHECK_MSG(!FractionsDependOnState(),
                "an FQF policy's fractions depend on the state: read them "
                "with QuantilesAt");
  return eval_;
}

void DsfNetPolicy::WriteEvalTau() {
  float* t = eval_tau_.data_ptr<float>();
  for (int k = 0; k < eval_.size(); ++k) {
    t[k] = static_cast<float>(eval_.tau_hat[k]);
  }
}

void DsfNetPolicy::ResampleFractions(Rng& rng) {
  DSF_CHECK_MSG(!FractionsDependOnState(),
                "an FQF policy is evaluated at its proposal's fractions");
  // K sorted U(0,1) draws, edges k/K (IQN acting, docs/design.md §5.2)
  Fractions sampled = SampledFractions(eval_.size(), rng);
  std::ranges::copy(sampled.tau_hat, eval_.tau_hat.begin());
  std::ranges::copy(sampled.tau, eval_.tau.begin());
  WriteEvalTau();
  at_midpoints_ = false;
  MarkChanged();
}

torch::Tensor DsfNetPolicy::Forward(const Observation& s,
                                    torch::Tensor* edges) const {
  torch::NoGradGuard no_grad;
  DsfNetwork& net = const_cast<DsfNetwork&>(network_);
  const torch::Tensor obs = ObservationTensor(s).to(device_);  // [1, O]
  if (!FractionsDependOnState()) {
    return net->forward(obs, eval_tau_.to(device_));  // [1, K, A, D]
  }
  // FQF: the proposal for s from the same torso embedding
  const torch::Tensor e = net->Embed(obs);  // [1, H]
  const ProposedFractions proposed =
      const_cast<FractionProposalNet&>(proposal_)->forward(e);
  if (edges != nullptr) *edges = proposed.tau;  // [1, K+1]
  return net->Quantiles(e, proposed.tau_hat);   // [1, K, A, D]
}

void DsfNetPolicy::Quantiles(const Observation& s,
                             std::span<double> out) const {
  QuantilesAt(s, out, nullptr);
}

void DsfNetPolicy::QuantilesAt(const Observation& s, std::span<double> out,
                               Fractions* fractions) const {
  const int a = NumActions();
  const int d = FeatureDim();
  const int k = NumQuantiles();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * k * d));
  torch::Tensor edges;  // [1, K+1], proposal policies only
  // [1, K, A, D] → [A, K, D], sorted along K per (a, feature).
  const torch::Tensor q =
      std::get<0>(Forward(s, &edges)[0].permute({1, 0, 2}).sort(/*dim=*/1))
          .to(torch::kCPU)
          .contiguous();
  const float* p = q.data_ptr<float>();
  for (int i = 0; i < a * k * d; ++i) out[i] = p[i];
  if (fractions == nullptr) return;
  if (!FractionsDependOnState()) {
    fractions->tau.assign(eval_.tau.begin(), eval_.tau.end());
    fractions->tau_hat.assign(eval_.tau_hat.begin(), eval_.tau_hat.end());
    return;
  }
  fractions->tau.resize(k + 1);
  fractions->tau_hat.resize(k);
  ProposedFractionsInDouble(edges, fractions->tau, fractions->tau_hat);
}

void DsfNetPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int a = NumActions();
  const int d = FeatureDim();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * d));
  torch::NoGradGuard no_grad;
  torch::Tensor edges;  // [1, K+1], proposal policies only
  const torch::Tensor q = Forward(s, &edges)[0];  // [K, A, D]
  // Σ_k (τ_{k+1} − τ_k) D(τ̂_k): equal masses 1/K at the midpoints, the
  // proposal's bin masses for s otherwise
  const torch::Tensor mean =
      (FractionsDependOnState() ? (q * edges[0].diff().view({-1, 1, 1})).sum(0)
                                : q.mean(/*dim=*/0))
          .to(torch::kCPU)
          .contiguous();  // [A, D]
  const float* p = mean.data_ptr<float>();
  for (int i = 0; i < a * d; ++i) out[i] = p[i];
}

// Policy files: kinds 3, 4, 5 and 6 (agents/policy_io.h, the layouts in
// deep_policy.h).

namespace {

// Networks of more parameters than this (8 GiB of floats) are refused.
constexpr double kMaxNetworkParameters = double(uint64_t{1} << 31);

// The shape and config of a network body, then the task w.
Status WriteNetworkHead(PolicyWriter& out, std::span<const uint64_t> dims,
                        std::span<const double> w) {
  for (uint64_t x : dims) out.U64(x);
  out.Doubles(w);
  if (!out.stream()) {
    return Status::IoError("writing the policy failed (stream error)");
  }
  return Status::Ok();
}

// A u64 field of a network header, in [lo, hi].
Status ReadBounded(PolicyReader& rd, const char* name, uint64_t lo, uint64_t hi,
                   uint64_t& x) {
  if (!rd.U64(x)) return PolicyTruncated(std::string("the size ") + name);
  if (x < lo || x > hi) {
    return Status::InvalidArgument(std::string("policy network size ") + name +
                                   " = " + std::to_string(x) +
                                   " is out of range [" + std::to_string(lo) +
                                   ", " + std::to_string(hi) + "]");
  }
  return Status::Ok();
}

enum class NetworkBody { kSf, kDsfMidpoints, kDsfProposed };

StatusOr<std::unique_ptr<Policy>> ReadNetworkBody(NetworkBody body,
                                                  PolicyReader& rd) {
  // Shape and network config, each within the range its config allows.
  const uint64_t int_max = std::numeric_limits<int>::max();
  uint64_t o = 0, a = 0, d = 0, hidden = 0, second = 0, k = 0;
  uint64_t proposal_hidden = 0;
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "O", 1, int_max, o));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "A", 1, int_max, a));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "D", 1, int_max, d));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "hidden", 1, 65536, hidden));
  if (body == NetworkBody::kSf) {
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "hidden_layers", 1, 16, second));
  } else {
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "num_cosines", 1, 4096, second));
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "K", 1, 1024, k));
    if (body == NetworkBody::kDsfProposed) {
      DSF_RETURN_IF_ERROR(
          ReadBounded(rd, "proposal hidden", 1, 65536, proposal_hidden));
    }
  }
  const double h = double(hidden);
  const double params = body == NetworkBody::kSf
                            ? double(o) * h + double(second - 1) * h * h +
                                  h * double(a) * double(d)
                            : double(o) * h + double(second) * h + h * h +
                                  h * double(a) * double(d);
  if (params > kMaxNetworkParameters) {
    return Status::InvalidArgument(
        "policy network of O = " + std::to_string(o) +
        ", A = " + std::to_string(a) + ", D = " + std::to_string(d) +
        ", hidden = " + std::to_string(hidden) +
        " is too large (more than 2^31 parameters)");
  }
  std::vector<double> w(d);
  if (!rd.Doubles(w)) return PolicyTruncated("the task w");

  // The network, built with the config's shape, then its saved tensors.
  // Construction draws initial weights from libtorch's global generator;
  // reading leaves it where it was.
  PreserveTorchRng preserve_rng;
  std::istream& in = rd.stream();
  if (body == NetworkBody::kSf) {
    SfNetworkConfig config;
    config.hidden = static_cast<int>(hidden);
    config.hidden_layers = static_cast<int>(second);
    SfNetwork net(static_cast<int>(o), static_cast<int>(a), static_cast<int>(d),
                  config);
    DSF_RETURN_IF_ERROR(ReadModule(in, *net).WithContext("policy network"));
    return std::unique_ptr<Policy>(
        std::make_unique<SfNetPolicy>(std::move(net), std::move(w)));
  }
  DsfNetworkConfig config;
  config.hidden = static_cast<int>(hidden);
  config.num_cosines = static_cast<int>(second);
  DsfNetwork net(static_cast<int>(o), static_cast<int>(a), static_cast<int>(d),
                 config);
  DSF_RETURN_IF_ERROR(ReadModule(in, *net).WithContext("policy network"));
  if (body == NetworkBody::kDsfMidpoints) {
    return std::unique_ptr<Policy>(std::make_unique<DsfNetPolicy>(
        std::move(net), std::move(w), static_cast<int>(k)));
  }
  FractionProposalConfig proposal_config;
  proposal_config.hidden = static_cast<int>(proposal_hidden);
  proposal_config.num_fractions = static_cast<int>(k);
  FractionProposalNet proposal(static_cast<int>(hidden), proposal_config);
  DSF_RETURN_IF_ERROR(
      ReadModule(in, *proposal).WithContext("policy fraction proposal net"));
  return std::unique_ptr<Policy>(std::make_unique<DsfNetPolicy>(
      std::move(net), std::move(w), std::move(proposal)));
}

}  // namespace

Status SfNetPolicy::WriteFileBody(PolicyWriter& out) const {
  const SfNetworkImpl& n = *network_;
  const uint64_t dims[5] = {uint64_t(n.obs_dim()), uint64_t(n.num_actions()),
                            uint64_t(n.feature_dim()),
                            uint64_t(n.config().hidden),
                            uint64_t(n.config().hidden_layers)};
  DSF_RETURN_IF_ERROR(WriteNetworkHead(out, dims, task_));
  return WriteModule(n, out.stream());
}

StatusOr<std::unique_ptr<Policy>> SfNetPolicy::ReadFileBody(PolicyReader& in) {
  return ReadNetworkBody(NetworkBody::kSf, in);
}

StatusOr<std::unique_ptr<Policy>> NativeSfPolicy::ReadFileBody(
    PolicyReader& in) {
  // Kind 3's body, then the network's parameters in the native layout.
  StatusOr<std::unique_ptr<Policy>> read =
      ReadNetworkBody(NetworkBody::kSf, in);
  if (!read.ok()) return read.status();
  const auto& torch_policy = static_cast<const SfNetPolicy&>(**read);
  const SfNetworkImpl& net = *torch_policy.network();
  native::MlpShape shape;
  shape.in = net.obs_dim();
  shape.hidden = net.config().hidden;
  shape.hidden_layers = net.config().hidden_layers;
  shape.out = net.num_actions() * net.feature_dim();
  auto params = std::make_shared<std::vector<float>>(shape.NumParams());
  CopyToNative(net, *params);
  auto policy = std::make_unique<NativeSfPolicy>(
      shape, net.num_actions(), *params,
      std::vector<double>(torch_policy.Task().begin(),
                          torch_policy.Task().end()));
  policy->Own(std::move(params));
  return std::unique_ptr<Policy>(std::move(policy));
}

Status DsfNetPolicy::WriteFileBody(PolicyWriter& out) const {
  const DsfNetworkImpl& n = *network_;
  const uint64_t dims[7] = {
      uint64_t(n.obs_dim()),
      uint64_t(n.num_actions()),
      uint64_t(n.feature_dim()),
      uint64_t(n.config().hidden),
      uint64_t(n.config().num_cosines),
      uint64_t(NumQuantiles()),
      FractionsDependOnState() ? uint64_t(proposal_->hidden()) : uint64_t{0}};
  const size_t num_dims = FractionsDependOnState() ? 7 : 6;
  DSF_RETURN_IF_ERROR(WriteNetworkHead(out, std::span(dims, num_dims), task_));
  DSF_RETURN_IF_ERROR(WriteModule(n, out.stream()));
  if (!FractionsDependOnState()) return Status::Ok();
  return WriteModule(*proposal_, out.stream());
}

StatusOr<std::unique_ptr<Policy>> DsfNetPolicy::ReadMidpointsFileBody(
    PolicyReader& in) {
  return ReadNetworkBody(NetworkBody::kDsfMidpoints, in);
}

StatusOr<std::unique_ptr<Policy>> DsfNetPolicy::ReadProposedFileBody(
    PolicyReader& in) {
  return ReadNetworkBody(NetworkBody::kDsfProposed, in);
}

}  // namespace dsf
