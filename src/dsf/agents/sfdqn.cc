#include "dsf/agents/sfdqn.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cstring>
#include <mutex>
#include <string>
#include <utility>

#include "dsf/agents/deep_training.h"
#include "dsf/core/check.h"
#include "dsf/nn/threads.h"

namespace dsf {
namespace {

void CheckFloat(const torch::Tensor& t, int64_t dims, const char* name) {
  DSF_CHECK_MSG(
      t.defined() && t.scalar_type() == torch::kFloat && t.dim() == dims,
      name << " must be a " << dims << "-d float tensor, got "
           << (t.defined() ? t.sizes() : c10::IntArrayRef{}));
}

// ψ(s, a) [B, D] of the taken actions from ψ [B, A, D].
torch::Tensor GatherAction(const torch::Tensor& psi,
                           const torch::Tensor& action) {
  const int64_t b = psi.size(0);
  const int64_t d = psi.size(2);
  DSF_CHECK_MSG(action.scalar_type() == torch::kInt64 && action.dim() == 1 &&
                    action.size(0) == b,
                "action must be [" << b << "] int64, got " << action.sizes());
  return psi
      .gather(1, action.view({b, 1, 1}).expand({b, 1, d}))  // [B, 1, D]
      .squeeze(1);                                          // [B, D]
}

}  // namespace

torch::Tensor ScalarizedPsi(const SfNetwork& network, const torch::Tensor& obs,
                            const torch::Tensor& w) {
  SfNetworkImpl& net = *network.ptr();
  CheckFloat(obs, 2, "obs");
  CheckFloat(w, 1, "w");
  DSF_CHECK_EQ(obs.size(1), net.obs_dim());
  DSF_CHECK_EQ(w.size(0), net.feature_dim());
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> params = net.parameters();  // W0, b0, ...
  const size_t layers = params.size() / 2;
  DSF_CHECK_EQ(params.size(), 2 * layers);

  // Hidden layers: the same addmm + ReLU as torch::nn::Linear and ReLU.
  torch::Tensor h = obs;  // [B, O]
  for (size_t l = 0; l + 1 < layers; ++l) {
    h = torch::addmm(params[2 * l + 1], h, params[2 * l].t())
            .relu_();  // [B, H]
  }

  // Output layer contracted with w: W_w = Σ_i w_i W[a, i, :], b_w likewise.
  const int64_t a = net.num_actions();
  const int64_t d = net.feature_dim();
  const torch::Tensor& weight = params[2 * layers - 2];  // [A*D, H]
  const torch::Tensor& bias = params[2 * layers - 1];    // [A*D]
  const torch::Tensor w_weight =
      torch::matmul(w.view({1, 1, d}), weight.view({a, d, -1}))  // [A, 1, H]
          .squeeze(1);                                           // [A, H]
  const torch::Tensor w_bias = bias.view({a, d}).mv(w);          // [A]
  return torch::addmm(w_bias, h, w_weight.t());                  // [B, A]
}

torch::Tensor SfTargetAction(std::span<const SfNetwork> networks,
                             const torch::Tensor& next_obs,
                             const torch::Tensor& w) {
  DSF_CHECK_MSG(!networks.empty(), "SfTargetAction needs a network");
  torch::NoGradGuard no_grad;
  // max_i ψ_i(s', b)ᵀw, then argmax over b (first maximum: lowest action).
  torch::Tensor q = ScalarizedPsi(networks[0], next_obs, w);  // [B, A]
  for (size_t i = 1; i < networks.size(); ++i) {
    q = torch::maximum(q, ScalarizedPsi(networks[i], next_obs, w));  // [B, A]
  }
  return q.argmax(/*dim=*/1);  // [B]
}

torch::Tensor SfTdTarget(const SfNetwork& target, const torch::Tensor& next_obs,
                         const torch::Tensor& next_action,
                         const torch::Tensor& phi,
                         const torch::Tensor& terminated, double gamma) {
  CheckFloat(phi, 2, "phi");
  CheckFloat(terminated, 1, "terminated");
  const int64_t b = phi.size(0);
  DSF_CHECK_EQ(terminated.size(0), b);
  DSF_CHECK_EQ(phi.size(1), target->feature_dim());
  torch::NoGradGuard no_grad;
  const torch::Tensor next_psi =
      GatherAction(target.ptr()->forward(next_obs), next_action);  // [B, D]
  // γ(1 − terminated): 0 where the episode ended.
  const torch::Tensor discount =
      (1.0 - terminated).mul_(gamma).unsqueeze(1);  // [B, 1]
  return torch::addcmul(phi, next_psi, discount);   // [B, D]
}

SfLoss SfTdLoss(const SfNetwork& online, const torch::Tensor& obs,
                const torch::Tensor& action, const torch::Tensor& target,
                const torch::Tensor& weights, double huber) {
  CheckFloat(target, 2, "target");
  CheckFloat(weights, 1, "weights");
  DSF_CHECK_GE(huber, 0.0);
  const int64_t b = target.size(0);
  DSF_CHECK_EQ(weights.size(0), b);
  DSF_CHECK_EQ(target.size(1), online->feature_dim());
  const torch::Tensor psi =
      GatherAction(online.ptr()->forward(obs), action);  // [B, D]
  const torch::Tensor delta = psi - target;              // [B, D]
  const torch::Tensor per_feature =
      huber > 0.0 ? torch::huber_loss(psi, target, at::Reduction::None, huber)
                  : 0.5 * delta.square();  // [B, D]
  SfLoss out;
  out.loss = (per_feature.sum(1) * weights).mean();  // []
  out.td_abs = delta.detach().abs().sum(1);          // [B]
  return out;
}

// ---------------------------------------------------------------------------

Status ValidateSfdqnConfig(const SfdqnConfig& config) {
  return CheckTorchDevice("learner.sfdqn", config.device, config.engine);
}

namespace {

// config.device as a torch::Device, after the learner's own check (a bad
// device is refused here, before libtorch sees it).
torch::Device CheckedDevice(const SfdqnConfig& config) {
  const Status valid = ValidateSfdqnConfig(config);
  DSF_CHECK_MSG(valid.ok(), valid.message());
  return TorchDevice(config.device);
}

}  // namespace

SfdqnLearner::SfdqnLearner(const SfdqnConfig& config, const EnvSpec& spec)
    : config_(config),
      obs_dim_(spec.obs_dim),
      num_actions_(spec.num_actions),
      feature_dim_(spec.feature_dim),
      gamma_(spec.gamma),
      gpi_target_(config.train.target_action == "gpi"),
      device_(CheckedDevice(config)),
      replay_(config.train.replay, spec.obs_dim, spec.feature_dim) {
  DSF_CHECK_GE(obs_dim_, 1);
  DSF_CHECK_GE(num_actions_, 1);
  DSF_CHECK_GE(feature_dim_, 1);
  priorities_.resize(config_.train.batch_size);
  if (config_.engine == "native") {
    native::SfEngineSettings s;
    s.obs_dim = obs_dim_;
    s.num_actions = num_actions_;
    s.feature_dim = feature_dim_;
    s.hidden = config_.network.hidden;
    s.hidden_layers = config_.network.hidden_layers;
    s.batch_size = config_.train.batch_size;
    s.gamma = gamma_;
    s.huber = config_.huber;
    s.lr = config_.train.lr;
    s.lr_end = config_.train.lr_end;
    s.lr_decay_updates = config_.train.lr_decay_updates;
    s.grad_clip = config_.train.grad_clip;
    s.polyak = config_.train.target_update == "polyak";
    s.polyak_rate = config_.train.polyak;
    s.target_every = config_.train.target_every;
    // "gpi": the library's values of each replay slot, cached per task
    if (gpi_target_) s.library_cache_slots = config_.train.replay.capacity;
    native_ = std::make_unique<native::SfEngine>(s);
    return;
  }
  KeepTensorBuffersInHeap();
}

void SfdqnLearner::MakeTaskModules() {
  // drawn on the CPU (libtorch's global CPU generator), then moved: the
  // same initial weights on every device
  online_ = SfNetwork(obs_dim_, num_actions_, feature_dim_, config_.network);
  target_ = SfNetwork(obs_dim_, num_actions_, feature_dim_, config_.network);
  if (!device_.is_cpu()) {
    online_->to(device_);
    target_->to(device_);
  }
  HardUpdate(*target_, *online_);
  for (torch::Tensor& p : target_->parameters()) p.set_requires_grad(false);
  optimizer_ = std::make_unique<torch::optim::Adam>(
      online_->parameters(), torch::optim::AdamOptions(config_.train.lr));
  current_ = std::make_unique<SfNetPolicy>(online_, w_);
  w_tensor_ = torch::empty({feature_dim_}, torch::kFloat32);
  float* w = w_tensor_.data_ptr<float>();
  for (int i = 0; i < feature_dim_; ++i) w[i] = static_cast<float>(w_[i]);
  w_tensor_ = w_tensor_.to(device_);
}

void SfdqnLearner::BeginTask(std::span<const double> w) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(feature_dim_));
  w_.assign(w.begin(), w.end());
  if (native_ != nullptr) return NativeBeginTask();
  // An unfinished task is dropped, with its place in the GPI set.
  if (InTask() && gpi_target_) gpi_networks_.pop_back();
  SeedTorchForTask(config_.train.seed, task_index_);
  ++task_index_;
  MakeTaskModules();
  updates_ = 0;
  if (gpi_target_) gpi_networks_.push_back(online_);
}

const Policy& SfdqnLearner::Current() const {
  DSF_CHECK_MSG(InTask(), "no task in progress: call BeginTask");
  if (native_ != nullptr) return *native_current_;
  return *current_;
}

const SfNetwork& SfdqnLearner::online() const {
  DSF_CHECK_MSG(InTask(), "no task in progress: call BeginTask");
  DSF_CHECK_MSG(native_ == nullptr,
                "the native engine has no libtorch network: read "
                "native_engine()");
  return online_;
}

const SfNetwork& SfdqnLearner::target() const {
  DSF_CHECK_MSG(InTask(), "no task in progress: call BeginTask");
  DSF_CHECK_MSG(native_ == nullptr,
                "the native engine has no libtorch network: read "
                "native_engine()");
  return target_;
}

const native::SfEngine& SfdqnLearner::native_engine() const {
  DSF_CHECK_MSG(native_ != nullptr, "learner.sfdqn.engine is not native");
  return *native_;
}

void SfdqnLearner::Observe(const Transition& t, Rng& rng) {
  DSF_CHECK_MSG(InTask(), "Observe outside a task: call BeginTask");
  DSF_CHECK_MSG(
      t.action >= 0 && t.action < num_actions_,
      "action " << t.action << " outside [0, " << num_actions_ << ")");
  // the slot's transition changes: its cached library values go
  if (native_ != nullptr && gpi_target_) {
    native_->InvalidateLibraryCacheSlot(replay_.next_slot());
  }
  replay_.Add(t.obs.x, t.action, t.phi, t.next_obs.x, t.terminated);
  if (replay_.size() < config_.train.learning_starts) return;
  if (replay_.next_slot() % config_.train.update_every != 0) return;
  for (int k = 0; k < config_.train.updates_per_step; ++k) Update(rng);
}

void SfdqnLearner::Update(Rng& rng) {
  DSF_CHECK_MSG(InTask(), "Update outside a task: call BeginTask");
  if (native_ != nullptr) return NativeUpdate(rng);
  const int b = config_.train.batch_size;
  replay_.Sample(b, rng, &batch_);
  const BatchTensors batch =
      ToDevice(ViewBatch(batch_, obs_dim_, feature_dim_), device_);

  // Target: a' from the online network ("own", Algorithm 1 line 15) or GPI
  // over the finished networks and the online one, ψ from the target net.
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    const std::span<const SfNetwork> set =
        gpi_target_ ? std::span<const SfNetwork>(gpi_networks_)
                    : std::span<const SfNetwork>(&online_, 1);
    const torch::Tensor next_action =
        SfTargetAction(set, batch.next_obs, w_tensor_);  // [B]
    y = SfTdTarget(target_, batch.next_obs, next_action, batch.phi,
                   batch.terminated, gamma_);  // [B, D]
  }

  // Adam step on the per-feature Huber loss.
  const SfLoss loss = SfTdLoss(online_, batch.obs, batch.action, y,
                               batch.weights, config_.huber);
  OptimizerStep(config_.train, updates_, loss.loss, *optimizer_,
                /*extra=*/nullptr, *online_, *target_);
  ++updates_;

  // New priorities: |δ| summed over features.
  if (replay_.prioritized()) {
    const torch::Tensor td = loss.td_abs.to(torch::kCPU).contiguous();  // [B]
    std::memcpy(priorities_.data(), td.data_ptr<float>(), b * sizeof(float));
    replay_.UpdatePriorities(std::span(batch_.indices).first(b),
                             std::span(priorities_).first(b));
  }
  current_->MarkChanged();
}

std::unique_ptr<Policy> SfdqnLearner::FinishTask() {
  DSF_CHECK_MSG(InTask(), "FinishTask without BeginTask");
  if (native_ != nullptr) return NativeFinishTask();
  // The online network now belongs to the policy (and, for "gpi", stays in
  // gpi_networks_); nothing here changes it again.
  optimizer_.reset();
  target_ = SfNetwork(nullptr);
  online_ = SfNetwork(nullptr);
  return std::move(current_);
}

// ---------------------------------------------------------------------------
// State: host byte order, as ReplayBuffer::Save. The torch engine's:
//
//   char[8] "DSFSFDQN", u32 version (1)
//   i64 × 8 obs_dim, A, D, hidden, hidden_layers, gpi target (0/1),
//           task index, updates
//   u8      in task; if so: f64 × D w, then archives online, target, Adam
//   u64     finished networks kept for GPI targets, then one archive each
//   the replay buffer (ReplayBuffer::Save)
//
// The native engine's (sfdqn_native.cc) has its own magic, "DSFSFNAT".

namespace {

constexpr uint32_t kStateVersion = 1;

template <typename T>
void Put(std::ostream& out, T x) {
  out.write(reinterpret_cast<const char*>(&x), sizeof(x));
}
template <typename T>
bool Get(std::istream& in, T& x) {
  in.read(reinterpret_cast<char*>(&x), sizeof(x));
  return static_cast<bool>(in);
}

Status Truncated(const std::string& what) {
  return Status::InvalidArgument("SFDQN state is truncated: it ends inside " +
                                 what);
}

}  // namespace

Status SfdqnLearner::CheckStateMagic(const char (&magic)[8]) const {
  const bool native = native_ != nullptr;
  const char* want = native ? kNativeStateMagic : kTorchStateMagic;
  const char* other = native ? kTorchStateMagic : kNativeStateMagic;
  if (std::memcmp(magic, want, 8) == 0) return Status::Ok();
  if (std::memcmp(magic, other, 8) == 0) {
    const char* engine = native ? "torch" : "native";
    return Status::InvalidArgument(
        std::string("this SFDQN state is of the ") + engine +
        " engine: restore it into a learner with learner.sfdqn.engine = \"" +
        engine + "\"");
  }
  return Status::InvalidArgument(
      "not an SFDQN learner state (bad magic string; expected \"" +
      std::string(want, 8) + "\")");
}

Status SfdqnLearner::CheckStateHeader(
    std::span<const int64_t, 8> header) const {
  const int64_t want[6] = {obs_dim_,
                           num_actions_,
                           feature_dim_,
                           config_.network.hidden,
                           config_.network.hidden_layers,
                           gpi_target_ ? 1 : 0};
  const char* names[6] = {"obs_dim",
                          "actions",
                          "features",
                          "network.hidden",
                          "network.hidden_layers",
                          "target_action = gpi"};
  for (int i = 0; i < 6; ++i) {
    if (header[i] != want[i]) {
      return Status::InvalidArgument(
          std::string("SFDQN state is from another learner shape: ") +
          names[i] + " is " + std::to_string(header[i]) + " there but " +
          std::to_string(want[i]) + " here; restore into a learner made " +
          "from the same config and environment");
    }
  }
  if (header[6] < 0 || header[7] < 0) {
    return Status::InvalidArgument("SFDQN state has a negative counter");
  }
  return Status::Ok();
}

Status SfdqnLearner::SaveState(std::ostream& out) const {
  if (native_ != nullptr) return NativeSaveState(out);
  out.write(kTorchStateMagic, sizeof(kTorchStateMagic));
  Put<uint32_t>(out, kStateVersion);
  for (int64_t x :
       {int64_t{obs_dim_}, int64_t{num_actions_}, int64_t{feature_dim_},
        int64_t{config_.network.hidden}, int64_t{config_.network.hidden_layers},
        int64_t{gpi_target_ ? 1 : 0}, task_index_, updates_}) {
    Put<int64_t>(out, x);
  }
  Put<uint8_t>(out, InTask() ? 1 : 0);
  if (InTask()) {
    for (double x : w_) Put<double>(out, x);
    DSF_RETURN_IF_ERROR(WriteModule(*online_, out));
    DSF_RETURN_IF_ERROR(WriteModule(*target_, out));
    DSF_RETURN_IF_ERROR(WriteOptimizer(*optimizer_, out));
  }
  const size_t finished = gpi_networks_.size() - (InTask() && gpi_target_);
  Put<uint64_t>(out, finished);
  for (size_t i = 0; i < finished; ++i) {
    DSF_RETURN_IF_ERROR(WriteModule(*gpi_networks_[i], out));
  }
  if (!out) return Status::IoError("writing the SFDQN state failed");
  return replay_.Save(out);
}

Status SfdqnLearner::RestoreState(std::istream& in) {
  if (native_ != nullptr) return NativeRestoreState(in);
  // Header and shape.
  char magic[8];
  in.read(magic, sizeof(magic));
  if (!in) return Truncated("the magic string");
  DSF_RETURN_IF_ERROR(CheckStateMagic(magic));
  uint32_t version = 0;
  if (!Get(in, version)) return Truncated("the version");
  if (version != kStateVersion) {
    return Status::InvalidArgument(
        "unsupported SFDQN state version " + std::to_string(version) +
        " (this build reads version " + std::to_string(kStateVersion) + ")");
  }
  int64_t header[8];
  for (int64_t& x : header) {
    if (!Get(in, x)) return Truncated("the header");
  }
  DSF_RETURN_IF_ERROR(CheckStateHeader(header));
  const int64_t task_index = header[6];
  const int64_t updates = header[7];

  // From here on a failure leaves the learner as freshly made.
  Clear();
  auto fail = [this](Status status) {
    Clear();
    return status.WithContext("SFDQN state");
  };

  // The task in progress. Its networks are built (their initial draws
  // undone) and then overwritten.
  PreserveTorchRng preserve_rng;
  uint8_t in_task = 0;
  if (!Get(in, in_task)) return fail(Truncated("the task flag"));
  if (in_task != 0) {
    std::vector<double> w(feature_dim_);
    for (double& x : w) {
      if (!Get(in, x)) return fail(Truncated("the task w"));
    }
    w_ = std::move(w);
    MakeTaskModules();
    Status status = ReadModule(in, *online_);
    if (status.ok()) status = ReadModule(in, *target_);
    if (status.ok()) status = ReadOptimizer(in, *optimizer_);
    if (!status.ok()) return fail(status);
  }

  // Finished networks for GPI targets.
  uint64_t finished = 0;
  if (!Get(in, finished)) return fail(Truncated("the finished network count"));
  if (finished > static_cast<uint64_t>(task_index)) {
    return fail(Status::InvalidArgument("it lists " + std::to_string(finished) +
                                        " finished networks after " +
                                        std::to_string(task_index) + " tasks"));
  }
  std::vector<SfNetwork> networks;
  for (uint64_t i = 0; i < finished; ++i) {
    SfNetwork net(obs_dim_, num_actions_, feature_dim_, config_.network);
    if (!device_.is_cpu()) net->to(device_);
    const Status status = ReadModule(in, *net);
    if (!status.ok()) return fail(status);
    for (torch::Tensor& p : net->parameters()) p.set_requires_grad(false);
    networks.push_back(std::move(net));
  }
  if (InTask() && gpi_target_) networks.push_back(online_);
  gpi_networks_ = std::move(networks);
  task_index_ = task_index;
  updates_ = updates;
  const Status replay = replay_.Restore(in);
  if (!replay.ok()) return fail(replay);
  return Status::Ok();
}

void SfdqnLearner::Clear() {
  if (native_ != nullptr) NativeClear();
  task_index_ = 0;
  updates_ = 0;
  w_.clear();
  online_ = SfNetwork(nullptr);
  target_ = SfNetwork(nullptr);
  optimizer_.reset();
  current_.reset();
  gpi_networks_.clear();
  replay_.Clear();
}

}  // namespace dsf
