#include "dsf/agents/tabular_replay.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "dsf/core/check.h"

namespace dsf {

WideSumTree::WideSumTree(int64_t num_leaves) : num_leaves_(num_leaves) {
  DSF_CHECK_GE(num_leaves, 1);
  int64_t n = num_leaves;
  while (true) {
    const int64_t size = (n + 7) / 8 * 8;
    levels_.emplace_back(static_cast<size_t>(size), 0.0);
    if (size == 8) break;
    n = size / 8;
  }
}

void WideSumTree::SumUp(int64_t i) {
  for (size_t k = 1; k < levels_.size(); ++k) {
    i /= 8;
    const double* c = levels_[k - 1].data() + 8 * i;
    levels_[k][i] = ((c[0] + c[1]) + (c[2] + c[3])) +
                    ((c[4] + c[5]) + (c[6] + c[7]));
  }
  const double* c = levels_.back().data();
  sum_ = ((c[0] + c[1]) + (c[2] + c[3])) + ((c[4] + c[5]) + (c[6] + c[7]));
}

void WideSumTree::Set(int64_t i, double value) {
  DSF_CHECK(i >= 0 && i < num_leaves_);
  DSF_CHECK_MSG(value >= 0.0 && std::isfinite(value), "priority " << value);
  levels_[0][i] = value;
  SumUp(i);
}

void WideSumTree::Assign(std::span<const double> values) {
  DSF_CHECK_LE(values.size(), static_cast<size_t>(num_leaves_));
  for (std::vector<double>& level : levels_) {
    std::fill(level.begin(), level.end(), 0.0);
  }
  for (size_t i = 0; i < values.size(); ++i) {
    DSF_CHECK_MSG(values[i] >= 0.0 && std::isfinite(values[i]),
                  "priority " << values[i] << " of leaf " << i);
    levels_[0][i] = values[i];
  }
  // each group once, bottom up: the same sums as Set gives
  for (size_t k = 1; k < levels_.size(); ++k) {
    for (size_t p = 0; p < levels_[k].size(); ++p) {
      if (8 * p >= levels_[k - 1].size()) break;
      const double* c = levels_[k - 1].data() + 8 * p;
      levels_[k][p] = ((c[0] + c[1]) + (c[2] + c[3])) +
                      ((c[4] + c[5]) + (c[6] + c[7]));
    }
  }
  const double* c = levels_.back().data();
  sum_ = ((c[0] + c[1]) + (c[2] + c[3])) + ((c[4] + c[5]) + (c[6] + c[7]));
}

int64_t WideSumTree::FindPrefixSum(double u) const {
  DSF_CHECK_GT(sum_, 0.0);
  DSF_CHECK_GE(u, 0.0);
  int64_t g = 0;  // the group of 8 searched at this level
  for (size_t k = levels_.size(); k-- > 0;) {
    const double* c = levels_[k].data() + 8 * g;
    // go right only into mass: past the last child with mass, u overshot
    // the total by rounding and that child takes it
    int last = 7;
    while (last > 0 && c[last] <= 0.0) --last;
    int j = 0;
    while (j < last && u >= c[j]) {
      u -= c[j];
      ++j;
    }
    g = 8 * g + j;
  }
  return g;
}

void TabularReplayConfig::Fields(FieldVisitor& v) {
  v.Field("per_step", per_step,
          {.help = "replayed updates after every environment step, each "
                   "from a stored transition; 0 = no replay (SFOLS "
                   "reference: 5)",
           .min = 0.0,
           .max = 1000.0});
  v.Field("capacity", capacity,
          {.help = "transitions kept, shared by every task (a ring; 37 "
                   "bytes each at d = 3, plus about 9 bytes per slot for the "
                   "sum tree when prioritized)",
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
  v.Field("reprioritize", reprioritize,
          {.help = "at the start of every task, recompute each stored "
                   "transition's priority max(|δᵀw|, priority_floor) for "
                   "the new task's w under its first policy and target, "
                   "so experience of earlier tasks is replayed where it "
                   "matters for this one (beyond the SFOLS reference, "
                   "which keeps the last task's priorities); needs "
                   "prioritized"});
  v.Field("sweeps", sweeps,
          {.help = "at the start of every task, replay "
                   "every stored transition this many times, newest first: "
                   "a backward pass through each stored episode carries "
                   "values from its end to its start in one sweep (Lee et "
                   "al. 2019); costs sweeps x stored transitions updates "
                   "per task, no environment steps; each sets the "
                   "priorities, so reprioritize is then skipped (beyond "
                   "the SFOLS reference); 0 = none",
           .min = 0.0,
           .max = 100.0});
}

Status TabularReplayConfig::Validate(const std::string& section) const {
  if (reprioritize && !prioritized) {
    return Status::InvalidArgument(
        section + ".reprioritize = true recomputes the priorities of a "
                  "prioritized buffer, but " + section +
        ".prioritized = false: set prioritized = true or reprioritize = "
        "false");
  }
  return Status::Ok();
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
      tree_(config.prioritized ? config.capacity : 1) {
  DSF_CHECK_GE(config.capacity, 1);
  DSF_CHECK_GE(feature_dim, 1);
}

double TabularReplay::Floored(double priority) const {
  return std::isfinite(priority)
             ? std::max(std::abs(priority), config_.priority_floor)
             : config_.priority_floor;
}

void TabularReplay::AssignFloored() {
  DSF_CHECK(config_.prioritized);
  tree_.Assign(floored_);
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
    // the levels of the wide sum tree, each rounded up to a multiple of 8
    double n = c;
    while (true) {
      const double size = std::ceil(n / 8.0) * 8.0;
      bytes += size * sizeof(double);
      if (size == 8.0) break;
      n = size / 8.0;
    }
    if (config.reprioritize) bytes += c * sizeof(double);  // the scratch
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
