// Tabular distributional successor features (Section 4 and Algorithm 1 of
// the paper, docs/design.md §5.2): per (s, a), N quantiles of each of the D
// features' discounted sums, at the fixed fractions τ̂_k = (2k+1)/2N, learned
// by quantile regression on the distributional Bellman target
// φ + γ(1 − term) D(s', a').
#ifndef DSF_AGENTS_TABULAR_DSF_H_
#define DSF_AGENTS_TABULAR_DSF_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/learner.h"
#include "dsf/agents/policy.h"
#include "dsf/agents/table_buffer.h"
#include "dsf/agents/tabular_dsf_config.h"
#include "dsf/agents/tabular_library.h"
#include "dsf/agents/tabular_replay.h"
#include "dsf/core/status.h"
#include "dsf/distributional/fractions.h"
#include "dsf/risk/bin_weight_cache.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

class PolicyReader;  // agents/policy_io.h

// Sorts each of the D columns of a row-major [N*D] block along N in place
// (the monotone rearrangement of SortQuantiles); insertion sort, since
// learned quantiles are nearly sorted. Allocates nothing.
void SortQuantileColumns(std::span<double> q, int n, int d);

// A policy given by a quantile table [S*A*N*D] (state, action, quantile,
// feature) at FixedFractions(N).
class TabularDsfPolicy final : public Policy {
 public:
  // REQUIRES: w.size() == feature_dim; table.size() == S*A*N*D.
  TabularDsfPolicy(int num_states, int num_actions, int feature_dim,
                   int num_quantiles, std::vector<double> w,
                   std::span<const double> table);
  // Every entry equal to init.
  TabularDsfPolicy(int num_states, int num_actions, int feature_dim,
                   int num_quantiles, std::vector<double> w, double init);

  int NumActions() const override { return num_actions_; }
  int NumStates() const override { return num_states_; }
  int FeatureDim() const override { return feature_dim_; }
  int NumQuantiles() const override { return num_quantiles_; }
  std::span<const double> Task() const override { return w_; }

  // Mean of D(s, a) under the bin masses [A*D].
  void Psi(const Observation& s, std::span<double> out) const override;
  // Per-feature sorted quantiles [A*N*D].
  void Quantiles(const Observation& s, std::span<double> out) const override;
  const Fractions& EvalFractions() const override { return fractions_; }

  // Policy file kind 2: a table body (agents/policy_io.h) with N quantiles.
  static constexpr uint32_t kFileKind = 2;
  uint32_t FileKind() const override { return kFileKind; }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);

  int num_states() const { return num_states_; }
  // The raw learned table [S*A*N*D] (quantiles of one (s, a, feature) are
  // not necessarily sorted), and the block of one (s, a) [N*D].
  std::span<const double> quantile_table() const { return table_.span(); }
  // Writable; Quantiles then sorts every block it reads, since the writer
  // may leave blocks unsorted.
  std::span<double> mutable_quantile_table() {
    blocks_sorted_ = false;
    return table_.span();
  }
  // Writable for a writer that leaves every block it touches sorted per
  // feature, as the learner does: Quantiles keeps reading blocks as they
  // are stored when they all were sorted. REQUIRES: that.
  std::span<double> mutable_sorted_quantile_table() { return table_.span(); }
  // Whether every block is sorted per feature (known at construction and
  // after reading a file); Quantiles copies without sorting when it is.
  bool blocks_sorted() const { return blocks_sorted_; }
  // Checks every block again (after ReadPolicyTableRows, say).
  void RecheckSorted();
  std::span<const double> Block(int s, int a) const {
    return table_.span().subspan(
        (static_cast<size_t>(s) * num_actions_ + a) * block_size_,
        block_size_);
  }

 private:
  int num_states_;
  int num_actions_;
  int feature_dim_;
  int num_quantiles_;
  size_t block_size_;          // N*D
  Fractions fractions_;        // FixedFractions(N)
  std::vector<double> w_;      // [D]
  bool blocks_sorted_ = true;  // every block sorted per feature
  TableBuffer table_;          // [S*A*N*D]
};

// The tabular DSF learner. Each Observe takes one gradient step of the
// configured loss (marginal, projected or both; docs/design.md §5.2) with step
// size α_n on the block D(s, a), against the target φ + γ(1−term) D(s', a')
// with masses 1/N, where a' = argmax_b φ[D(s', b)ᵀw] under the risk operator
// (Algorithm 1, line 15). Observe allocates nothing.
class TabularDsfLearner final : public Learner {
 public:
  // REQUIRES: spec.num_states > 0, config.num_quantiles >= 1,
  // config.loss is "marginal", "projected" or "both". risk must outlive
  // the learner.
  TabularDsfLearner(const TabularDsfConfig& config, const EnvSpec& spec,
                    const RiskOperator& risk);

  void UseLibrary(std::span<Policy* const> library) override;
  void BeginTask(std::span<const double> w) override;
  const Policy& Current() const override;
  void Observe(const Transition& t, Rng& rng) override;
  std::unique_ptr<Policy> FinishTask() override;
  std::vector<int> ChangedLibraryMembers() const override;
  // With replay: the buffer (shared by every task); else nothing.
  Status SaveState(std::ostream& out) const override;
  Status RestoreState(std::istream& in) override;

  // The replay buffer, or nullptr without replay.
  const TabularReplay* replay() const { return replay_.get(); }

  // The policy being learned (its quantile table). REQUIRES: inside a task.
  const TabularDsfPolicy& current_policy() const;
  // The same, writable (tests, warm starts). The learner keeps every block
  // sorted per feature (it re-sorts a block after each update); writers
  // must leave blocks sorted too. REQUIRES: inside a task.
  TabularDsfPolicy& mutable_current_policy();

 private:
  TabularDsfConfig config_;
  const RiskOperator& risk_;
  int num_states_;
  int num_actions_;
  int feature_dim_;
  int num_quantiles_;
  double gamma_;
  bool use_marginal_;
  bool use_projected_;
  Fractions fractions_;                       // FixedFractions(N)
  BinWeightCache risk_values_;                // risk_ at fractions_
  std::vector<double> target_mass_;           // [M] 1/N each
  std::vector<double> w_;                     // [D]
  std::unique_ptr<TabularDsfPolicy> current_;
  std::vector<int64_t> counts_;               // [S*A]
  // Scratch of Observe.
  std::vector<double> target_;                // [M*D]
  std::vector<double> grad_;                  // [N*D]
  std::vector<double> grad_projected_;        // [N*D]
  std::vector<double> column_;                // [M] one target feature
  bool gpi_target_;                           // target_action == "gpi"
  std::vector<const Policy*> library_;        // UseLibrary's members
  std::vector<double> member_quantiles_;      // [A*N*D] scratch
  std::vector<double> action_values_;         // [A] scratch
  std::vector<double> library_values_;        // [S*A] per state on first use
  // update_library: the members this learner can update (tabular DSF
  // policies of N quantiles; nullptr for others)
  std::vector<TabularDsfPolicy*> writable_;
  std::unique_ptr<TabularReplay> replay_;     // replay.per_step > 0
  Observation replayed_next_;                 // s' of a replayed transition
  // changed members and the states the warm start reads
  // (agents/tabular_library.h)
  TabularLibraryState library_state_;

  // One quantile-regression step of policy's block (s, a) at step size
  // alpha toward φ + γ(1 − term) D(s', a'), a' the best action at s' for
  // w of policy (with_library: over the library too, the cached DGPI
  // values of task w_). Returns δᵀw before the step, δ the difference of
  // the target's and the prediction's means.
  // One step from stored transition i, whose δᵀw becomes its priority.
  void ReplaySlot(int64_t i);
  // The target samples φ + γ D(s', a') [M*D] into target_ (the point mass
  // at φ when terminated), a' the greedy action of `table` at s' for w or,
  // with_library, the DGPI action over the library and `table`.
  void FillTarget(const double* table, std::span<const double> w,
                  std::span<const double> phi, bool terminated,
                  const Observation& next_obs, bool with_library);
  // δᵀw of target_ against the block pred [N*D]: the difference of means.
  double MeanTd(std::span<const double> pred, std::span<const double> w) const;
  double Step(TabularDsfPolicy& policy, std::span<const double> w, int s,
              int a, std::span<const double> phi, bool terminated,
              const Observation& next_obs, bool with_library, double alpha);
  // warm_start = "gpi": each state's blocks of the new policy from the
  // library member best at s for w_.
  void WarmStartFromLibrary();
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_DSF_H_
