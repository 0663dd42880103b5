// DsfdqnLearner::SaveState / RestoreState (docs/design.md §9), host byte
// order, as ReplayBuffer::Save:
//
//   char[8] "DSFDQNST", u32 version (2)
//   i32 × 10 obs_dim, A, D, network.hidden, network.num_cosines, N, M, K,
//            fraction kind (FractionKind), proposal.hidden
//   i64 × 3  tasks begun, updates in the task, transitions observed
//   f64      the last update's loss
//   u8       in task
//   u64      finished networks, then for each: f64 × D w, its archive and
//            the fraction kind's modules (FQF: its proposal net's archive)
//   if in task: f64 × D w, archives online, target, Adam, then the kind's
//            modules (FQF: proposal net, its Adam)
//   the replay buffer (ReplayBuffer::Save)
//
// The native engine's (dsfdqn_native.cc) has its own magic, "DSFDQNNT".
#include <array>
#include <cstring>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "dsf/agents/deep_training.h"
#include "dsf/agents/dsfdqn.h"

namespace dsf {
namespace {

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool Get(std::istream& in, T* v) {
  in.read(reinterpret_cast<char*>(v), sizeof(T));
  return static_cast<bool>(in);
}

constexpr char kMagic[8] = {'D', 'S', 'F', 'D', 'Q', 'N', 'S', 'T'};
// Version 2 added the finished networks' proposal nets ("proposed").
constexpr uint32_t kVersion = 2;

}  // namespace

std::array<int32_t, 10> DsfdqnLearner::StateShape() const {
  return {obs_dim_,
          num_actions_,
          feature_dim_,
          config_.network.hidden,
          config_.network.num_cosines,
          config_.num_quantiles,
          config_.target_quantiles,
          config_.eval_quantiles,
          static_cast<int32_t>(fractions_->kind()),
          config_.proposal.hidden};
}

Status DsfdqnLearner::CheckStateMagic(const char* magic) const {
  const bool native = native_ != nullptr;
  const char* want = native ? kNativeStateMagic : kTorchStateMagic;
  const char* other = native ? kTorchStateMagic : kNativeStateMagic;
  if (std::memcmp(magic, want, 8) == 0) return Status::Ok();
  if (std::memcmp(magic, other, 8) == 0) {
    const char* engine = native ? "torch" : "native";
    return Status::InvalidArgument(
        std::string("this DSFDQN state is of the ") + engine +
        " engine: restore it into a learner with learner.dsfdqn.engine = \"" +
        engine + "\"");
  }
  return Status::InvalidArgument("not a DSFDQN learner state");
}

Status DsfdqnLearner::SaveState(std::ostream& out) const {
  if (native_ != nullptr) return NativeSaveState(out);
  out.write(kMagic, sizeof(kMagic));
  Put(out, kVersion);
  for (int32_t s : StateShape()) Put(out, s);
  Put(out, tasks_);
  Put(out, updates_);
  Put(out, steps_);
  Put(out, last_loss_);
  Put(out, static_cast<uint8_t>(in_task_));
  Put(out, static_cast<uint64_t>(finished_.size()));
  for (size_t i = 0; i < finished_.size(); ++i) {
    for (double x : finished_w_[i]) Put(out, x);
    DSF_RETURN_IF_ERROR(WriteModule(*finished_[i], out));
    DSF_RETURN_IF_ERROR(fractions_->SaveFinished(i, out));
  }
  if (in_task_) {
    for (double x : w_) Put(out, x);
    for (const Status& s :
         {WriteModule(*online_, out), WriteModule(*target_, out),
          WriteOptimizer(*optimizer_, out)}) {
      if (!s.ok()) return s;
    }
    DSF_RETURN_IF_ERROR(fractions_->SaveTask(out));
  }
  if (!out) return Status::IoError("stream failure writing the DSFDQN state");
  return replay_.Save(out);
}

Status DsfdqnLearner::RestoreState(std::istream& in) {
  if (native_ != nullptr) return NativeRestoreState(in);
  char magic[sizeof(kMagic)];
  in.read(magic, sizeof(magic));
  if (!in) return Status::InvalidArgument("not a DSFDQN learner state");
  DSF_RETURN_IF_ERROR(CheckStateMagic(magic));
  uint32_t version = 0;
  if (!Get(in, &version) || version != kVersion) {
    return Status::InvalidArgument(
        "DSFDQN learner state version " + std::to_string(version) +
        ", this build reads version " + std::to_string(kVersion));
  }
  const char* names[] = {
      "obs_dim",          "num_actions",         "feature_dim",
      "network.hidden",   "network.num_cosines", "num_quantiles",
      "target_quantiles", "eval_quantiles",      "fractions",
      "proposal.hidden"};
  const std::array<int32_t, 10> want = StateShape();
  for (size_t i = 0; i < std::size(want); ++i) {
    int32_t got = 0;
    if (!Get(in, &got))
      return Status::InvalidArgument("truncated DSFDQN state");
    if (got != want[i]) {
      return Status::InvalidArgument(
          std::string("DSFDQN state has ") + names[i] + " = " +
          std::to_string(got) + ", this learner " + std::to_string(want[i]) +
          ": restore into a learner made from the same config and "
          "environment");
    }
  }
  int64_t tasks = 0, updates = 0, steps = 0;
  double last_loss = 0.0;
  uint8_t in_task = 0;
  uint64_t finished = 0;
  if (!Get(in, &tasks) || !Get(in, &updates) || !Get(in, &steps) ||
      !Get(in, &last_loss) || !Get(in, &in_task) || !Get(in, &finished) ||
      finished > (1u << 20)) {
    return Status::InvalidArgument("truncated or corrupt DSFDQN state");
  }
  auto read_w = [&](std::vector<double>* w) {
    w->assign(feature_dim_, 0.0);
    for (double& x : *w) {
      if (!Get(in, &x)) return false;
    }
    return true;
  };
  // The finished networks, and the fraction kind's modules of every network,
  // into a fresh strategy: the learner's own changes only at the end.
  std::unique_ptr<FractionStrategy> fractions =
      MakeFractionStrategy(config_, risk_);
  std::vector<DsfNetwork> nets;
  std::vector<std::vector<double>> ws;
  for (uint64_t i = 0; i < finished; ++i) {
    std::vector<double> w;
    if (!read_w(&w)) return Status::InvalidArgument("truncated DSFDQN state");
    DsfNetwork net(obs_dim_, num_actions_, feature_dim_, config_.network);
    if (!device_.is_cpu()) net->to(device_);
    if (Status s = ReadModule(in, *net); !s.ok()) {
      return s.WithContext("finished network " + std::to_string(i));
    }
    DSF_RETURN_IF_ERROR(fractions->ReadFinished(in, i, net));
    nets.push_back(net);
    ws.push_back(std::move(w));
  }
  // the task in progress
  if (in_task != 0) {
    if (!read_w(&w_)) return Status::InvalidArgument("truncated DSFDQN state");
    w_tensor_ = torch::tensor(w_, torch::kFloat64).to(device_, torch::kFloat32);
    MakeNetworks(*fractions);
    if (Status s = ReadModule(in, *online_); !s.ok()) return s;
    if (Status s = ReadModule(in, *target_); !s.ok()) return s;
    if (Status s = ReadOptimizer(in, *optimizer_); !s.ok()) return s;
    DSF_RETURN_IF_ERROR(fractions->ReadTask(in));
  }
  if (Status s = replay_.Restore(in); !s.ok()) {
    return s.WithContext("DSFDQN replay buffer");
  }
  fractions_ = std::move(fractions);
  if (in_task != 0) {
    CacheParams();
  } else {
    current_.reset();
    acting_.reset();
  }
  tasks_ = tasks;
  updates_ = updates;
  steps_ = steps;
  last_loss_ = last_loss;
  in_task_ = in_task != 0;
  finished_ = std::move(nets);
  finished_w_ = std::move(ws);
  finished_params_.clear();
  for (DsfNetwork& net : finished_) finished_params_.push_back(ParamsOf(*net));
  return Status::Ok();
}

}  // namespace dsf
