#include "dsf/algorithms/gpi.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/algorithms/batched_gpi.h"
#include "dsf/core/check.h"
#include "dsf/nn/native/dsf_stack.h"
#include "dsf/nn/native/mlp.h"

namespace dsf {

// GPI values of a library of native SF policies at one observation (see
// GpiEvaluator). REQUIRES: a stacked policy that is destroyed is not
// replaced by one whose parameters sit at the same address while this
// lives (libraries only grow; evaluators live per task).
class NativeSfStack {
 public:
  // Whether every member is a NativeSfPolicy of one shape and action
  // count; if so the stack holds the owning members' parameters, in
  // order (copied only when that sequence changed), and slot_ says where
  // each member's values come from.
  bool Sync(std::span<const Policy* const> library) {
    const auto* first = dynamic_cast<const NativeSfPolicy*>(library[0]);
    if (first == nullptr) return false;
    slot_.resize(library.size());  // allocates only when the library grows
    size_t owned = 0;
    bool same = true;
    for (size_t i = 0; i < library.size(); ++i) {
      const auto* p = dynamic_cast<const NativeSfPolicy*>(library[i]);
      if (p == nullptr || !(p->shape() == first->shape()) ||
          p->NumActions() != first->NumActions()) {
        return false;
      }
      if (!p->owns_params()) {
        slot_[i] = -1;
        continue;
      }
      same = same && owned < keys_.size() && keys_[owned] == p->params().data();
      slot_[i] = static_cast<int>(owned++);
    }
    if (!same || owned != keys_.size() || !(stack_.shape() == first->shape())) {
      Restack(library);
    }
    return true;
  }

  // values [P·A] (policy, action) = ψ_i(s, a)ᵀw, in double from float ψ as
  // GpiEvaluator::ActionValues computes them. REQUIRES: Sync(library).
  void Values(std::span<const Policy* const> library, const Observation& s,
              std::span<const double> w, std::span<double> values) {
    const int d = static_cast<int>(w.size());
    const int out = stack_.shape().out;  // A·D
    const int num_actions = out / d;
    DSF_CHECK_EQ(s.x.size(), static_cast<size_t>(stack_.shape().in));
    if (stack_.size() > 0) stack_.ForwardOne(s.x.data(), psi_);
    for (size_t i = 0; i < library.size(); ++i) {
      const int slot = slot_[i];
      if (slot < 0) {
        library[i]->Psi(s, own_psi_);
      } else {
        const float* psi = psi_.data() + int64_t{slot} * out;
        for (int k = 0; k < out; ++k) own_psi_[k] = psi[k];
      }
      for (int a = 0; a < num_actions; ++a) {
        const double* psi = own_psi_.data() + int64_t{a} * d;
        double v = 0.0;
        for (int k = 0; k < d; ++k) v += psi[k] * w[k];
        values[i * num_actions + a] = v;
      }
    }
  }

  int64_t restacks() const { return restacks_; }

 private:
  void Restack(std::span<const Policy* const> library) {
    keys_.clear();
    std::vector<std::span<const float>> owned;
    const native::MlpShape shape =
        dynamic_cast<const NativeSfPolicy&>(*library[0]).shape();
    for (const Policy* member : library) {
      const auto& p = dynamic_cast<const NativeSfPolicy&>(*member);
      if (!p.owns_params()) continue;
      keys_.push_back(p.params().data());
      owned.push_back(p.params());
    }
    stack_.Assign(shape, owned);  // none owning: an empty stack of the shape
    psi_.resize(owned.size() * static_cast<size_t>(shape.out));
    own_psi_.resize(shape.out);
    ++restacks_;
  }

  std::vector<const float*> keys_;  // the stacked members' parameters
  std::vector<int> slot_;  // [P] each member's stack slot, -1: own forward
  native::StackedMlp stack_;
  std::vector<float> psi_;       // [stacked, A·D]
  std::vector<double> own_psi_;  // [A·D]
  int64_t restacks_ = 0;
};

// DGPI values of a library of native DSF policies (NativeDsfPolicy) at one
// observation (see GpiEvaluator): the members that own their parameters
// and are evaluated at their K midpoints in one stack
// (nn/native/dsf_stack.h: one torso product, the midpoints' τ-embeddings
// computed at restack), restacked only when that sequence of members
// changes; any other member (a view of parameters that change, fractions
// that vary) by its own forward. The same REQUIRES as NativeSfStack.
class NativeDsfStack {
 public:
  // Whether every member is a NativeDsfPolicy of one shape and K; if so
  // the stack holds the stackable members' parameters, in order, and
  // slot_ says where each member's values come from.
  bool Sync(std::span<const Policy* const> library) {
    const auto* first = dynamic_cast<const NativeDsfPolicy*>(library[0]);
    if (first == nullptr) return false;
    slot_.resize(library.size());  // allocates only when the library grows
    size_t owned = 0;
    bool same = true;
    for (size_t i = 0; i < library.size(); ++i) {
      const auto* p = dynamic_cast<const NativeDsfPolicy*>(library[i]);
      if (p == nullptr || !(p->shape() == first->shape()) ||
          p->NumQuantiles() != first->NumQuantiles()) {
        return false;
      }
      if (!Stackable(*p)) {
        slot_[i] = -1;
        continue;
      }
      same = same && owned < keys_.size() && keys_[owned] == p->params().data();
      slot_[i] = static_cast<int>(owned++);
    }
    if (!same || owned != keys_.size() || !(stack_.shape() == first->shape()) ||
        stack_.fractions() != first->NumQuantiles()) {
      Restack(library);
    }
    return true;
  }

  // The member that gives the stacked slots' fractions, or nullptr when
  // none is stacked. REQUIRES: Sync(library).
  const Policy* FirstStacked(std::span<const Policy* const> library) const {
    for (size_t i = 0; i < library.size(); ++i) {
      if (slot_[i] >= 0) return library[i];
    }
    return nullptr;
  }

  // Member i's stack slot, -1: it is evaluated by its own forward.
  int slot(size_t i) const { return slot_[i]; }

  // values [P·A] (policy, action) of the stacked members, φ[D_i(s, a)ᵀw]
  // as GpiEvaluator::ActionValues computes it: with equal bin weights of a
  // linear operator (neutral at the midpoints) the mean over K of the
  // quantiles commutes with the affine head, so the head runs once on the
  // mean of h (as DsfRiskValues); otherwise every action's quantiles,
  // each feature sorted along τ, scalarized and evaluated in double
  // (DgpiValues). The other members' rows are left alone. REQUIRES:
  // Sync(library); weights at the stacked members' fractions.
  void Values(std::span<const Policy* const> library, const Observation& s,
              std::span<const double> w, const BinWeightCache& weights,
              std::span<double> values) {
    const int num = stack_.size();
    if (num == 0) return;
    const native::DsfShape& shape = stack_.shape();
    const int a = shape.actions, d = shape.features;
    const int k = stack_.fractions(), ad = shape.out();
    DSF_CHECK_EQ(s.x.size(), static_cast<size_t>(shape.obs));
    DSF_CHECK_EQ(weights.size(), k);
    const std::span<const double> c = weights.weights();
    bool uniform = weights.op().IsLinear();
    double mass = 0.0;  // Σ_k c_k
    for (int q = 0; q < k; ++q) {
      uniform = uniform && std::abs(c[q] - c[0]) <= 1e-12;
      mass += c[q];
    }
    stack_.Torso(s.x.data(), 1);
    for (int p = 0; p < num; ++p) {
      const float* f = stack_.Features(p, 1);  // [K, H]
      if (!uniform) {
        // every action's quantiles q [P, K, A·D]
        native::DsfHeadAll(shape, stack_.params(p), f, k,
                           quantiles_.data() + int64_t{p} * k * ad);
        continue;
      }
      // the head at mean_k h [A·D]
      stack_.MeanHead(p, f, mean_q_.data());
      // Σ_k c_k Σ_i w_i D_k,i = (Σ_k c_k) Σ_i w_i mean_k D_k,i
      for (int act = 0; act < a; ++act) {
        double v = 0.0;
        for (int i = 0; i < d; ++i) v += mean_q_[act * d + i] * w[i];
        stacked_[p * a + act] = mass * v;
      }
    }
    if (!uniform) {
      DgpiValues(quantiles_.data(), num, 1, k, a, d, w, weights, scratch_,
                 stacked_);
    }
    for (size_t i = 0; i < library.size(); ++i) {
      if (slot_[i] < 0) continue;
      std::copy_n(stacked_.data() + int64_t{slot_[i]} * a, a,
                  values.data() + i * a);
    }
  }

  int64_t restacks() const { return restacks_; }

 private:
  // Owns its (frozen) parameters and is evaluated at its K midpoints.
  static bool Stackable(const NativeDsfPolicy& p) {
    return p.owns_params() && !p.FractionsVary();
  }

  void Restack(std::span<const Policy* const> library) {
    keys_.clear();
    std::vector<std::span<const float>> owned;
    const auto& first = dynamic_cast<const NativeDsfPolicy&>(*library[0]);
    const native::DsfShape shape = first.shape();
    const int k = first.NumQuantiles();
    // the K midpoints in float, as NativeDsfPolicy's forward takes them
    const Fractions midpoints = FixedFractions(k);
    std::vector<float> tau(midpoints.tau_hat.begin(), midpoints.tau_hat.end());
    for (const Policy* member : library) {
      const auto& p = dynamic_cast<const NativeDsfPolicy&>(*member);
      if (!Stackable(p)) continue;
      keys_.push_back(p.params().data());
      owned.push_back(p.params());
    }
    stack_.Assign(shape, owned, tau, /*max_states=*/1);
    const size_t num = owned.size();
    stacked_.resize(num * shape.actions);
    quantiles_.resize(num * k * shape.out());
    mean_q_.resize(shape.out());
    ++restacks_;
  }

  std::vector<const float*> keys_;  // the stacked members' parameters
  std::vector<int> slot_;  // [P] each member's stack slot, -1: own forward
  native::DsfStack stack_;
  std::vector<double> stacked_;   // [stacked, A]
  std::vector<float> quantiles_;  // [stacked, K, A·D]
  std::vector<float> mean_q_;     // [A·D]
  std::vector<double> scratch_;   // DgpiValues'
  int64_t restacks_ = 0;
};

void Library::Add(std::unique_ptr<Policy> policy) {
  DSF_CHECK(policy != nullptr);
  policies_.push_back(std::move(policy));
}

std::vector<const Policy*> Library::Members() const {
  std::vector<const Policy*> out;
  out.reserve(policies_.size());
  for (const auto& p : policies_) out.push_back(p.get());
  return out;
}

std::vector<Policy*> Library::MutableMembers() {
  std::vector<Policy*> out;
  out.reserve(policies_.size());
  for (const std::unique_ptr<Policy>& p : policies_) out.push_back(p.get());
  return out;
}

GpiChoice GpiArgmax(std::span<const double> values, int num_policies,
                    int num_actions) {
  DSF_CHECK_GT(num_policies, 0);
  DSF_CHECK_GT(num_actions, 0);
  DSF_CHECK_EQ(values.size(), static_cast<size_t>(num_policies) * num_actions);
  // Scan actions outermost with a strict >: the first maximum found has the
  // lowest action, then the lowest policy.
  GpiChoice best;
  best.value = -INFINITY;
  bool found = false;
  for (int a = 0; a < num_actions; ++a) {
    for (int i = 0; i < num_policies; ++i) {
      const double v = values[static_cast<size_t>(i) * num_actions + a];
      if (!found || v > best.value) {
        if (std::isnan(v)) continue;
        best = {a, i, v};
        found = true;
      }
    }
  }
  return best;
}

GpiEvaluator::GpiEvaluator(int num_actions, int feature_dim)
    : num_actions_(num_actions), feature_dim_(feature_dim) {}
GpiEvaluator::~GpiEvaluator() = default;
GpiEvaluator::GpiEvaluator(GpiEvaluator&&) noexcept = default;
GpiEvaluator& GpiEvaluator::operator=(GpiEvaluator&&) noexcept = default;

void GpiEvaluator::ActionValues(const Policy& policy, const Observation& s,
                                std::span<const double> w,
                                const RiskOperator& risk,
                                std::span<double> out) {
  const int num_actions = num_actions_;
  const int d = feature_dim_;
  DSF_CHECK_EQ(policy.NumActions(), num_actions);
  DSF_CHECK_EQ(policy.FeatureDim(), d);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(num_actions));
  const int n = policy.NumQuantiles();

  // SF policy: ψ(s, a)ᵀw (Eq. 2).
  if (n == 0) {
    psi_.resize(static_cast<size_t>(num_actions) * d);  // [A*D]
    policy.Psi(s, psi_);
    for (int a = 0; a < num_actions; ++a) {
      const double* psi = psi_.data() + static_cast<size_t>(a) * d;
      double v = 0.0;
      for (int i = 0; i < d; ++i) v += psi[i] * w[i];
      out[a] = v;
    }
    return;
  }

  // Distributional policy: φ[D(s, a)ᵀw] on sorted quantiles (Definition 2).
  const size_t block = static_cast<size_t>(n) * d;
  quantiles_.resize(num_actions * block);  // [A*N*D]
  // fractions that depend on the state or are drawn for this call: the
  // operator at them, uncached
  if (policy.FractionsVary()) {
    policy.QuantilesAt(s, quantiles_, &fractions_);
    for (int a = 0; a < num_actions; ++a) {
      const std::span<const double> q(quantiles_.data() + a * block, block);
      out[a] = RiskValue(risk, q, w, fractions_.tau, fractions_.tau_hat);
    }
    return;
  }
  policy.Quantiles(s, quantiles_);
  const Fractions& fractions = policy.EvalFractions();
  const BinWeightCache& weights = WeightsFor(risk, fractions);
  for (int a = 0; a < num_actions; ++a) {
    const std::span<const double> q(quantiles_.data() + a * block, block);
    out[a] = weights.RiskValue(q, w);
  }
}

const BinWeightCache& GpiEvaluator::WeightsFor(const RiskOperator& risk,
                                               const Fractions& fractions) {
  // compared by value: a policy's fractions may live at a reused address
  for (const BinWeightCache& c : weights_) {
    if (&c.op() == &risk && std::ranges::equal(c.tau(), fractions.tau) &&
        std::ranges::equal(c.tau_hat(), fractions.tau_hat)) {
      return c;
    }
  }
  weights_.emplace_back(risk, fractions.tau, fractions.tau_hat);
  return weights_.back();
}

int64_t GpiEvaluator::batched_refreshes() const {
  return batched_ == nullptr ? 0 : batched_->refreshes();
}

int64_t GpiEvaluator::native_restacks() const {
  return (native_ == nullptr ? 0 : native_->restacks()) +
         (native_dsf_ == nullptr ? 0 : native_dsf_->restacks());
}

void GpiEvaluator::LibraryValues(std::span<const Policy* const> library,
                                 const Observation& s,
                                 std::span<const double> w,
                                 const RiskOperator& risk,
                                 std::span<double> values) {
  DSF_CHECK(!library.empty());
  DSF_CHECK_EQ(values.size(), library.size() * num_actions_);
  // native SF policies: one stacked native forward
  if (library[0]->Kind() == PolicyKind::kOther &&
      dynamic_cast<const NativeSfPolicy*>(library[0]) != nullptr) {
    DSF_CHECK_EQ(library[0]->NumActions(), num_actions_);
    DSF_CHECK_EQ(library[0]->FeatureDim(), feature_dim_);
    if (native_ == nullptr) native_ = std::make_unique<NativeSfStack>();
    if (native_->Sync(library)) {
      native_->Values(library, s, w, values);
      return;
    }
  }
  // native DSF policies: one stack for those at their midpoints
  if (library[0]->Kind() == PolicyKind::kOther &&
      dynamic_cast<const NativeDsfPolicy*>(library[0]) != nullptr) {
    DSF_CHECK_EQ(library[0]->NumActions(), num_actions_);
    DSF_CHECK_EQ(library[0]->FeatureDim(), feature_dim_);
    if (native_dsf_ == nullptr) {
      native_dsf_ = std::make_unique<NativeDsfStack>();
    }
    if (native_dsf_->Sync(library)) {
      if (const Policy* first = native_dsf_->FirstStacked(library)) {
        native_dsf_->Values(library, s, w,
                            WeightsFor(risk, first->EvalFractions()), values);
      }
      for (size_t i = 0; i < library.size(); ++i) {
        if (native_dsf_->slot(i) >= 0) continue;
        ActionValues(*library[i], s, w, risk,
                     values.subspan(i * num_actions_, num_actions_));
      }
      return;
    }
  }
  // network policies of one kind: one batched forward
  if (library[0]->Kind() != PolicyKind::kOther) {
    DSF_CHECK_EQ(library[0]->NumActions(), num_actions_);
    DSF_CHECK_EQ(library[0]->FeatureDim(), feature_dim_);
    if (batched_ == nullptr) batched_ = std::make_unique<BatchedGpiEvaluator>();
    if (batched_->Sync(library)) {
      batched_->ActionValues(library, s, w, risk, values);
      return;
    }
  }
  for (size_t i = 0; i < library.size(); ++i) {
    ActionValues(*library[i], s, w, risk,
                 values.subspan(i * num_actions_, num_actions_));
  }
}

GpiChoice GpiEvaluator::Choose(std::span<const Policy* const> library,
                               const Policy& extra, const Observation& s,
                               std::span<const double> w,
                               const RiskOperator& risk) {
  // values [(P+1)*A]: the library's rows, then extra's
  const size_t p = library.size();
  values_.resize((p + 1) * num_actions_);
  const std::span<double> values(values_);
  if (p > 0) LibraryValues(library, s, w, risk, values.first(p * num_actions_));
  ActionValues(extra, s, w, risk, values.subspan(p * num_actions_));
  return GpiArgmax(values, static_cast<int>(p) + 1, num_actions_);
}

GpiChoice GpiEvaluator::Choose(std::span<const Policy* const> policies,
                               const Observation& s, std::span<const double> w,
                               const RiskOperator& risk) {
  DSF_CHECK_MSG(!policies.empty(), "GPI over an empty library");
  const int num_policies = static_cast<int>(policies.size());
  values_.resize(static_cast<size_t>(num_policies) * num_actions_);  // [P*A]
  LibraryValues(policies, s, w, risk, values_);
  return GpiArgmax(values_, num_policies, num_actions_);
}

}  // namespace dsf
