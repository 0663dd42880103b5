// The replay of the tabular learners (docs/design.md §5.1, "Replay"): the
// SFOLS reference's tabular SF learner replays transitions from a buffer
// after every environment step, sampled in proportion to the magnitude of
// their last scalar TD error max(|δᵀw|, floor).
//
// Transitions (s, a, φ, s', terminated) are stored by state index in flat
// arrays allocated once (a ring of `capacity`); the buffer is the learner's,
// shared by every task like the deep learners' (a transition does not
// depend on w), and saved with the learner's state. Sampling is uniform
// with replacement, or proportional to the stored priorities (a sum tree of
// fan-out 8, WideSumTree). Neither Add nor Sample allocates.
#ifndef DSF_AGENTS_TABULAR_REPLAY_H_
#define DSF_AGENTS_TABULAR_REPLAY_H_

#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/fields.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

// A sum tree of fan-out 8 over n leaves: level 0 holds the leaves, each
// level above one sum per group of 8 nodes below, up to a top level of 8
// nodes. A search reads one group of 8 adjacent doubles per level (7 levels
// for a million leaves, against 20 for a binary tree), so a tree far larger
// than the caches costs a few cache misses per draw. Every node is the sum
// of its 8 children in index order, whether made by Set or Assign, so the
// same leaves give the same tree bit for bit.
class WideSumTree {
 public:
  // All leaves 0. REQUIRES: num_leaves >= 1.
  explicit WideSumTree(int64_t num_leaves);

  // Leaf i takes `value` and its ancestors are summed again.
  // REQUIRES: 0 <= i < num_leaves; value >= 0 finite.
  void Set(int64_t i, double value);
  // Leaves 0..n-1 take `values`, the rest 0; REQUIRES: n <= num_leaves.
  void Assign(std::span<const double> values);

  double Leaf(int64_t i) const { return levels_[0][i]; }
  std::span<const double> Leaves(int64_t n) const {
    return std::span<const double>(levels_[0]).first(n);
  }
  double Sum() const { return sum_; }
  // The leaf i whose prefix interval [Σ_{j<i} p_j, Σ_{j<=i} p_j) holds u,
  // always a leaf with mass (rounding at the top end falls on the last
  // one). REQUIRES: Sum() > 0; 0 <= u.
  int64_t FindPrefixSum(double u) const;

 private:
  void SumUp(int64_t i);  // the ancestors of leaf i, then sum_

  int64_t num_leaves_;
  std::vector<std::vector<double>> levels_;  // each a multiple of 8 long
  double sum_ = 0.0;                         // Σ of the top level
};

struct TabularReplayConfig {
  int per_step = 0;          // replayed updates after each step; 0 = none
  int64_t capacity = 1000000;  // transitions kept (a ring)
  bool prioritized = true;   // ∝ max(|δᵀw|, priority_floor), else uniform
  double priority_floor = 0.01;  // smallest priority (SFOLS reference)
  // At the start of every task each stored transition's priority is
  // recomputed for the new task's w (the priorities a task leaves are its
  // own |δᵀw|); prioritized only.
  bool reprioritize = false;
  // Passes over the whole buffer at the start of every task, newest
  // transition first, each replayed once per pass (0 = none).
  int sweeps = 0;
  void Fields(FieldVisitor& v);
  // An error naming the key when reprioritize is set without prioritized;
  // `section` is the config section (learner.tabular_sf.replay).
  Status Validate(const std::string& section) const;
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
  // Every stored slot i takes max(|priority_of(i)|, floor), as SetPriority
  // would, and the tree is summed once. REQUIRES: prioritized.
  template <class PriorityOf>
  void Reprioritize(PriorityOf&& priority_of) {
    floored_.resize(static_cast<size_t>(size_));
    for (int64_t i = 0; i < size_; ++i) floored_[i] = Floored(priority_of(i));
    AssignFloored();
  }

  int state(int64_t i) const { return state_[i]; }
  int action(int64_t i) const { return action_[i]; }
  int next_state(int64_t i) const { return next_state_[i]; }
  bool terminated(int64_t i) const { return terminated_[i] != 0; }
  std::span<const double> phi(int64_t i) const {
    return std::span<const double>(phi_).subspan(i * feature_dim_,
                                                 feature_dim_);
  }
  int64_t size() const { return size_; }
  // The slot of the k-th newest transition (0: the last added).
  // REQUIRES: 0 <= k < size().
  int64_t Newest(int64_t k) const {
    return (next_ - 1 - k + 2 * config_.capacity) % config_.capacity;
  }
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
  void AssignFloored();  // floored_ into the tree

  TabularReplayConfig config_;
  int feature_dim_;
  std::vector<int32_t> state_, action_, next_state_;  // [C]
  std::vector<uint8_t> terminated_;                   // [C]
  std::vector<double> phi_;                           // [C*D]
  WideSumTree tree_;                                  // prioritized only
  std::vector<double> floored_;  // AssignPriorities' scratch [size]
  int64_t size_ = 0;
  int64_t next_ = 0;
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_REPLAY_H_
