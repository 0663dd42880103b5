// SfdqnLearner with engine = "native" (docs/design.md §5.1, §10): the
// networks, the update and acting on a native::SfEngine
// (nn/native/sf_engine.h) instead of libtorch; the replay buffer, the
// counters and the update schedule (Observe) are the learner's, shared
// with the torch engine (sfdqn.cc).
#include <cstring>
#include <memory>
#include <string>
#include <utility>

#include "dsf/agents/sfdqn.h"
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
void Put(std::ostream& out, T x) {
  out.write(reinterpret_cast<const char*>(&x), sizeof(x));
}
template <typename T>
bool Get(std::istream& in, T& x) {
  in.read(reinterpret_cast<char*>(&x), sizeof(x));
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
      "SFDQN (native) state is truncated: it ends inside " + what);
}

constexpr uint32_t kNativeStateVersion = 1;

}  // namespace

void SfdqnLearner::NativeBeginTask() {
  // A fresh network from (seed, task index), its target copy, a fresh
  // Adam; an unfinished task's policy is dropped.
  Rng init(TaskSeed(config_.train.seed, task_index_));
  ++task_index_;
  native_->Reset(init);
  native_->InvalidateLibraryCache();  // a new w, perhaps a larger library
  updates_ = 0;
  native_current_ = std::make_unique<NativeSfPolicy>(
      native_->shape(), num_actions_, native_->online(), w_);
  w_float_.assign(w_.begin(), w_.end());
}

void SfdqnLearner::NativeUpdate(Rng& rng) {
  const int b = config_.train.batch_size;
  replay_.Sample(b, rng, &batch_);
  // The slots name the transitions for the cache of the finished
  // networks' values ("gpi" only).
  const std::span<const int64_t> slots =
      gpi_target_ ? std::span<const int64_t>(batch_.indices).first(b)
                  : std::span<const int64_t>();
  const native::SfBatch batch{batch_.obs,        batch_.action,
                              batch_.phi,        batch_.next_obs,
                              batch_.terminated, batch_.weights,
                              slots};
  // a' over the finished networks ("gpi"; none for "own") and the online
  // one; td_abs into the priorities' scratch.
  native_->Update(batch, w_float_, native_library_,
                  std::span(priorities_).first(b));
  updates_ = native_->updates();
  if (replay_.prioritized()) {
    replay_.UpdatePriorities(std::span(batch_.indices).first(b),
                             std::span(priorities_).first(b));
  }
}

std::unique_ptr<Policy> SfdqnLearner::NativeFinishTask() {
  // The policy gets its own copy of the online parameters, shared with the
  // GPI target set.
  auto params = std::make_shared<const std::vector<float>>(
      native_->online().begin(), native_->online().end());
  native_current_->Own(params);
  if (gpi_target_) {
    native_library_.push_back(*params);
    native_finished_.push_back(std::move(params));
  }
  return std::move(native_current_);
}

void SfdqnLearner::NativeClear() {
  native_current_.reset();
  native_finished_.clear();
  native_library_.clear();
  w_float_.clear();
  native_->InvalidateLibraryCache();
}

// ---------------------------------------------------------------------------
// State: host byte order, as ReplayBuffer::Save.
//
//   char[8] "DSFSFNAT", u32 version (1)
//   i64 × 8 obs_dim, A, D, hidden, hidden_layers, gpi target (0/1),
//           task index, updates (as the torch engine's)
//   u8      in task; if so: f64 × D w, then f32 × P each: online, target,
//           Adam's m and v; i64 Adam's step (P = the network's parameters)
//   u64     finished networks kept for GPI targets, then f32 × P each
//   the replay buffer (ReplayBuffer::Save)

Status SfdqnLearner::NativeSaveState(std::ostream& out) const {
  out.write(kNativeStateMagic, sizeof(kNativeStateMagic));
  Put<uint32_t>(out, kNativeStateVersion);
  for (int64_t x :
       {int64_t{obs_dim_}, int64_t{num_actions_}, int64_t{feature_dim_},
        int64_t{config_.network.hidden}, int64_t{config_.network.hidden_layers},
        int64_t{gpi_target_ ? 1 : 0}, task_index_, updates_}) {
    Put<int64_t>(out, x);
  }
  Put<uint8_t>(out, InTask() ? 1 : 0);
  if (InTask()) {
    for (double x : w_) Put<double>(out, x);
    PutFloats(out, native_->online());
    PutFloats(out, native_->target());
    PutFloats(out, native_->adam().m);
    PutFloats(out, native_->adam().v);
    Put<int64_t>(out, native_->adam().step);
  }
  Put<uint64_t>(out, native_finished_.size());
  for (const auto& params : native_finished_) PutFloats(out, *params);
  if (!out) return Status::IoError("writing the SFDQN state failed");
  return replay_.Save(out);
}

Status SfdqnLearner::NativeRestoreState(std::istream& in) {
  // Header and shape.
  char magic[8];
  in.read(magic, sizeof(magic));
  if (!in) return Truncated("the magic string");
  DSF_RETURN_IF_ERROR(CheckStateMagic(magic));
  uint32_t version = 0;
  if (!Get(in, version)) return Truncated("the version");
  if (version != kNativeStateVersion) {
    return Status::InvalidArgument("unsupported SFDQN (native) state version " +
                                   std::to_string(version) +
                                   " (this build reads version " +
                                   std::to_string(kNativeStateVersion) + ")");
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

  // The task in progress: its parameters and Adam state over a fresh task.
  uint8_t in_task = 0;
  if (!Get(in, in_task)) return fail(Truncated("the task flag"));
  if (in_task != 0) {
    std::vector<double> w(feature_dim_);
    for (double& x : w) {
      if (!Get(in, x)) return fail(Truncated("the task w"));
    }
    w_ = std::move(w);
    task_index_ = task_index - 1;  // NativeBeginTask counts it again
    NativeBeginTask();
    int64_t step = 0;
    if (!GetFloats(in, native_->online()) ||
        !GetFloats(in, native_->target()) ||
        !GetFloats(in, native_->adam().m) ||
        !GetFloats(in, native_->adam().v) || !Get(in, step)) {
      return fail(Truncated("the task's networks and Adam state"));
    }
    if (step < 0) return fail(Status::InvalidArgument("negative Adam step"));
    native_->adam().step = step;
    native_->set_updates(updates);
  }

  // Finished networks for GPI targets.
  uint64_t finished = 0;
  if (!Get(in, finished)) return fail(Truncated("the finished network count"));
  if (finished > static_cast<uint64_t>(task_index)) {
    return fail(Status::InvalidArgument("it lists " + std::to_string(finished) +
                                        " finished networks after " +
                                        std::to_string(task_index) + " tasks"));
  }
  for (uint64_t i = 0; i < finished; ++i) {
    auto params =
        std::make_shared<std::vector<float>>(native_->shape().NumParams());
    if (!GetFloats(in, *params)) return fail(Truncated("a finished network"));
    native_library_.push_back(*params);
    native_finished_.push_back(std::move(params));
  }
  task_index_ = task_index;
  updates_ = updates;
  const Status replay = replay_.Restore(in);
  if (!replay.ok()) return fail(replay);
  // Not saved: rebuilt as the restored run samples its slots, with the
  // values the lost cache held (sf_engine.h).
  native_->InvalidateLibraryCache();
  return Status::Ok();
}

}  // namespace dsf
