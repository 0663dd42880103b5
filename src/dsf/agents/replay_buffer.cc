#include "dsf/agents/replay_buffer.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "dsf/core/check.h"

namespace dsf {

void ReplayConfig::Fields(FieldVisitor& v) {
  v.Field("capacity", capacity,
          {.help = "transitions kept, oldest overwritten first (SFOLS "
                   "reference: 1e6); memory C·(2·obs_dim + D)·4 bytes",
           .min = 1.0,
           .max = 1e9});
  v.Field("prioritized", prioritized,
          {.help = "proportional prioritized replay (Schaul et al. 2016); "
                   "false: uniform"});
  v.Field("alpha", alpha,
          {.help = "priority exponent α: P(i) ∝ (|δ_i| + ε)^α; 0 = uniform "
                   "(Schaul et al.: 0.6)",
           .min = 0.0,
           .max = 1.0});
  v.Field("beta", beta,
          {.help = "importance weight exponent β: w_i ∝ (N·P(i))^−β; 1 = full "
                   "correction (Schaul et al.: 0.4)",
           .min = 0.0,
           .max = 1.0});
  v.Field("eps", eps,
          {.help = "ε added to every priority so no transition has P(i) = 0",
           .min = 0.0,
           .min_exclusive = true});
}

// ---------------------------------------------------------------------------
// PriorityTree

PriorityTree::PriorityTree(int64_t num_leaves)
    : num_leaves_(num_leaves),
      leaves_(std::bit_ceil(static_cast<uint64_t>(num_leaves))) {
  DSF_CHECK_GE(num_leaves, 1);
  sum_.assign(2 * leaves_, 0.0);
  min_.assign(2 * leaves_, std::numeric_limits<double>::infinity());
}

void PriorityTree::Set(int64_t i, double value) {
  DSF_CHECK(i >= 0 && i < num_leaves_);
  DSF_CHECK_MSG(value > 0.0 && std::isfinite(value), "priority " << value);
  int64_t node = leaves_ + i;
  sum_[node] = value;
  min_[node] = value;
  // recompute each ancestor from its two children
  for (node /= 2; node >= 1; node /= 2) {
    sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
    min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
  }
}

void PriorityTree::Clear() {
  std::fill(sum_.begin(), sum_.end(), 0.0);
  std::fill(min_.begin(), min_.end(), std::numeric_limits<double>::infinity());
}

void PriorityTree::Assign(std::span<const double> values) {
  DSF_CHECK_LE(values.size(), static_cast<size_t>(num_leaves_));
  Clear();
  for (size_t i = 0; i < values.size(); ++i) {
    DSF_CHECK_MSG(values[i] > 0.0 && std::isfinite(values[i]),
                  "priority " << values[i] << " of leaf " << i);
    sum_[leaves_ + i] = values[i];
    min_[leaves_ + i] = values[i];
  }
  // each level from the one below, bottom up
  for (int64_t node = leaves_ - 1; node >= 1; --node) {
    sum_[node] = sum_[2 * node] + sum_[2 * node + 1];
    min_[node] = std::min(min_[2 * node], min_[2 * node + 1]);
  }
}

int64_t PriorityTree::FindPrefixSum(double u) const {
  DSF_CHECK_GT(Sum(), 0.0);
  DSF_CHECK_GE(u, 0.0);
  int64_t node = 1;
  while (node < leaves_) {
    const int64_t left = 2 * node;
    // go right only into mass: an empty right subtree means u overshot Σ
    // by rounding, and the last non-empty leaf takes it
    if (u < sum_[left] || sum_[left + 1] <= 0.0) {
      node = left;
    } else {
      u -= sum_[left];
      node = left + 1;
    }
  }
  return node - leaves_;
}

// ---------------------------------------------------------------------------
// ReplayBuffer

ReplayBuffer::ReplayBuffer(const ReplayConfig& config, int obs_dim,
                           int feature_dim)
    : config_(config),
      capacity_(config.capacity),
      obs_dim_(obs_dim),
      feature_dim_(feature_dim),
      tree_(config.prioritized ? config.capacity : 1) {
  DSF_CHECK(config.capacity >= 1 && config.capacity <= 1000000000);
  DSF_CHECK(config.alpha >= 0.0 && config.alpha <= 1.0);
  DSF_CHECK(config.beta >= 0.0 && config.beta <= 1.0);
  DSF_CHECK_GT(config.eps, 0.0);
  DSF_CHECK_GE(obs_dim, 1);
  DSF_CHECK_GE(feature_dim, 1);
  const size_t c = static_cast<size_t>(capacity_);
  obs_.assign(c * obs_dim_, 0.0f);
  action_.assign(c, 0);
  phi_.assign(c * feature_dim_, 0.0f);
  next_obs_.assign(c * obs_dim_, 0.0f);
  terminated_.assign(c, 0);
}

double ReplayBuffer::BytesFor(const ReplayConfig& config, int obs_dim,
                              int feature_dim) {
  const double c = static_cast<double>(config.capacity);
  const double per_transition =
      (2.0 * obs_dim + feature_dim) * sizeof(float) + sizeof(int32_t) +
      sizeof(uint8_t);
  double bytes = c * per_transition;
  if (config.prioritized) {
    // PriorityTree: 2L nodes of sum and of min (doubles), L = the next
    // power of two >= capacity
    double leaves = 1;
    while (leaves < c) leaves *= 2;
    bytes += 2.0 * 2.0 * leaves * sizeof(double);
  }
  return bytes;
}

void ReplayBuffer::Add(std::span<const float> obs, int action,
                       std::span<const double> phi,
                       std::span<const float> next_obs, bool terminated) {
  DSF_CHECK_EQ(obs.size(), static_cast<size_t>(obs_dim_));
  DSF_CHECK_EQ(next_obs.size(), static_cast<size_t>(obs_dim_));
  DSF_CHECK_EQ(phi.size(), static_cast<size_t>(feature_dim_));
  DSF_CHECK_GE(action, 0);
  const size_t i = static_cast<size_t>(next_);
  std::copy(obs.begin(), obs.end(), obs_.begin() + i * obs_dim_);
  std::copy(next_obs.begin(), next_obs.end(), next_obs_.begin() + i * obs_dim_);
  std::transform(phi.begin(), phi.end(), phi_.begin() + i * feature_dim_,
                 [](double x) { return static_cast<float>(x); });
  action_[i] = action;
  terminated_[i] = terminated ? 1 : 0;
  // a new transition is sampled at least once soon (Schaul et al. Alg. 1)
  if (config_.prioritized) {
    tree_.Set(next_, std::pow(max_priority_, config_.alpha));
  }
  next_ = (next_ + 1) % capacity_;
  size_ = std::min(size_ + 1, capacity_);
}

void ReplayBuffer::Sample(int batch, Rng& rng, Batch* out) const {
  DSF_CHECK_GT(size_, 0);
  DSF_CHECK_GE(batch, 1);
  const size_t b = static_cast<size_t>(batch);
  out->size = batch;
  out->obs.resize(b * obs_dim_);
  out->action.resize(b);
  out->phi.resize(b * feature_dim_);
  out->next_obs.resize(b * obs_dim_);
  out->terminated.resize(b);
  out->indices.resize(b);
  out->weights.resize(b);

  // draw the slots: uniform, or one per equal segment of Σ p^α
  if (!config_.prioritized) {
    for (size_t k = 0; k < b; ++k) {
      out->indices[k] = rng.UniformInt(static_cast<int>(size_));
      out->weights[k] = 1.0f;
    }
  } else {
    const double total = tree_.Sum();
    const double segment = total / batch;
    // w_i = (N·P(i))^−β / (N·P_min)^−β = (p_i / p_min)^−β
    const double p_min = tree_.Min();
    for (size_t k = 0; k < b; ++k) {
      const double u = segment * (static_cast<double>(k) + rng.Uniform());
      const int64_t i = tree_.FindPrefixSum(u);
      out->indices[k] = i;
      out->weights[k] =
          static_cast<float>(std::pow(tree_.Leaf(i) / p_min, -config_.beta));
    }
  }

  // gather the rows of the drawn slots
  for (size_t k = 0; k < b; ++k) {
    const size_t i = static_cast<size_t>(out->indices[k]);
    std::copy_n(obs_.begin() + i * obs_dim_, obs_dim_,
                out->obs.begin() + k * obs_dim_);
    std::copy_n(next_obs_.begin() + i * obs_dim_, obs_dim_,
                out->next_obs.begin() + k * obs_dim_);
    std::copy_n(phi_.begin() + i * feature_dim_, feature_dim_,
                out->phi.begin() + k * feature_dim_);
    out->action[k] = action_[i];
    out->terminated[k] = terminated_[i] ? 1.0f : 0.0f;
  }
}

void ReplayBuffer::UpdatePriorities(std::span<const int64_t> indices,
                                    std::span<const float> priorities) {
  DSF_CHECK(config_.prioritized);
  DSF_CHECK_EQ(indices.size(), priorities.size());
  for (size_t k = 0; k < indices.size(); ++k) {
    DSF_CHECK(indices[k] >= 0 && indices[k] < size_);
    DSF_CHECK_MSG(priorities[k] >= 0.0f && std::isfinite(priorities[k]),
                  "priority " << priorities[k] << " of slot " << indices[k]);
    // p_i = |δ_i| + ε, stored as p_i^α (Schaul et al., Section 3.3)
    const double p = static_cast<double>(priorities[k]) + config_.eps;
    tree_.Set(indices[k], std::pow(p, config_.alpha));
    max_priority_ = std::max(max_priority_, p);
  }
}

void ReplayBuffer::Clear() {
  size_ = 0;
  next_ = 0;
  max_priority_ = 1.0;
  if (config_.prioritized) tree_.Clear();
}

std::span<const float> ReplayBuffer::obs(int64_t i) const {
  DSF_CHECK(i >= 0 && i < size_);
  return std::span<const float>(obs_).subspan(i * obs_dim_, obs_dim_);
}
int ReplayBuffer::action(int64_t i) const {
  DSF_CHECK(i >= 0 && i < size_);
  return action_[i];
}
std::span<const float> ReplayBuffer::phi(int64_t i) const {
  DSF_CHECK(i >= 0 && i < size_);
  return std::span<const float>(phi_).subspan(i * feature_dim_, feature_dim_);
}
std::span<const float> ReplayBuffer::next_obs(int64_t i) const {
  DSF_CHECK(i >= 0 && i < size_);
  return std::span<const float>(next_obs_).subspan(i * obs_dim_, obs_dim_);
}
bool ReplayBuffer::terminated(int64_t i) const {
  DSF_CHECK(i >= 0 && i < size_);
  return terminated_[i] != 0;
}
double ReplayBuffer::priority(int64_t i) const {
  DSF_CHECK(config_.prioritized);
  DSF_CHECK(i >= 0 && i < size_);
  return tree_.Leaf(i);
}
double ReplayBuffer::total_priority() const {
  DSF_CHECK(config_.prioritized);
  return tree_.Sum();
}

// ---------------------------------------------------------------------------
// Save and Restore

namespace {

// The format, version 1, every number little-endian:
//
//   char[8]  magic "DSFRPLAY"
//   u32      version (1)
//   u32      prioritized (0 or 1)
//   u64 × 5  capacity C, obs_dim O, feature_dim D, size N, next slot
//   f64 × 2  α, ε
//   f32 × N·O obs, i32 × N actions, f32 × N·D φ, f32 × N·O next_obs,
//   u8 × N   terminated
//   prioritized only: f64 max priority, f64 × N leaves p_i^α
//
// Only the N stored slots are written; the trees are rebuilt from their
// leaves, which gives the same nodes bit for bit (PriorityTree).
constexpr char kMagic[8] = {'D', 'S', 'F', 'R', 'P', 'L', 'A', 'Y'};
constexpr uint32_t kVersion = 1;

// Byte order of one value, swapped on a big-endian host.
template <typename T>
T LittleEndian(T x) {
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    auto bytes = std::bit_cast<std::array<unsigned char, sizeof(T)>>(x);
    std::reverse(bytes.begin(), bytes.end());
    return std::bit_cast<T>(bytes);
  }
  return x;
}

template <typename T>
void WriteArray(std::ostream& out, std::span<const T> xs) {
  if constexpr (std::endian::native == std::endian::little || sizeof(T) == 1) {
    out.write(reinterpret_cast<const char*>(xs.data()),
              static_cast<std::streamsize>(xs.size_bytes()));
  } else {
    for (T x : xs) {
      const T y = LittleEndian(x);
      out.write(reinterpret_cast<const char*>(&y), sizeof(T));
    }
  }
}
template <typename T>
void WriteValue(std::ostream& out, T x) {
  WriteArray<T>(out, {&x, 1});
}

template <typename T>
bool ReadArray(std::istream& in, std::span<T> xs) {
  in.read(reinterpret_cast<char*>(xs.data()),
          static_cast<std::streamsize>(xs.size_bytes()));
  if (static_cast<size_t>(in.gcount()) != xs.size_bytes()) return false;
  for (T& x : xs) x = LittleEndian(x);
  return true;
}
template <typename T>
bool ReadValue(std::istream& in, T& x) {
  return ReadArray<T>(in, {&x, 1});
}

Status Truncated(const std::string& what) {
  return Status::InvalidArgument(
      "replay buffer stream is truncated: it ends inside " + what);
}

}  // namespace

Status ReplayBuffer::Save(std::ostream& out) const {
  const size_t n = static_cast<size_t>(size_);
  out.write(kMagic, sizeof(kMagic));
  WriteValue<uint32_t>(out, kVersion);
  WriteValue<uint32_t>(out, config_.prioritized ? 1 : 0);
  for (int64_t x :
       {capacity_, int64_t{obs_dim_}, int64_t{feature_dim_}, size_, next_}) {
    WriteValue<uint64_t>(out, static_cast<uint64_t>(x));
  }
  WriteValue<double>(out, config_.alpha);
  WriteValue<double>(out, config_.eps);
  WriteArray<float>(out, std::span(obs_).first(n * obs_dim_));
  WriteArray<int32_t>(out, std::span(action_).first(n));
  WriteArray<float>(out, std::span(phi_).first(n * feature_dim_));
  WriteArray<float>(out, std::span(next_obs_).first(n * obs_dim_));
  WriteArray<uint8_t>(out, std::span(terminated_).first(n));
  if (config_.prioritized) {
    WriteValue<double>(out, max_priority_);
    WriteArray<double>(out, tree_.Leaves(size_));
  }
  if (!out) {
    return Status::IoError("writing the replay buffer failed (stream error)");
  }
  return Status::Ok();
}

Status ReplayBuffer::Restore(std::istream& in) {
  Clear();
  Status status = RestoreBody(in);
  if (!status.ok()) Clear();
  return status;
}

Status ReplayBuffer::RestoreBody(std::istream& in) {
  // header: format, then the shape and config it was written with
  char magic[8];
  in.read(magic, sizeof(magic));
  if (in.gcount() != sizeof(magic) ||
      std::memcmp(magic, kMagic, sizeof(magic)) != 0) {
    return Status::InvalidArgument(
        "not a replay buffer stream (bad magic); was it written by "
        "ReplayBuffer::Save?");
  }
  uint32_t version = 0, prioritized = 0;
  if (!ReadValue(in, version)) return Truncated("the header");
  if (version != kVersion) {
    return Status::InvalidArgument(
        "replay buffer stream has version " + std::to_string(version) +
        "; this build reads version " + std::to_string(kVersion));
  }
  uint64_t capacity = 0, obs_dim = 0, feature_dim = 0, size = 0, next = 0;
  double alpha = 0.0, eps = 0.0;
  if (!ReadValue(in, prioritized) || !ReadValue(in, capacity) ||
      !ReadValue(in, obs_dim) || !ReadValue(in, feature_dim) ||
      !ReadValue(in, size) || !ReadValue(in, next) || !ReadValue(in, alpha) ||
      !ReadValue(in, eps)) {
    return Truncated("the header");
  }
  const auto mismatch = [](const std::string& what, const std::string& saved,
                           const std::string& here) {
    return Status::InvalidArgument(
        "replay buffer checkpoint was written with " + what + " = " + saved +
        " but this buffer has " + here +
        "; restore it with the config it was saved with");
  };
  if ((prioritized != 0) != config_.prioritized) {
    return mismatch("prioritized", prioritized ? "true" : "false",
                    config_.prioritized ? "true" : "false");
  }
  if (capacity != static_cast<uint64_t>(capacity_)) {
    return mismatch("capacity", std::to_string(capacity),
                    std::to_string(capacity_));
  }
  if (obs_dim != static_cast<uint64_t>(obs_dim_)) {
    return mismatch("obs_dim", std::to_string(obs_dim),
                    std::to_string(obs_dim_));
  }
  if (feature_dim != static_cast<uint64_t>(feature_dim_)) {
    return mismatch("feature_dim", std::to_string(feature_dim),
                    std::to_string(feature_dim_));
  }
  if (config_.prioritized && std::bit_cast<uint64_t>(alpha) !=
                                 std::bit_cast<uint64_t>(config_.alpha)) {
    return mismatch("alpha", FieldNumberText(alpha),
                    FieldNumberText(config_.alpha));
  }
  if (config_.prioritized &&
      std::bit_cast<uint64_t>(eps) != std::bit_cast<uint64_t>(config_.eps)) {
    return mismatch("eps", FieldNumberText(eps), FieldNumberText(config_.eps));
  }
  // a ring fills slots 0.. in order, so until full the next slot is N
  if (size > capacity || next >= capacity ||
      (size < capacity && next != size)) {
    return Status::InvalidArgument(
        "replay buffer stream is inconsistent: size " + std::to_string(size) +
        ", next slot " + std::to_string(next) + ", capacity " +
        std::to_string(capacity));
  }

  // transitions
  const size_t n = static_cast<size_t>(size);
  if (!ReadArray(in, std::span(obs_).first(n * obs_dim_))) {
    return Truncated("the observations");
  }
  if (!ReadArray(in, std::span(action_).first(n))) {
    return Truncated("the actions");
  }
  if (!ReadArray(in, std::span(phi_).first(n * feature_dim_))) {
    return Truncated("the features");
  }
  if (!ReadArray(in, std::span(next_obs_).first(n * obs_dim_))) {
    return Truncated("the next observations");
  }
  if (!ReadArray(in, std::span(terminated_).first(n))) {
    return Truncated("the terminated flags");
  }
  for (size_t i = 0; i < n; ++i) {
    if (action_[i] < 0 || terminated_[i] > 1) {
      return Status::InvalidArgument(
          "replay buffer stream is inconsistent: slot " + std::to_string(i) +
          " has action " + std::to_string(action_[i]) + " and terminated " +
          std::to_string(terminated_[i]));
    }
  }

  // priorities: the leaves, then every ancestor from them
  if (config_.prioritized) {
    double max_priority = 0.0;
    if (!ReadValue(in, max_priority)) return Truncated("the priorities");
    if (!(max_priority > 0.0 && std::isfinite(max_priority))) {
      return Status::InvalidArgument(
          "replay buffer stream is inconsistent: max priority " +
          FieldNumberText(max_priority));
    }
    std::vector<double> leaves(n);
    if (!ReadArray(in, std::span(leaves))) return Truncated("the priorities");
    for (size_t i = 0; i < n; ++i) {
      if (!(leaves[i] > 0.0 && std::isfinite(leaves[i]))) {
        return Status::InvalidArgument(
            "replay buffer stream is inconsistent: slot " + std::to_string(i) +
            " has priority " + FieldNumberText(leaves[i]));
      }
    }
    tree_.Assign(leaves);
    max_priority_ = max_priority;
  }
  size_ = static_cast<int64_t>(size);
  next_ = static_cast<int64_t>(next);
  return Status::Ok();
}

}  // namespace dsf
