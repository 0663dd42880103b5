#include "dsf/agents/tabular_sf.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <utility>

#include "dsf/agents/policy_io.h"
#include "dsf/core/check.h"

namespace dsf {

TabularSfPolicy::TabularSfPolicy(int num_states, int num_actions,
                                 int feature_dim, std::vector<double> w,
                                 std::span<const double> psi)
    : num_states_(num_states),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      row_size_(static_cast<size_t>(num_actions) * feature_dim),
      w_(std::move(w)),
      psi_(psi) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  DSF_CHECK_EQ(w_.size(), static_cast<size_t>(feature_dim_));
  DSF_CHECK_EQ(psi_.size(), static_cast<size_t>(num_states_) * row_size_);
}

TabularSfPolicy::TabularSfPolicy(int num_states, int num_actions,
                                 int feature_dim, std::vector<double> w,
                                 double init)
    : num_states_(num_states),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      row_size_(static_cast<size_t>(num_actions) * feature_dim),
      w_(std::move(w)),
      psi_(static_cast<size_t>(num_states) * row_size_, init) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  DSF_CHECK_EQ(w_.size(), static_cast<size_t>(feature_dim_));
}

void TabularSfPolicy::Psi(const Observation& s, std::span<double> out) const {
  DSF_CHECK_MSG(s.state >= 0 && s.state < num_states_,
                "tabular state " << s.state << " outside [0, " << num_states_
                                 << ")");
  DSF_CHECK_EQ(out.size(), row_size_);
  const double* row = psi_.data() + static_cast<size_t>(s.state) * row_size_;
  for (size_t k = 0; k < row_size_; ++k) out[k] = row[k];
}

void TabularSfPolicy::Quantiles(const Observation& s,
                                std::span<double> out) const {
  DSF_CHECK_MSG(false, "an SF policy has no quantiles (NumQuantiles() == 0)");
}

const Fractions& TabularSfPolicy::EvalFractions() const {
  DSF_CHECK_MSG(false, "an SF policy has no fractions (NumQuantiles() == 0)");
  std::abort();
}

Status TabularSfPolicy::WriteFileBody(PolicyWriter& out) const {
  return WritePolicyTable(out,
                          {.s = static_cast<uint64_t>(num_states_),
                           .a = static_cast<uint64_t>(num_actions_),
                           .d = static_cast<uint64_t>(feature_dim_),
                           .n = 0},
                          w_, psi_table());
}

StatusOr<std::unique_ptr<Policy>> TabularSfPolicy::ReadFileBody(
    PolicyReader& in) {
  DSF_ASSIGN_OR_RETURN(PolicyTableHead head,
                       ReadPolicyTableHead(in, /*quantiles=*/false));
  auto policy = std::make_unique<TabularSfPolicy>(
      static_cast<int>(head.shape.s), static_cast<int>(head.shape.a),
      static_cast<int>(head.shape.d), std::move(head.w), head.fill);
  DSF_RETURN_IF_ERROR(
      ReadPolicyTableRows(in, head.shape, policy->mutable_psi_table()));
  return std::unique_ptr<Policy>(std::move(policy));
}

double StepSize(double lr, double lr_power, int64_t n) {
  if (lr_power == 0.0) return lr;
  return lr * std::pow(1.0 + static_cast<double>(n), -lr_power);
}

TabularSfLearner::TabularSfLearner(const TabularSfConfig& config,
                                   const EnvSpec& spec)
    : config_(config),
      num_states_(spec.num_states),
      num_actions_(spec.num_actions),
      feature_dim_(spec.feature_dim),
      gamma_(spec.gamma),
      gpi_target_(config.target_action == "gpi"),
      member_psi_(static_cast<size_t>(spec.num_actions) * spec.feature_dim),
      action_q_(spec.num_actions),
      library_state_(spec.num_states) {
  DSF_CHECK_GT(num_states_, 0);
  DSF_CHECK_GT(num_actions_, 0);
  DSF_CHECK_GT(feature_dim_, 0);
  if (config.replay.per_step > 0) {
    replay_ = std::make_unique<TabularReplay>(config.replay, feature_dim_);
  }
}

void TabularSfLearner::UseLibrary(std::span<Policy* const> library) {
  library_.assign(library.begin(), library.end());
  writable_.clear();
  for (Policy* member : library) {
    auto* table = dynamic_cast<TabularSfPolicy*>(member);
    const bool fits = table != nullptr &&
                      table->num_states() == num_states_ &&
                      table->NumActions() == num_actions_ &&
                      table->FeatureDim() == feature_dim_;
    writable_.push_back(fits ? table : nullptr);
  }
  // a member this learner did not hand over: where it differs from init
  const uint64_t init = std::bit_cast<uint64_t>(config_.init);
  library_state_.Use(library, [&](const Policy& member, int state) {
    Observation s;
    s.state = state;
    member.Psi(s, member_psi_);
    return std::any_of(member_psi_.begin(), member_psi_.end(), [&](double x) {
      return std::bit_cast<uint64_t>(x) != init;
    });
  });
}

std::vector<int> TabularSfLearner::ChangedLibraryMembers() const {
  return library_state_.Changed();
}

std::span<double> TabularSfLearner::ActionValues(
    const double* rows, std::span<const double> w) {
  const int d = feature_dim_;
  for (int b = 0; b < num_actions_; ++b) {
    double q = 0.0;
    for (int i = 0; i < d; ++i) q += rows[b * d + i] * w[i];
    action_q_[b] = q;
  }
  return action_q_;
}

int TabularSfLearner::Argmax(std::span<const double> q) {
  int best = 0;
  for (int b = 1; b < static_cast<int>(q.size()); ++b) {
    if (q[b] > q[best]) best = b;
  }
  return best;
}

void TabularSfLearner::UpdateMember(int i, const Transition& t) {
  TabularSfPolicy* member = writable_[i];
  if (member == nullptr) return;
  const int d = feature_dim_;
  const std::span<const double> wi = member->Task();
  double* psi = member->mutable_psi_table().data();
  double* row =
      psi + (static_cast<size_t>(t.obs.state) * num_actions_ + t.action) * d;
  const double alpha = config_.lr;  // update_library needs lr_power = 0
  library_state_.Visit(t.obs.state);
  if (t.terminated) {
    for (int k = 0; k < d; ++k) row[k] += alpha * (t.phi[k] - row[k]);
  } else {
    // a'_i = argmax_b ψ_i(s', b)ᵀw_i, lowest index among ties
    const double* next =
        psi + static_cast<size_t>(t.next_obs.state) * num_actions_ * d;
    const int best = Argmax(ActionValues(next, wi));
    for (int k = 0; k < d; ++k) {
      row[k] += alpha * (t.phi[k] + gamma_ * next[best * d + k] - row[k]);
    }
  }
  library_state_.MarkChanged(i);
  // the library's cached GPI values of s no longer hold
  if (!library_q_.empty()) {
    library_q_[static_cast<size_t>(t.obs.state) * num_actions_] =
        std::numeric_limits<double>::quiet_NaN();
  }
}

void TabularSfLearner::BeginTask(std::span<const double> w) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(feature_dim_));
  w_.assign(w.begin(), w.end());
  const size_t pairs = static_cast<size_t>(num_states_) * num_actions_;
  current_ = std::make_unique<TabularSfPolicy>(
      num_states_, num_actions_, feature_dim_, w_, config_.init);
  counts_.assign(pairs, 0);
  if (config_.warm_start == "gpi") WarmStartFromLibrary();
  if (gpi_target_ && !library_.empty()) {
    library_q_.assign(pairs, std::numeric_limits<double>::quiet_NaN());
  }
  if (replay_ == nullptr) return;
  // a sweep gives every stored transition a new priority itself
  if (config_.replay.reprioritize && config_.replay.sweeps == 0) {
    replay_->Reprioritize([this](int64_t i) { return ReplayedTd(i); });
  }
  for (int pass = 0; pass < config_.replay.sweeps; ++pass) {
    for (int64_t k = 0; k < replay_->size(); ++k) ReplaySlot(replay_->Newest(k));
  }
}

void TabularSfLearner::ReplaySlot(int64_t i) {
  replayed_next_.state = replay_->next_state(i);
  const double delta =
      Update(replay_->state(i), replay_->action(i), replay_->phi(i),
             replay_->next_state(i), replay_->terminated(i), replayed_next_);
  replay_->SetPriority(i, delta);
}

double TabularSfLearner::ReplayedTd(int64_t i) {
  const int d = feature_dim_;
  const std::span<const double> phi = replay_->phi(i);
  const size_t sa =
      static_cast<size_t>(replay_->state(i)) * num_actions_ + replay_->action(i);
  const double* row = current_->psi_table().data() + sa * d;
  const double* best = nullptr;
  if (!replay_->terminated(i)) {
    replayed_next_.state = replay_->next_state(i);
    best = TargetRow(replayed_next_.state, replayed_next_);
  }
  double td = 0.0;
  for (int k = 0; k < d; ++k) {
    const double target = best == nullptr ? phi[k] : phi[k] + gamma_ * best[k];
    td += (target - row[k]) * w_[k];
  }
  return td;
}

void TabularSfLearner::WarmStartFromLibrary() {
  const size_t row = static_cast<size_t>(num_actions_) * feature_dim_;
  double* psi = current_->mutable_psi_table().data();
  Observation s;
  for (s.state = 0; s.state < num_states_; ++s.state) {
    // every member holds init at a state no policy's row was written at,
    // as the new policy does
    if (!library_state_.visited(s.state)) continue;
    // the member attaining max_i max_b ψ_i(s, b)ᵀw (the lowest i of ties)
    const Policy* best = nullptr;
    double best_q = -INFINITY;
    for (const Policy* member : library_) {
      member->Psi(s, member_psi_);
      const std::span<const double> q = ActionValues(member_psi_.data(), w_);
      const double top = q[Argmax(q)];
      if (best == nullptr || top > best_q) {
        best = member;
        best_q = top;
      }
    }
    if (best == nullptr) return;  // an empty library: init everywhere
    best->Psi(s, member_psi_);
    std::copy(member_psi_.begin(), member_psi_.end(),
              psi + static_cast<size_t>(s.state) * row);
  }
}

const Policy& TabularSfLearner::Current() const { return current_policy(); }

const TabularSfPolicy& TabularSfLearner::current_policy() const {
  DSF_CHECK_MSG(current_ != nullptr, "no task in progress: call BeginTask");
  return *current_;
}

TabularSfPolicy& TabularSfLearner::mutable_current_policy() {
  DSF_CHECK_MSG(current_ != nullptr, "no task in progress: call BeginTask");
  return *current_;
}

void TabularSfLearner::Observe(const Transition& t, Rng& rng) {
  DSF_CHECK_MSG(current_ != nullptr, "Observe outside a task");
  const int s = t.obs.state;
  DSF_CHECK_MSG(s >= 0 && s < num_states_, "state " << s << " out of range");
  DSF_CHECK_MSG(t.action >= 0 && t.action < num_actions_,
                "action " << t.action << " out of range");
  const int s2 = t.next_obs.state;
  DSF_CHECK_MSG(t.terminated || (s2 >= 0 && s2 < num_states_),
                "next state " << s2 << " out of range");
  const double td = Update(s, t.action, t.phi, s2, t.terminated, t.next_obs);
  if (config_.update_library && t.gpi_policy >= 0 &&
      t.gpi_policy < static_cast<int>(writable_.size())) {
    UpdateMember(t.gpi_policy, t);
  }
  if (replay_ == nullptr) return;

  // store the step with its |δᵀw|, then replay (SFOLS reference)
  replay_->Add(s, t.action, t.phi, t.terminated ? s : s2, t.terminated, td);
  for (int k = 0; k < config_.replay.per_step; ++k) {
    ReplaySlot(replay_->Sample(rng));
  }
}

const double* TabularSfLearner::TargetRow(int s2,
                                         const Observation& next_obs) {
  const int d = feature_dim_;
  const double* w = w_.data();
  double* psi = current_->mutable_psi_table().data();
  // a' = argmax_b q(b), lowest index among ties, with q(b) = ψ(s', b)ᵀw;
  // with the GPI target q(b) = max over the library and this policy of
  // ψ_i(s', b)ᵀw, the action GpiArgmax picks
  const double* next = psi + static_cast<size_t>(s2) * num_actions_ * d;
  double* q = ActionValues(next, w_).data();  // [A]
  if (gpi_target_ && !library_.empty()) {
    // max_i ψ_i(s', b)ᵀw of the library: frozen during the task, so each
    // state's row is computed once (NaN: not yet) and read from then on
    double* lib = library_q_.data() + static_cast<size_t>(s2) * num_actions_;
    if (std::isnan(lib[0])) {
      for (int b = 0; b < num_actions_; ++b) lib[b] = -INFINITY;
      for (const Policy* member : library_) {
        member->Psi(next_obs, member_psi_);
        for (int b = 0; b < num_actions_; ++b) {
          double v = 0.0;
          for (int i = 0; i < d; ++i) v += member_psi_[b * d + i] * w[i];
          lib[b] = std::max(lib[b], v);
        }
      }
    }
    for (int b = 0; b < num_actions_; ++b) q[b] = std::max(q[b], lib[b]);
  }
  return next + static_cast<size_t>(Argmax(action_q_)) * d;
}

double TabularSfLearner::Update(int s, int a, std::span<const double> phi,
                                int s2, bool terminated,
                                const Observation& next_obs) {
  const int d = feature_dim_;
  double* psi = current_->mutable_psi_table().data();
  const size_t sa = static_cast<size_t>(s) * num_actions_ + a;
  double* row = psi + sa * d;  // [D] ψ(s, a)
  const double alpha = StepSize(config_.lr, config_.lr_power, counts_[sa]++);
  library_state_.Visit(s);
  const double* w = w_.data();
  double td = 0.0;  // δᵀw

  // Terminal: the target is φ alone (no bootstrap).
  if (terminated) {
    for (int i = 0; i < d; ++i) {
      const double delta = phi[i] - row[i];
      td += delta * w[i];
      row[i] += alpha * delta;
    }
    return td;
  }

  const double* best = TargetRow(s2, next_obs);

  // ψ(s,a) += α [φ + γ ψ(s', a') − ψ(s,a)], read before write (s' may be s).
  for (int i = 0; i < d; ++i) {
    const double delta = phi[i] + gamma_ * best[i] - row[i];
    td += delta * w[i];
    row[i] += alpha * delta;
  }
  return td;
}

std::unique_ptr<Policy> TabularSfLearner::FinishTask() {
  DSF_CHECK_MSG(current_ != nullptr, "FinishTask without BeginTask");
  library_state_.HandedOver(current_.get());
  return std::move(current_);
}

// Checkpoints are taken between tasks (docs/design.md §9), when the buffer
// is the learner's whole state: the policies hold the tables.
Status TabularSfLearner::SaveState(std::ostream& out) const {
  if (replay_ == nullptr) return Status::Ok();
  return replay_->Save(out);
}

Status TabularSfLearner::RestoreState(std::istream& in) {
  if (replay_ == nullptr) return Status::Ok();
  return replay_->Restore(in);
}

}  // namespace dsf
