// Tabular successor features (Barreto et al. 2017; docs/design.md §5.1): a ψ
// table per (s, a) learned by the SF form of Q-learning.
//
// TabularSfPolicy is also the policy type of the exact learner and of any
// test that wraps an oracle's ψ table, so GPI sees every tabular SF policy
// through one class.
#ifndef DSF_AGENTS_TABULAR_SF_H_
#define DSF_AGENTS_TABULAR_SF_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/learner.h"
#include "dsf/agents/policy.h"
#include "dsf/agents/table_buffer.h"
#include "dsf/agents/tabular_library.h"
#include "dsf/agents/tabular_replay.h"
#include "dsf/agents/tabular_sf_config.h"
#include "dsf/core/status.h"

namespace dsf {

class PolicyReader;  // agents/policy_io.h

// A policy given by a ψ table [S*A*D] (state, action, feature) over the
// tabular states of an environment. Observations are looked up by
// Observation::state.
class TabularSfPolicy final : public Policy {
 public:
  // REQUIRES: w.size() == feature_dim; psi.size() == S*A*D.
  TabularSfPolicy(int num_states, int num_actions, int feature_dim,
                  std::vector<double> w, std::span<const double> psi);
  // Every entry equal to init.
  TabularSfPolicy(int num_states, int num_actions, int feature_dim,
                  std::vector<double> w, double init);

  int NumActions() const override { return num_actions_; }
  int NumStates() const override { return num_states_; }
  int FeatureDim() const override { return feature_dim_; }
  int NumQuantiles() const override { return 0; }
  std::span<const double> Task() const override { return w_; }

  // Copies ψ(s.state, ·) [A*D]. REQUIRES: 0 <= s.state < S.
  void Psi(const Observation& s, std::span<double> out) const override;
  // An SF policy has no quantiles: aborts.
  void Quantiles(const Observation& s, std::span<double> out) const override;
  const Fractions& EvalFractions() const override;

  // Policy file kind 1: a table body (agents/policy_io.h) with N = 0.
  static constexpr uint32_t kFileKind = 1;
  uint32_t FileKind() const override { return kFileKind; }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);

  int num_states() const { return num_states_; }
  // The whole table [S*A*D], and the rows ψ(s, ·) [A*D] of one state.
  std::span<const double> psi_table() const { return psi_.span(); }
  std::span<double> mutable_psi_table() { return psi_.span(); }
  std::span<const double> StateRow(int s) const {
    return psi_.span().subspan(
        static_cast<size_t>(s) * row_size_, row_size_);
  }

 private:
  int num_states_;
  int num_actions_;
  int feature_dim_;
  size_t row_size_;          // A*D
  std::vector<double> w_;    // [D]
  TableBuffer psi_;          // [S*A*D]
};

// α_n = lr · (1 + n)^(−lr_power) for the n-th earlier update of one entry.
double StepSize(double lr, double lr_power, int64_t n);

// The tabular SF learner: ψ(s,a) ← ψ(s,a) + α_n [φ + γ(1−term) ψ(s', a') −
// ψ(s,a)] with a' = argmax_b ψ(s', b)ᵀw (lowest index among ties), or with
// target_action = "gpi" the GPI action at s' over the library and this
// policy (GpiArgmax's ties), and γ the environment's discount. With
// replay.per_step = k each step is stored and followed by k updates from
// stored transitions (agents/tabular_replay.h). Observe allocates nothing.
class TabularSfLearner final : public Learner {
 public:
  // REQUIRES: spec.num_states > 0 (a tabular environment).
  TabularSfLearner(const TabularSfConfig& config, const EnvSpec& spec);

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

  // The policy being learned (its ψ table). REQUIRES: inside a task.
  const TabularSfPolicy& current_policy() const;
  // The same, writable (tests, warm starts). REQUIRES: inside a task.
  TabularSfPolicy& mutable_current_policy();
  // Updates so far of each (s, a) in this task [S*A].
  std::span<const int64_t> update_counts() const { return counts_; }

 private:
  TabularSfConfig config_;
  int num_states_;
  int num_actions_;
  int feature_dim_;
  double gamma_;
  std::vector<double> w_;                    // [D] task of the current policy
  std::unique_ptr<TabularSfPolicy> current_;
  std::vector<int64_t> counts_;              // [S*A]
  bool gpi_target_;                          // target_action == "gpi"
  std::vector<const Policy*> library_;       // UseLibrary's members
  // update_library: the members this learner can update (tabular SF
  // policies; nullptr for others)
  std::vector<TabularSfPolicy*> writable_;
  std::vector<double> member_psi_;           // [A*D] scratch
  std::vector<double> action_q_;             // [A] scratch
  // [S*A] the library's GPI value max_i ψ_i(s, b)ᵀw, per state on first
  // use (NaN before): the library and w do not change within a task
  std::vector<double> library_q_;
  // changed members and the states the warm start reads
  // (agents/tabular_library.h)
  TabularLibraryState library_state_;
  std::unique_ptr<TabularReplay> replay_;    // replay.per_step > 0
  Observation replayed_next_;                // s' of a replayed transition

  // ψ(s, b)ᵀw for every action b of the rows ψ(s, ·) [A*D], into
  // action_q_; and the first index of a maximum.
  std::span<double> ActionValues(const double* rows, std::span<const double> w);
  static int Argmax(std::span<const double> q);

  // warm_start = "gpi": each state's rows of the new policy from the
  // library member best at s for w_.
  void WarmStartFromLibrary();

  // update_library: member i's own update from the transition.
  void UpdateMember(int i, const Transition& t);

  // ψ(s', a') of the current policy at the target action a' (the greedy
  // or, with target_action = "gpi", the GPI action over the library and
  // this policy); next_obs is s' as the library's policies read it.
  const double* TargetRow(int s2, const Observation& next_obs);

  // One update from stored transition i, whose δᵀw becomes its priority.
  void ReplaySlot(int64_t i);

  // δᵀw of stored transition i under the current policy and target,
  // without an update (replay.reprioritize).
  double ReplayedTd(int64_t i);

  // One TD update of ψ(s, a) from (s, a, φ, s', terminated); next_obs is
  // s' as the library's policies read it. Returns δᵀw before the update.
  double Update(int s, int a, std::span<const double> phi, int s2,
                bool terminated, const Observation& next_obs);
};

}  // namespace dsf

#endif  // DSF_AGENTS_TABULAR_SF_H_
