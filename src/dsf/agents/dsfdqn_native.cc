// DsfdqnLearner with engine = "native" (docs/design.md §5.2, §10): the
// networks, the update and acting on a native::DsfEngine
// (nn/native/dsf_engine.h) instead of libtorch; the replay buffer, the
// counters and the update schedule (Observe) are the learner's, shared
// with the torch engine (dsfdqn.cc).
#include <array>
#include <cstring>
#include <iterator>
#include <memory>
#include <string>
#include <utility>

#include "dsf/agents/dsfdqn.h"
#include "dsf/core/check.h"

namespace dsf {
namespace {

// The seed of task `task_index`'s network: SplitMix64 of (seed, task
// index), as SeedTorchForTask mixes them for the torch engine.
uint64_t TaskSeed(int64_t seed, int64_t task_index) {
  uint64_t z = static_cast<uint64_t>(seed) * 0x9E3779B97F4A7C15ULL +
               static_cast<uint64_t>(task_index) + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

template <typename T>
void Put(std::ostream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool Get(std::istream& in, T* v) {
  in.read(reinterpret_cast<char*>(v), sizeof(T));
  return static_cast<bool>(in);
}
void PutFloats(std::ostream& out, std::span<const float> xs) {
  out.write(reinterpret_cast<const char*>(xs.data()),
            static_cast<std::streamsize>(xs.size_bytes()));
}
bool GetFloats(std::istream& in, std::span<float> xs) {
  in.read(reinterpret_cast<char*>(xs.data()),
          static_cast<std::streamsize>(xs.size_bytes()));
  return static_cast<bool>(in);
}

Status Truncated(const std::string& what) {
  return Status::InvalidArgument(
      "DSFDQN (native) state is truncated: it ends inside " + what);
}

constexpr uint32_t kNativeStateVersion = 1;

}  // namespace

void DsfdqnLearner::NativeBeginTask() {
  // A fresh network from (seed, task index), its target copy, a fresh Adam
  // at the config's step size.
  Rng init(TaskSeed(config_.train.seed, tasks_));
  ++tasks_;
  native_->Reset(init);
  native_->set_lr(config_.train.lr);
  updates_ = 0;
  w_float_.assign(w_.begin(), w_.end());
  const native::DsfShape& shape = native_->shape();
  if (native_->settings().proposed) {
    // FQF: evaluated and acting at the online proposal for each state
    const native::FractionProposal& proposal = native_->proposal();
    native_current_ = std::make_unique<NativeDsfPolicy>(
        shape, native_->online(), w_, proposal.shape(), proposal.params());
  } else {
    native_current_ = std::make_unique<NativeDsfPolicy>(
        shape, native_->online(), w_, config_.eval_quantiles);
  }
  // IQN acts at K fresh samples per greedy action
  native_acting_.reset();
  if (fractions_->kind() == FractionKind::kSampled) {
    native_acting_ = std::make_unique<NativeDsfPolicy>(
        shape, native_->online(), w_, config_.eval_quantiles);
  }
  in_task_ = true;
}

void DsfdqnLearner::NativeUpdate(Rng& rng) {
  const int b = config_.train.batch_size;
  replay_.Sample(b, rng, &batch_);
  const native::DsfBatch batch{batch_.obs,        batch_.action,
                               batch_.phi,        batch_.next_obs,
                               batch_.terminated, batch_.weights};
  // a' over the finished networks ("gpi", FQF: each at its own proposal)
  // and the online one, then the fractions' draws, as the torch path's
  // order
  using Spans = std::span<const std::span<const float>>;
  const bool gpi = config_.train.target_action == "gpi";
  const Spans library = gpi ? Spans(native_library_) : Spans();
  const Spans proposals = gpi && native_->settings().proposed
                              ? Spans(native_library_proposals_)
                              : Spans();
  last_loss_ = native_->Update(batch, w_float_, library, rng,
                               native_sample_loss_, proposals);
  updates_ = native_->updates();
  if (replay_.prioritized()) {
    replay_.UpdatePriorities(std::span(batch_.indices).first(b),
                             native_sample_loss_);
  }
}

std::unique_ptr<Policy> DsfdqnLearner::NativeFinishTask() {
  // The policy gets its own copy of the online parameters, shared with the
  // GPI target set.
  auto params = std::make_shared<const std::vector<float>>(
      native_->online().begin(), native_->online().end());
  std::shared_ptr<const std::vector<float>> proposal;
  if (native_->settings().proposed) {
    // and of the online proposal, which stays with it
    const std::span<const float> p = native_->proposal().params();
    proposal = std::make_shared<const std::vector<float>>(p.begin(), p.end());
    native_library_proposals_.push_back(*proposal);
    native_finished_proposals_.push_back(proposal);
  }
  native_current_->Own(params, std::move(proposal));
  native_library_.push_back(*params);
  native_finished_.push_back(std::move(params));
  finished_w_.push_back(w_);
  native_acting_.reset();
  return std::move(native_current_);
}

// ---------------------------------------------------------------------------
// State: host byte order, as ReplayBuffer::Save.
//
//   char[8] "DSFDQNNT", u32 version (1)
//   i32 × 10 StateShape (as the torch engine's)
//   i64 × 3  tasks begun, updates in the task, transitions observed
//   f64      the last update's loss
//   u8       in task
//   u64      finished networks, then for each: f64 × D w, f32 × P;
//            proposed: f32 × Q its proposal
//   if in task: f64 × D w, f32 × P each: online, target, Adam's m and v;
//            i64 Adam's step; proposed: f32 × Q each: the online proposal,
//            its Adam's m and v; i64 its Adam's step
//   the replay buffer (ReplayBuffer::Save)
// (P = the network's parameters, Q = the proposal's.) The proposal's parts
// follow the fraction kind of the shape, so fixed and sampled states are
// what they were before FQF ran on this engine.

Status DsfdqnLearner::NativeSaveState(std::ostream& out) const {
  out.write(kNativeStateMagic, sizeof(kNativeStateMagic));
  Put(out, kNativeStateVersion);
  for (int32_t s : StateShape()) Put(out, s);
  Put(out, tasks_);
  Put(out, updates_);
  Put(out, steps_);
  Put(out, last_loss_);
  Put(out, static_cast<uint8_t>(in_task_));
  Put(out, static_cast<uint64_t>(native_finished_.size()));
  const bool proposed = native_->settings().proposed;
  for (size_t i = 0; i < native_finished_.size(); ++i) {
    for (double x : finished_w_[i]) Put(out, x);
    PutFloats(out, *native_finished_[i]);
    if (proposed) PutFloats(out, *native_finished_proposals_[i]);
  }
  if (in_task_) {
    for (double x : w_) Put(out, x);
    PutFloats(out, native_->online());
    PutFloats(out, native_->target());
    PutFloats(out, native_->adam().m);
    PutFloats(out, native_->adam().v);
    Put(out, native_->adam().step);
    if (proposed) {
      const native::FractionProposal& proposal = native_->proposal();
      PutFloats(out, proposal.params());
      PutFloats(out, proposal.adam().m);
      PutFloats(out, proposal.adam().v);
      Put(out, proposal.adam().step);
    }
  }
  if (!out) return Status::IoError("writing the DSFDQN state failed");
  return replay_.Save(out);
}

Status DsfdqnLearner::NativeRestoreState(std::istream& in) {
  // Header and shape.
  char magic[8];
  in.read(magic, sizeof(magic));
  if (!in) return Truncated("the magic string");
  DSF_RETURN_IF_ERROR(CheckStateMagic(magic));
  uint32_t version = 0;
  if (!Get(in, &version)) return Truncated("the version");
  if (version != kNativeStateVersion) {
    return Status::InvalidArgument(
        "unsupported DSFDQN (native) state version " + std::to_string(version) +
        " (this build reads version " + std::to_string(kNativeStateVersion) +
        ")");
  }
  const char* names[] = {
      "obs_dim",          "num_actions",         "feature_dim",
      "network.hidden",   "network.num_cosines", "num_quantiles",
      "target_quantiles", "eval_quantiles",      "fractions",
      "proposal.hidden"};
  const std::array<int32_t, 10> want = StateShape();
  for (size_t i = 0; i < std::size(want); ++i) {
    int32_t got = 0;
    if (!Get(in, &got)) return Truncated("the shape");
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
      !Get(in, &last_loss) || !Get(in, &in_task) || !Get(in, &finished)) {
    return Truncated("the counters");
  }
  if (tasks < 0 || updates < 0 || steps < 0 ||
      finished > static_cast<uint64_t>(tasks)) {
    return Status::InvalidArgument(
        "corrupt DSFDQN (native) state: " + std::to_string(finished) +
        " finished networks after " + std::to_string(tasks) + " tasks");
  }
  auto read_w = [&](std::vector<double>* w) {
    w->assign(feature_dim_, 0.0);
    for (double& x : *w) {
      if (!Get(in, &x)) return false;
    }
    return true;
  };
  // The finished networks (and proposals), read aside: the learner changes
  // only at the end.
  const bool proposed = native_->settings().proposed;
  const int64_t p = native_->shape().NumParams();
  const int64_t q = proposed ? native_->proposal().shape().NumParams() : 0;
  std::vector<std::shared_ptr<const std::vector<float>>> nets, proposals;
  std::vector<std::vector<double>> ws;
  for (uint64_t i = 0; i < finished; ++i) {
    std::vector<double> w;
    auto params = std::make_shared<std::vector<float>>(p);
    if (!read_w(&w) || !GetFloats(in, *params)) {
      return Truncated("finished network " + std::to_string(i));
    }
    nets.push_back(std::move(params));
    ws.push_back(std::move(w));
    if (proposed) {
      auto proposal = std::make_shared<std::vector<float>>(q);
      if (!GetFloats(in, *proposal)) {
        return Truncated("the proposal of finished network " +
                         std::to_string(i));
      }
      proposals.push_back(std::move(proposal));
    }
  }
  // The task in progress, into a fresh task of the engine.
  std::vector<double> task_w;
  std::vector<float> online(p), target(p), m(p), v(p);
  std::vector<float> proposal(q), proposal_m(q), proposal_v(q);
  int64_t step = 0, proposal_step = 0;
  if (in_task != 0) {
    if (!read_w(&task_w) || !GetFloats(in, online) || !GetFloats(in, target) ||
        !GetFloats(in, m) || !GetFloats(in, v) || !Get(in, &step)) {
      return Truncated("the task's networks and Adam state");
    }
    if (step < 0) return Status::InvalidArgument("negative Adam step");
    if (proposed) {
      if (!GetFloats(in, proposal) || !GetFloats(in, proposal_m) ||
          !GetFloats(in, proposal_v) || !Get(in, &proposal_step)) {
        return Truncated("the task's proposal and its Adam state");
      }
      if (proposal_step < 0) {
        return Status::InvalidArgument("negative Adam step of the proposal");
      }
    }
  }
  if (Status s = replay_.Restore(in); !s.ok()) {
    return s.WithContext("DSFDQN replay buffer");
  }
  native_finished_ = std::move(nets);
  native_finished_proposals_ = std::move(proposals);
  finished_w_ = std::move(ws);
  native_library_.clear();
  for (const auto& params : native_finished_)
    native_library_.push_back(*params);
  native_library_proposals_.clear();
  for (const auto& params : native_finished_proposals_)
    native_library_proposals_.push_back(*params);
  native_current_.reset();
  native_acting_.reset();
  in_task_ = false;
  if (in_task != 0) {
    w_ = std::move(task_w);
    tasks_ = tasks - 1;  // NativeBeginTask counts it again
    NativeBeginTask();
    std::ranges::copy(online, native_->online().begin());
    std::ranges::copy(target, native_->target().begin());
    native_->adam().m = std::move(m);
    native_->adam().v = std::move(v);
    native_->adam().step = step;
    if (proposed) {
      native::FractionProposal& live = native_->proposal();
      std::ranges::copy(proposal, live.params().begin());
      live.adam().m = std::move(proposal_m);
      live.adam().v = std::move(proposal_v);
      live.adam().step = proposal_step;
    }
    native_->set_updates(updates);
  }
  tasks_ = tasks;
  updates_ = updates;
  steps_ = steps;
  last_loss_ = last_loss;
  return Status::Ok();
}

}  // namespace dsf
