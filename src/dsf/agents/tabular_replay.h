// The replay of the tabular learners (docs/design.md §5.1, "Replay"): the
// SFOLS reference's tabular SF learner replays transitions from a buffer
// after every environment step, sampled in proportion to the magnitude of
// their last scalar TD error max(|δᵀw|, floor).
//
// Transitions (s, a, φ, s', terminated) are stored by state index in flat
// arrays allocated once (a ring of `capacity`); the buffer is the learner's,
// shared by every task like the deep learners' (a transition does not
// depend on w), and saved with the learner's state. Sampling is uniform
// with replacement, or proportional to the stored priorities (a sum tree,
// agents/replay_buffer.h's PriorityTree). Neither Add nor Sample allocates.
#ifndef DSF_AGENTS_TABULAR_REPLAY_H_
#define DSF_AGENTS_TABULAR_REPLAY_H_

#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <vector>

#include "dsf/agents/replay_buffer.h"
#include "dsf/core/fields.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

struct TabularReplayConfig {
  int per_step = 0;          // replayed updates after each step; 0 = none
  int64_t capacity = 1000000;  // transitions kept (a ring)
  bool prioritized = true;   // ∝ max(|δᵀw|, priority_floor), else uniform
  double priority_floor = 0.01;  // smallest priority (SFOLS reference)
  void Fields(FieldVisitor& v);
};

class TabularReplay {
 public:
  // REQUIRES: config.capacity >= 1, feature_dim >= 1.
  TabularReplay(const TabularReplayConfig& config, int feature_dim);

  // Stores a transition (overwriting the oldest when full) with priority
  // max(priority, floor); returns its slot.
  int64_t Add(int state, int action, std::span<const double> phi,
              int next_state, bool terminated, double priority);

  // A slot: uniform, or by priority. REQUIRES: size() > 0.
  int64_t Sample(Rng& rng) const;
  void SetPriority(int64_t slot, double priority);

  int state(int64_t i) const { return state_[i]; }
  int action(int64_t i) const { return action_[i]; }
  int next_state(int64_t i) const { return next_state_[i]; }
  bool terminated(int64_t i) const { return terminated_[i] != 0; }
  std::span<const double> phi(int64_t i) const {
    return std::span<const double>(phi_).subspan(i * feature_dim_,
                                                 feature_dim_);
  }
  int64_t size() const { return size_; }
  // The stored priority of a slot (1 for every slot when uniform).
  double priority(int64_t i) const {
    return config_.prioritized ? tree_.Leaf(i) : 1.0;
  }

  // Bytes of a buffer of this config (the learner footprint).
  static double BytesFor(const TabularReplayConfig& config, int feature_dim);

  // Everything stored, in host byte order; Restore into a buffer of the
  // same config and feature_dim gives the same samples bit for bit.
  Status Save(std::ostream& out) const;
  Status Restore(std::istream& in);

 private:
  double Floored(double priority) const;

  TabularReplayConfig config_;
  int feature_dim_;
  std::vector<int32_t> state_, action_, next_state_;  // [C]
  std::vector<uint8_t> terminated_;                   // [C]
  std::vector<double> phi_;                           // [C*D]
  PriorityTree tree_;                                 // prioritized only
  int64_t size_ = 0;
  int64_t next_ = 0;
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_REPLAY_H_
