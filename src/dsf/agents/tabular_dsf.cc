#include "dsf/agents/tabular_dsf.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <utility>

#include "dsf/agents/policy_io.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/core/check.h"
#include "dsf/distributional/quantile_loss.h"

namespace dsf {

void SortQuantileColumns(std::span<double> q, int n, int d) {
  DSF_CHECK_EQ(q.size(), static_cast<size_t>(n) * d);
  double* base = q.data();
  for (int i = 0; i < d; ++i) {
    // Insertion sort of column i: entries base[k*d + i], k = 0..N-1.
    for (int k = 1; k < n; ++k) {
      const double x = base[k * d + i];
      int j = k - 1;
      while (j >= 0 && base[j * d + i] > x) {
        base[(j + 1) * d + i] = base[j * d + i];
        --j;
      }
      base[(j + 1) * d + i] = x;
    }
  }
}

TabularDsfPolicy::TabularDsfPolicy(int num_states, int num_actions,
                                   int feature_dim, int num_quantiles,
                                   std::vector<double> w,
                                   std::span<const double> table)
    : num_states_(num_states),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      num_quantiles_(num_quantiles),
      block_size_(static_cast<size_t>(num_quantiles) * feature_dim),
      fractions_(FixedFractions(num_quantiles)),
      w_(std::move(w)),
      table_(table) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  DSF_CHECK_GT(num_quantiles_, 0);
  DSF_CHECK_EQ(w_.size(), static_cast<size_t>(feature_dim_));
  DSF_CHECK_EQ(table_.size(),
               static_cast<size_t>(num_states_) * num_actions_ * block_size_);
  RecheckSorted();
}

void TabularDsfPolicy::RecheckSorted() {
  const std::span<const double> t = table_.span();
  const int n = num_quantiles_, d = feature_dim_;
  blocks_sorted_ = true;
  for (size_t b = 0; b < t.size() && blocks_sorted_; b += block_size_) {
    for (int k = 1; k < n && blocks_sorted_; ++k) {
      for (int i = 0; i < d; ++i) {
        if (t[b + k * d + i] < t[b + (k - 1) * d + i]) {
          blocks_sorted_ = false;
          break;
        }
      }
    }
  }
}

TabularDsfPolicy::TabularDsfPolicy(int num_states, int num_actions,
                                   int feature_dim, int num_quantiles,
                                   std::vector<double> w, double init)
    : num_states_(num_states),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      num_quantiles_(num_quantiles),
      block_size_(static_cast<size_t>(num_quantiles) * feature_dim),
      fractions_(FixedFractions(num_quantiles)),
      w_(std::move(w)),
      table_(static_cast<size_t>(num_states) * num_actions * block_size_,
             init) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  DSF_CHECK_GT(num_quantiles_, 0);
  DSF_CHECK_EQ(w_.size(), static_cast<size_t>(feature_dim_));
}

void TabularDsfPolicy::Psi(const Observation& s, std::span<double> out) const {
  DSF_CHECK_MSG(s.state >= 0 && s.state < num_states_,
                "tabular state " << s.state << " outside [0, " << num_states_
                                 << ")");
  const int d = feature_dim_;
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(num_actions_) * d);
  // ψ(s, a)_i = Σ_k (τ_{k+1} − τ_k) D_{τ̂_k}(s, a)_i.
  for (int a = 0; a < num_actions_; ++a) {
    const double* block = Block(s.state, a).data();  // [N*D]
    double* psi = out.data() + static_cast<size_t>(a) * d;
    for (int i = 0; i < d; ++i) psi[i] = 0.0;
    for (int k = 0; k < num_quantiles_; ++k) {
      const double mass = fractions_.Mass(k);
      for (int i = 0; i < d; ++i) psi[i] += mass * block[k * d + i];
    }
  }
}

void TabularDsfPolicy::Quantiles(const Observation& s,
                                 std::span<double> out) const {
  DSF_CHECK_MSG(s.state >= 0 && s.state < num_states_,
                "tabular state " << s.state << " outside [0, " << num_states_
                                 << ")");
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(num_actions_) * block_size_);
  const double* src = Block(s.state, 0).data();  // [A*N*D]
  for (size_t k = 0; k < out.size(); ++k) out[k] = src[k];
  if (blocks_sorted_) return;
  for (int a = 0; a < num_actions_; ++a) {
    SortQuantileColumns(out.subspan(a * block_size_, block_size_),
                        num_quantiles_, feature_dim_);
  }
}

Status TabularDsfPolicy::WriteFileBody(PolicyWriter& out) const {
  return WritePolicyTable(out,
                          {.s = static_cast<uint64_t>(num_states_),
                           .a = static_cast<uint64_t>(num_actions_),
                           .d = static_cast<uint64_t>(feature_dim_),
                           .n = static_cast<uint64_t>(num_quantiles_)},
                          w_, quantile_table());
}

StatusOr<std::unique_ptr<Policy>> TabularDsfPolicy::ReadFileBody(
    PolicyReader& in) {
  DSF_ASSIGN_OR_RETURN(PolicyTableHead head,
                       ReadPolicyTableHead(in, /*quantiles=*/true));
  auto policy = std::make_unique<TabularDsfPolicy>(
      static_cast<int>(head.shape.s), static_cast<int>(head.shape.a),
      static_cast<int>(head.shape.d), static_cast<int>(head.shape.n),
      std::move(head.w), head.fill);
  DSF_RETURN_IF_ERROR(
      ReadPolicyTableRows(in, head.shape, policy->mutable_quantile_table()));
  policy->RecheckSorted();
  return std::unique_ptr<Policy>(std::move(policy));
}

TabularDsfLearner::TabularDsfLearner(const TabularDsfConfig& config,
                                     const EnvSpec& spec,
                                     const RiskOperator& risk)
    : config_(config),
      risk_(risk),
      num_states_(spec.num_states),
      num_actions_(spec.num_actions),
      feature_dim_(spec.feature_dim),
      num_quantiles_(config.num_quantiles),
      gamma_(spec.gamma),
      use_marginal_(config.loss == "marginal" || config.loss == "both"),
      use_projected_(config.loss == "projected" || config.loss == "both"),
      fractions_(FixedFractions(config.num_quantiles)),
      risk_values_(risk, fractions_.tau, fractions_.tau_hat),
      gpi_target_(config.target_action == "gpi"),
      library_state_(spec.num_states) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  DSF_CHECK_GT(num_quantiles_, 0);
  DSF_CHECK_MSG(use_marginal_ || use_projected_,
                "unknown loss \"" << config.loss << "\"");
  const size_t block = static_cast<size_t>(num_quantiles_) * feature_dim_;
  target_mass_.assign(num_quantiles_, 1.0 / num_quantiles_);
  target_.resize(block);
  grad_.resize(block);
  grad_projected_.resize(block);
  column_.resize(num_quantiles_);
  member_quantiles_.resize(static_cast<size_t>(num_actions_) * block);
  action_values_.resize(num_actions_);
  if (config.replay.per_step > 0) {
    replay_ = std::make_unique<TabularReplay>(config.replay, feature_dim_);
  }
}

void TabularDsfLearner::BeginTask(std::span<const double> w) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(feature_dim_));
  w_.assign(w.begin(), w.end());
  const size_t pairs = static_cast<size_t>(num_states_) * num_actions_;
  current_ = std::make_unique<TabularDsfPolicy>(
      num_states_, num_actions_, feature_dim_, num_quantiles_, w_,
      config_.init);
  counts_.assign(pairs, 0);
  if (config_.warm_start == "gpi") WarmStartFromLibrary();
  if (gpi_target_ && !library_.empty()) {
    library_values_.assign(static_cast<size_t>(num_states_) * num_actions_,
                           std::numeric_limits<double>::quiet_NaN());
  }
  if (replay_ == nullptr) return;
  // a sweep gives every stored transition a new priority itself
  if (config_.replay.reprioritize && config_.replay.sweeps == 0) {
    // the mean TD error of each stored transition under this task's first
    // policy and target (as tabular_sf)
    const double* table = current_->mutable_sorted_quantile_table().data();
    const size_t block_size = static_cast<size_t>(num_quantiles_) * feature_dim_;
    replay_->Reprioritize([&](int64_t i) {
      const size_t sa = static_cast<size_t>(replay_->state(i)) * num_actions_ +
                        replay_->action(i);
      replayed_next_.state = replay_->next_state(i);
      FillTarget(table, w_, replay_->phi(i), replay_->terminated(i),
                 replayed_next_, gpi_target_);
      return MeanTd(std::span<const double>(table + sa * block_size,
                                            block_size),
                    w_);
    });
  }
  // replay.sweeps: every stored transition, newest first (as tabular_sf)
  for (int pass = 0; pass < config_.replay.sweeps; ++pass) {
    for (int64_t k = 0; k < replay_->size(); ++k) ReplaySlot(replay_->Newest(k));
  }
}

void TabularDsfLearner::ReplaySlot(int64_t i) {
  replayed_next_.state = replay_->next_state(i);
  const int rs = replay_->state(i), ra = replay_->action(i);
  const size_t rsa = static_cast<size_t>(rs) * num_actions_ + ra;
  const double delta =
      Step(*current_, w_, rs, ra, replay_->phi(i), replay_->terminated(i),
           replayed_next_, gpi_target_,
           StepSize(config_.lr, config_.lr_power, counts_[rsa]++));
  replay_->SetPriority(i, delta);
}

void TabularDsfLearner::WarmStartFromLibrary() {
  const size_t row = static_cast<size_t>(num_actions_) * num_quantiles_ *
                     feature_dim_;  // [A*N*D]
  const size_t block = static_cast<size_t>(num_quantiles_) * feature_dim_;
  double* table = current_->mutable_sorted_quantile_table().data();
  Observation s;
  for (s.state = 0; s.state < num_states_; ++s.state) {
    // every member holds init at a state no block was stepped at
    if (!library_state_.visited(s.state)) continue;
    // the member attaining max_i max_b φ[D_i(s, b)ᵀw] (the lowest i of
    // ties); its sorted quantiles are copied
    const Policy* best = nullptr;
    double best_value = -INFINITY;
    for (const Policy* member : library_) {
      member->Quantiles(s, member_quantiles_);
      for (int b = 0; b < num_actions_; ++b) {
        const double v = risk_values_.RiskValue(
            std::span<const double>(member_quantiles_.data() + b * block,
                                    block),
            w_);
        if (best == nullptr || v > best_value) {
          best = member;
          best_value = v;
        }
      }
    }
    if (best == nullptr) return;  // an empty library: init everywhere
    best->Quantiles(s, member_quantiles_);
    std::copy(member_quantiles_.begin(), member_quantiles_.end(),
              table + static_cast<size_t>(s.state) * row);
  }
}

const Policy& TabularDsfLearner::Current() const { return current_policy(); }

const TabularDsfPolicy& TabularDsfLearner::current_policy() const {
  DSF_CHECK_MSG(current_ != nullptr, "no task in progress: call BeginTask");
  return *current_;
}

TabularDsfPolicy& TabularDsfLearner::mutable_current_policy() {
  DSF_CHECK_MSG(current_ != nullptr, "no task in progress: call BeginTask");
  return *current_;
}

void TabularDsfLearner::Observe(const Transition& t, Rng& rng) {
  DSF_CHECK_MSG(current_ != nullptr, "Observe outside a task");
  const int s = t.obs.state;
  DSF_CHECK_MSG(s >= 0 && s < num_states_, "state " << s << " out of range");
  DSF_CHECK_MSG(t.action >= 0 && t.action < num_actions_,
                "action " << t.action << " out of range");
  const int s2 = t.next_obs.state;
  DSF_CHECK_MSG(t.terminated || (s2 >= 0 && s2 < num_states_),
                "next state " << s2 << " out of range");
  const size_t sa = static_cast<size_t>(s) * num_actions_ + t.action;
  const double td =
      Step(*current_, w_, s, t.action, t.phi, t.terminated, t.next_obs,
           gpi_target_,
           StepSize(config_.lr, config_.lr_power, counts_[sa]++));
  if (config_.update_library && t.gpi_policy >= 0 &&
      t.gpi_policy < static_cast<int>(writable_.size()) &&
      writable_[t.gpi_policy] != nullptr) {
    // member i's own update under its task (a'_i = its own best action),
    // at the constant step size lr
    TabularDsfPolicy& member = *writable_[t.gpi_policy];
    Step(member, member.Task(), s, t.action, t.phi, t.terminated,
         t.next_obs, /*with_library=*/false, config_.lr);
    library_state_.MarkChanged(t.gpi_policy);
    // the library's cached DGPI values of s no longer hold
    if (!library_values_.empty()) {
      library_values_[static_cast<size_t>(s) * num_actions_] =
          std::numeric_limits<double>::quiet_NaN();
    }
  }
  if (replay_ == nullptr) return;

  // store the step with its |δᵀw|, then replay (as tabular_sf)
  replay_->Add(s, t.action, t.phi, t.terminated ? s : s2, t.terminated, td);
  for (int k = 0; k < config_.replay.per_step; ++k) {
    ReplaySlot(replay_->Sample(rng));
  }
}

void TabularDsfLearner::FillTarget(const double* table,
                                   std::span<const double> w,
                                   std::span<const double> phi,
                                   bool terminated,
                                   const Observation& next_obs,
                                   bool with_library) {
  const int n = num_quantiles_;
  const int d = feature_dim_;
  const size_t block_size = static_cast<size_t>(n) * d;
  if (terminated) {
    // Terminal: the target distribution is the point mass at φ.
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < d; ++i) target_[j * d + i] = phi[i];  // [M*D]
    }
  } else {
    // a' = argmax_b φ[D(s', b)ᵀw] (Algorithm 1, l. 15), lowest index among
    // ties; blocks are kept sorted, so each is a valid quantile function as
    // stored. With the GPI target each action's value is the largest over
    // the library (its members' quantiles at these fractions) and this
    // policy: the action DGPI picks.
    const int s2 = next_obs.state;
    const double* next =
        table + static_cast<size_t>(s2) * num_actions_ * block_size;
    double* values = action_values_.data();
    for (int b = 0; b < num_actions_; ++b) {
      values[b] = risk_values_.RiskValue(
          std::span<const double>(next + b * block_size, block_size), w);
    }
    if (with_library && !library_.empty()) {
      // the library's DGPI values at s': frozen during the task (but for
      // update_library's own updates, which reset a state's row), so each
      // state's row is computed once (NaN: not yet)
      double* lib =
          library_values_.data() + static_cast<size_t>(s2) * num_actions_;
      if (std::isnan(lib[0])) {
        for (int b = 0; b < num_actions_; ++b) lib[b] = -INFINITY;
        for (const Policy* member : library_) {
          member->Quantiles(next_obs, member_quantiles_);
          for (int b = 0; b < num_actions_; ++b) {
            lib[b] = std::max(
                lib[b], risk_values_.RiskValue(
                            std::span<const double>(
                                member_quantiles_.data() + b * block_size,
                                block_size),
                            w));
          }
        }
      }
      for (int b = 0; b < num_actions_; ++b) {
        values[b] = std::max(values[b], lib[b]);
      }
    }
    int best_action = 0;
    for (int b = 1; b < num_actions_; ++b) {
      if (values[b] > values[best_action]) best_action = b;
    }
    const double* chosen = next + best_action * block_size;
    for (size_t k = 0; k < block_size; ++k) target_[k] = chosen[k];
    // Target samples φ + γ D_{τ̂_j}(s', a') [M*D].
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < d; ++i) {
        target_[j * d + i] = phi[i] + gamma_ * target_[j * d + i];
      }
    }
  }
}

double TabularDsfLearner::MeanTd(std::span<const double> pred,
                                 std::span<const double> w) const {
  const int n = num_quantiles_;
  const int d = feature_dim_;
  // δᵀw: the target's mean (masses 1/M) minus the prediction's (1/N).
  double td = 0.0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < d; ++i) {
      td += (target_[j * d + i] - pred[j * d + i]) * w[i];
    }
  }
  return td / n;
}

double TabularDsfLearner::Step(TabularDsfPolicy& policy,
                               std::span<const double> w, int s, int a,
                               std::span<const double> phi, bool terminated,
                               const Observation& next_obs, bool with_library,
                               double alpha) {
  const int n = num_quantiles_;
  const int d = feature_dim_;
  const size_t block_size = static_cast<size_t>(n) * d;
  double* table = policy.mutable_sorted_quantile_table().data();
  const size_t sa = static_cast<size_t>(s) * num_actions_ + a;
  const std::span<double> pred(table + sa * block_size, block_size);  // [N*D]
  library_state_.Visit(s);

  FillTarget(table, w, phi, terminated, next_obs, with_library);
  const double td = MeanTd(pred, w);

  // ∂J/∂D(s, a) of the configured loss [N*D] (docs/design.md §5.2).
  if (use_marginal_ && config_.kappa == 0.0) {
    // pinball loss: the targets are sorted per feature, so binary search
    // gives the same gradient in O(N log M) instead of O(N·M)
    MarginalPinballGradientSortedTargets(pred, fractions_.tau_hat, target_, d,
                                         column_, grad_);
  } else if (use_marginal_) {
    MarginalQuantileLoss(pred, fractions_.tau_hat, target_, target_mass_, d,
                         config_.kappa, grad_);
  } else {
    for (double& g : grad_) g = 0.0;
  }
  if (use_projected_) {
    ProjectedQuantileLoss(pred, fractions_.tau_hat, target_, target_mass_, w,
                          config_.kappa, grad_projected_);
    for (size_t k = 0; k < block_size; ++k) grad_[k] += grad_projected_[k];
  }

  // One gradient step, then the monotone rearrangement (docs/design.md §6).
  for (size_t k = 0; k < block_size; ++k) pred[k] -= alpha * grad_[k];
  SortQuantileColumns(pred, n, d);
  return td;
}

void TabularDsfLearner::UseLibrary(std::span<Policy* const> library) {
  const bool reads_members = gpi_target_ || config_.warm_start == "gpi";
  for (const Policy* member : library) {
    // the members' quantiles are valued at this learner's fractions
    DSF_CHECK_MSG(!reads_members ||
                      (member->NumQuantiles() == num_quantiles_ &&
                       !member->FractionsDependOnState()),
                  "the GPI target and the warm start need library members "
                  "with "
                      << num_quantiles_ << " fixed quantiles, got "
                      << member->NumQuantiles());
  }
  library_.assign(library.begin(), library.end());
  writable_.clear();
  for (Policy* member : library) {
    auto* table = dynamic_cast<TabularDsfPolicy*>(member);
    const bool fits = table != nullptr &&
                      table->num_states() == num_states_ &&
                      table->NumActions() == num_actions_ &&
                      table->FeatureDim() == feature_dim_ &&
                      table->NumQuantiles() == num_quantiles_;
    writable_.push_back(fits ? table : nullptr);
  }
  // a member this learner did not hand over: where it differs from init
  // (every state, for a member that is not a table of N quantiles)
  const uint64_t init = std::bit_cast<uint64_t>(config_.init);
  library_state_.Use(library, [&](const Policy& member, int state) {
    if (member.NumQuantiles() != num_quantiles_) return true;
    Observation s;
    s.state = state;
    member.Quantiles(s, member_quantiles_);
    return std::any_of(member_quantiles_.begin(), member_quantiles_.end(),
                       [&](double x) {
                         return std::bit_cast<uint64_t>(x) != init;
                       });
  });
}

std::vector<int> TabularDsfLearner::ChangedLibraryMembers() const {
  return library_state_.Changed();
}

std::unique_ptr<Policy> TabularDsfLearner::FinishTask() {
  DSF_CHECK_MSG(current_ != nullptr, "FinishTask without BeginTask");
  library_state_.HandedOver(current_.get());
  return std::move(current_);
}

// Checkpoints are taken between tasks (docs/design.md §9), when the buffer
// is the learner's whole state: the policies hold the tables.
Status TabularDsfLearner::SaveState(std::ostream& out) const {
  if (replay_ == nullptr) return Status::Ok();
  return replay_->Save(out);
}

Status TabularDsfLearner::RestoreState(std::istream& in) {
  if (replay_ == nullptr) return Status::Ok();
  return replay_->Restore(in);
}

}  // namespace dsf
