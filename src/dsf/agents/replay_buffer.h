// The replay buffer of the deep learners (docs/design.md §5.2, "Replay").
//
// One buffer is shared by every policy of a library, as in the SFOLS
// reference: a transition (s, a, φ, s', terminated) does not depend on the
// task w, so each new policy learns from everything seen before it.
//
// Storage is flat and allocated once, at construction: obs [C*O], action
// [C], φ [C*D], next_obs [C*O], terminated [C] (C capacity, O observation
// size, D features). When full, Add overwrites the oldest slot (a ring).
// Sampling is uniform with replacement by default, or proportional
// prioritized replay (Schaul et al. 2016, Section 3.3 and 3.4) with a sum
// tree for sampling and a min tree for the importance weight normalization.
// Neither Add nor Sample allocates (Sample only on its first call with a
// new, larger batch size).
#ifndef DSF_AGENTS_REPLAY_BUFFER_H_
#define DSF_AGENTS_REPLAY_BUFFER_H_

#include <cstdint>
#include <istream>
#include <ostream>
#include <span>
#include <vector>

#include "dsf/core/fields.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

// Memory: C·(2·O + D)·4 + 5 bytes of transitions, plus 32·L bytes of trees
// when prioritized (L = C rounded up to a power of two). At the default C
// and Reacher's O = 6, D = 4 that is 64 MB + 32 MB; lower `capacity` for
// large one-hot observations.
struct ReplayConfig {
  int64_t capacity = 1000000;  // C transitions (SFOLS reference: 1e6)
  bool prioritized = false;    // proportional prioritized replay, else uniform
  double alpha = 0.6;          // priority exponent α (Schaul et al.: 0.6)
  double beta = 0.4;           // importance weight exponent β (Schaul: 0.4)
  double eps = 1e-6;           // ε added to every priority, so P(i) > 0
  void Fields(FieldVisitor& v);
};

// Sum and min over L leaves (L a power of two), each kept in a binary tree
// of 2L nodes: node 1 is the root, node k has children 2k and 2k + 1, leaf i
// is node L + i. Every Set recomputes the path to the root from the
// children, so the sums never drift and a tree rebuilt from its leaves is
// bit-identical to one updated incrementally.
class PriorityTree {
 public:
  // All leaves empty: value 0 in the sum, +inf in the min.
  // REQUIRES: num_leaves >= 1.
  explicit PriorityTree(int64_t num_leaves);

  // Leaf i takes `value`. REQUIRES: 0 <= i < num_leaves(); value > 0 finite.
  void Set(int64_t i, double value);
  // Every leaf empty again.
  void Clear();
  // Leaves 0..n-1 take `values` (n = values.size()), the rest are empty, and
  // every ancestor is rebuilt: the same nodes as n calls to Set.
  // REQUIRES: n <= num_leaves(); each value > 0 finite.
  void Assign(std::span<const double> values);

  double Leaf(int64_t i) const { return sum_[leaves_ + i]; }
  // Leaves 0..n-1. REQUIRES: n <= num_leaves().
  std::span<const double> Leaves(int64_t n) const {
    return std::span<const double>(sum_).subspan(leaves_, n);
  }
  // Σ of all leaves (0 when all are empty).
  double Sum() const { return sum_[1]; }
  // The smallest non-empty leaf (+inf when all are empty).
  double Min() const { return min_[1]; }
  // The leaf i whose prefix interval [Σ_{j<i} p_j, Σ_{j<=i} p_j) holds u,
  // always a non-empty leaf (rounding at the top end falls on the last one).
  // REQUIRES: Sum() > 0; 0 <= u.
  int64_t FindPrefixSum(double u) const;

  int64_t num_leaves() const { return num_leaves_; }

 private:
  int64_t num_leaves_;       // as asked
  int64_t leaves_;           // L: num_leaves rounded up to a power of two
  std::vector<double> sum_;  // [2L]
  std::vector<double> min_;  // [2L]
};

class ReplayBuffer {
 public:
  // One sampled minibatch, owned by the caller and reused across calls.
  // The layout is ready for torch::from_blob: actions and indices are int64
  // (gather's index type) and terminated is a float 0/1 mask.
  struct Batch {
    int size = 0;                   // B
    std::vector<float> obs;         // [B*O]
    std::vector<int64_t> action;    // [B]
    std::vector<float> phi;         // [B*D]
    std::vector<float> next_obs;    // [B*O]
    std::vector<float> terminated;  // [B] 1: no bootstrap from next_obs
    std::vector<int64_t> indices;   // [B] slots, for UpdatePriorities
    std::vector<float> weights;     // [B] importance weights; 1 if uniform
  };

  // Allocates all storage. REQUIRES: ValidateFields(config) is OK;
  // obs_dim >= 1; feature_dim >= 1.
  ReplayBuffer(const ReplayConfig& config, int obs_dim, int feature_dim);

  // The bytes the constructor allocates for this config and shape (the
  // transitions and, prioritized, the priority tree), computed without
  // allocating, so that a run can refuse a buffer above its memory limit.
  static double BytesFor(const ReplayConfig& config, int obs_dim,
                         int feature_dim);
  ReplayBuffer(const ReplayBuffer&) = delete;
  ReplayBuffer& operator=(const ReplayBuffer&) = delete;
  ReplayBuffer(ReplayBuffer&&) = default;
  ReplayBuffer& operator=(ReplayBuffer&&) = default;

  // Stores a transition in slot next_slot(), overwriting the oldest one when
  // full; prioritized, it gets the largest priority seen so far (Schaul et
  // al., Algorithm 1 line 6). φ is stored as float. Allocates nothing.
  // REQUIRES: obs.size() == next_obs.size() == obs_dim; phi.size() ==
  // feature_dim; action >= 0.
  void Add(std::span<const float> obs, int action, std::span<const double> phi,
           std::span<const float> next_obs, bool terminated);

  // Fills `out` with `batch` transitions drawn with replacement. Uniform:
  // slots i.i.d. uniform, weights 1. Prioritized: P(i) = p_i^α / Σ_k p_k^α,
  // stratified (one draw in each of B equal segments of the total, as
  // Schaul et al., Appendix B.2.1), weights (N·P(i))^−β / max_j (N·P(j))^−β
  // with N = size(). Allocates only when out holds fewer than `batch`
  // entries. REQUIRES: size() > 0; batch >= 1.
  void Sample(int batch, Rng& rng, Batch* out) const;

  // Sets the priority of each slot to (priorities[k] + ε)^α, typically from
  // the absolute TD errors of the batch just sampled. A slot listed twice
  // takes its last value. REQUIRES: prioritized(); equal sizes; each index
  // in [0, size()); each priority >= 0 and finite.
  void UpdatePriorities(std::span<const int64_t> indices,
                        std::span<const float> priorities);

  // Drops every transition (and priority); storage is kept.
  void Clear();

  // Writes the contents (binary, versioned, little-endian, bit-exact): the
  // stored transitions, the ring position and, prioritized, the priorities.
  // Errors: a stream failure.
  Status Save(std::ostream& out) const;
  // Replaces the contents with what Save wrote, so that the same calls then
  // give the same results as on the saved buffer. The stream must come from
  // a buffer of the same capacity, obs_dim, feature_dim, prioritized, α and
  // ε (β may differ). Errors: wrong format or version, a mismatched shape
  // or config, truncated or inconsistent data; the buffer is then empty.
  Status Restore(std::istream& in);

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int obs_dim() const { return obs_dim_; }
  int feature_dim() const { return feature_dim_; }
  bool prioritized() const { return config_.prioritized; }
  // The slot the next Add writes.
  int64_t next_slot() const { return next_; }

  // One stored transition, by slot. REQUIRES: 0 <= i < size().
  std::span<const float> obs(int64_t i) const;  // [O]
  int action(int64_t i) const;
  std::span<const float> phi(int64_t i) const;       // [D]
  std::span<const float> next_obs(int64_t i) const;  // [O]
  bool terminated(int64_t i) const;
  // The stored p_i^α of slot i, and Σ_i p_i^α. REQUIRES: prioritized().
  double priority(int64_t i) const;
  double total_priority() const;

 private:
  Status RestoreBody(std::istream& in);

  ReplayConfig config_;
  int64_t capacity_;
  int obs_dim_;
  int feature_dim_;
  int64_t size_ = 0;
  int64_t next_ = 0;
  std::vector<float> obs_;           // [C*O]
  std::vector<int32_t> action_;      // [C]
  std::vector<float> phi_;           // [C*D]
  std::vector<float> next_obs_;      // [C*O]
  std::vector<uint8_t> terminated_;  // [C]
  // Prioritized only: leaves hold p_i^α; max_priority_ is the largest
  // p_i + ε given so far (1 before any update), before the exponent.
  PriorityTree tree_;
  double max_priority_ = 1.0;
};

}  // namespace dsf

#endif  // DSF_AGENTS_REPLAY_BUFFER_H_
