#include "dsf/agents/tabular_replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "dsf/core/check.h"

namespace dsf {

void TabularReplayConfig::Fields(FieldVisitor& v) {
  v.Field("per_step", per_step,
          {.help = "replayed updates after every environment step, each "
                   "from a stored transition; 0 = no replay (SFOLS "
                   "reference: 5)",
           .min = 0.0,
           .max = 1000.0});
  v.Field("capacity", capacity,
          {.help = "transitions kept, shared by every task (a ring; 37 "
                   "bytes each at d = 3, plus 16 bytes per slot rounded up "
                   "to a power of two when prioritized)",
           .min = 1.0});
  v.Field("prioritized", prioritized,
          {.help = "sample in proportion to max(|δᵀw|, priority_floor) of "
                   "each transition's last update (SFOLS reference), else "
                   "uniformly"});
  v.Field("priority_floor", priority_floor,
          {.help = "smallest priority, so every transition can be drawn "
                   "(SFOLS reference: 0.01)",
           .min = 0.0,
           .min_exclusive = true});
}

TabularReplay::TabularReplay(const TabularReplayConfig& config,
                             int feature_dim)
    : config_(config),
      feature_dim_(feature_dim),
      state_(config.capacity),
      action_(config.capacity),
      next_state_(config.capacity),
      terminated_(config.capacity),
      phi_(static_cast<size_t>(config.capacity) * feature_dim),
      tree_(config.prioritized ? config.capacity : 1, /*track_min=*/false) {
  DSF_CHECK_GE(config.capacity, 1);
  DSF_CHECK_GE(feature_dim, 1);
}

double TabularReplay::Floored(double priority) const {
  return std::isfinite(priority)
             ? std::max(std::abs(priority), config_.priority_floor)
             : config_.priority_floor;
}

int64_t TabularReplay::Add(int state, int action, std::span<const double> phi,
                           int next_state, bool terminated, double priority) {
  DSF_CHECK_EQ(phi.size(), static_cast<size_t>(feature_dim_));
  const int64_t i = next_;
  state_[i] = state;
  action_[i] = action;
  next_state_[i] = next_state;
  terminated_[i] = terminated ? 1 : 0;
  std::copy(phi.begin(), phi.end(), phi_.begin() + i * feature_dim_);
  if (config_.prioritized) tree_.Set(i, Floored(priority));
  next_ = (next_ + 1) % config_.capacity;
  size_ = std::min(size_ + 1, config_.capacity);
  return i;
}

int64_t TabularReplay::Sample(Rng& rng) const {
  DSF_CHECK_GT(size_, 0);
  if (!config_.prioritized) {
    return static_cast<int64_t>(rng.NextU64() % static_cast<uint64_t>(size_));
  }
  return tree_.FindPrefixSum(rng.Uniform() * tree_.Sum());
}

void TabularReplay::SetPriority(int64_t slot, double priority) {
  DSF_CHECK(slot >= 0 && slot < size_);
  if (config_.prioritized) tree_.Set(slot, Floored(priority));
}

double TabularReplay::BytesFor(const TabularReplayConfig& config,
                               int feature_dim) {
  const double c = static_cast<double>(config.capacity);
  double bytes = c * (3 * sizeof(int32_t) + sizeof(uint8_t) +
                      feature_dim * sizeof(double));
  if (config.prioritized) {
    double leaves = 1;
    while (leaves < c) leaves *= 2;
    bytes += 2.0 * leaves * sizeof(double);  // the sums only
  }
  return bytes;
}

namespace {

constexpr char kMagic[8] = {'D', 'S', 'F', 'T', 'B', 'R', 'P', 'L'};
constexpr uint32_t kVersion = 1;

template <typename T>
void Write(std::ostream& out, std::span<const T> xs) {
  out.write(reinterpret_cast<const char*>(xs.data()),
            static_cast<std::streamsize>(xs.size_bytes()));
}
template <typename T>
bool Read(std::istream& in, std::span<T> xs) {
  in.read(reinterpret_cast<char*>(xs.data()),
          static_cast<std::streamsize>(xs.size_bytes()));
  return static_cast<size_t>(in.gcount()) == xs.size_bytes();
}

}  // namespace

Status TabularReplay::Save(std::ostream& out) const {
  const size_t n = static_cast<size_t>(size_);
  out.write(kMagic, sizeof(kMagic));
  const int64_t head[5] = {kVersion, config_.capacity, feature_dim_,
                           config_.prioritized ? 1 : 0, size_};
  Write<int64_t>(out, head);
  Write<int64_t>(out, std::span<const int64_t>(&next_, 1));
  Write<int32_t>(out, std::span(state_).first(n));
  Write<int32_t>(out, std::span(action_).first(n));
  Write<int32_t>(out, std::span(next_state_).first(n));
  Write<uint8_t>(out, std::span(terminated_).first(n));
  Write<double>(out, std::span(phi_).first(n * feature_dim_));
  if (config_.prioritized) Write<double>(out, tree_.Leaves(size_));
  if (!out) return Status::IoError("cannot write the tabular replay buffer");
  return Status::Ok();
}

Status TabularReplay::Restore(std::istream& in) {
  char magic[8];
  int64_t head[5];
  int64_t next = 0;
  if (!Read<char>(in, magic) ||
      std::memcmp(magic, kMagic, sizeof(kMagic)) != 0 ||
      !Read<int64_t>(in, head) || !Read<int64_t>(in, {&next, 1})) {
    return Status::InvalidArgument(
        "not a tabular replay buffer state (bad header)");
  }
  if (head[0] != kVersion || head[1] != config_.capacity ||
      head[2] != feature_dim_ || head[3] != (config_.prioritized ? 1 : 0)) {
    return Status::InvalidArgument(
        "the tabular replay buffer state is from another config (capacity " +
        std::to_string(head[1]) + ", features " + std::to_string(head[2]) +
        ", prioritized " + std::to_string(head[3]) + ")");
  }
  const int64_t size = head[4];
  if (size < 0 || size > config_.capacity || next < 0 ||
      next >= config_.capacity) {
    return Status::InvalidArgument("tabular replay buffer state: bad size");
  }
  const size_t n = static_cast<size_t>(size);
  std::vector<double> leaves(config_.prioritized ? n : 0);
  if (!Read<int32_t>(in, std::span(state_).first(n)) ||
      !Read<int32_t>(in, std::span(action_).first(n)) ||
      !Read<int32_t>(in, std::span(next_state_).first(n)) ||
      !Read<uint8_t>(in, std::span(terminated_).first(n)) ||
      !Read<double>(in, std::span(phi_).first(n * feature_dim_)) ||
      !Read<double>(in, std::span(leaves))) {
    return Status::InvalidArgument(
        "the tabular replay buffer state is truncated");
  }
  for (double p : leaves) {
    if (!(p > 0.0) || !std::isfinite(p)) {
      return Status::InvalidArgument(
          "tabular replay buffer state: a priority is not positive");
    }
  }
  size_ = size;
  next_ = next;
  if (config_.prioritized) tree_.Assign(leaves);
  return Status::Ok();
}

}  // namespace dsf
