#include "dsf/algorithms/batched_gpi.h"

#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <utility>

#include "dsf/agents/deep_policy.h"
#include "dsf/core/check.h"

namespace dsf {
namespace {

const SfNetPolicy& AsSf(const Policy& p) {
  return static_cast<const SfNetPolicy&>(p);
}
const DsfNetPolicy& AsDsf(const Policy& p) {
  return static_cast<const DsfNetPolicy&>(p);
}

}  // namespace

namespace {

// The (p, b, a) block of float quantiles q [P, B, K, A, D] into col [K, D]
// in double, each feature sorted along K (monotone rearrangement,
// docs/design.md §6); the K values of a trained network are nearly sorted,
// where insertion sort is O(K).
void SortedBlock(const float* q, int batch, int k, int num_actions, int d,
                 int p, int b, int a, double* col) {
  const size_t ad = static_cast<size_t>(num_actions) * d;
  const float* block =
      q + (static_cast<size_t>(p) * batch + b) * k * ad;  // [K, A, D]
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < d; ++i) col[j * d + i] = block[j * ad + a * d + i];
  }
  for (int i = 0; i < d; ++i) {
    for (int j = 1; j < k; ++j) {
      const double v = col[j * d + i];
      int m = j;
      for (; m > 0 && col[(m - 1) * d + i] > v; --m) {
        col[m * d + i] = col[(m - 1) * d + i];
      }
      col[m * d + i] = v;
    }
  }
}

// z = col [K, D] · w, sorted (as BinWeightCache::RiskValue does).
void Scalarize(const double* col, int k, int d, std::span<const double> w,
               double* z) {
  for (int j = 0; j < k; ++j) {
    double s = 0.0;
    for (int i = 0; i < d; ++i) s += col[j * d + i] * w[i];
    z[j] = s;
  }
  if (!std::is_sorted(z, z + k)) std::sort(z, z + k);
}

}  // namespace

void DgpiValues(const float* q, int num_policies, int batch, int k,
                int num_actions, int d, std::span<const double> w,
                const BinWeightCache& weights, std::vector<double>& scratch,
                std::span<double> values) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(weights.size(), k);
  DSF_CHECK_EQ(values.size(),
               static_cast<size_t>(batch) * num_policies * num_actions);
  scratch.resize(static_cast<size_t>(k) * d + k);
  double* col = scratch.data();                  // [K, D] one (p, b, a) block
  double* z = col + static_cast<size_t>(k) * d;  // [K]
  for (int p = 0; p < num_policies; ++p) {
    for (int b = 0; b < batch; ++b) {
      for (int a = 0; a < num_actions; ++a) {
        SortedBlock(q, batch, k, num_actions, d, p, b, a, col);
        Scalarize(col, k, d, w, z);
        values[(static_cast<size_t>(b) * num_policies + p) * num_actions + a] =
            weights.Evaluate(std::span<const double>(z, k));
      }
    }
  }
}

void DgpiValuesAt(const float* q, int num_policies, int batch, int k,
                  int num_actions, int d, std::span<const double> w,
                  const RiskOperator& risk, std::span<const double> tau,
                  std::span<const double> tau_hat, std::vector<double>& scratch,
                  std::span<double> values) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  const size_t blocks = static_cast<size_t>(num_policies) * batch;
  DSF_CHECK_EQ(tau.size(), blocks * (k + 1));
  DSF_CHECK_EQ(tau_hat.size(), blocks * k);
  DSF_CHECK_EQ(values.size(), blocks * num_actions);
  scratch.resize(static_cast<size_t>(k) * d + k);
  double* col = scratch.data();                  // [K, D] one (p, b, a) block
  double* z = col + static_cast<size_t>(k) * d;  // [K]
  for (int p = 0; p < num_policies; ++p) {
    for (int b = 0; b < batch; ++b) {
      const size_t pb = static_cast<size_t>(p) * batch + b;
      const std::span<const double> edges = tau.subspan(pb * (k + 1), k + 1);
      const std::span<const double> points = tau_hat.subspan(pb * k, k);
      for (int a = 0; a < num_actions; ++a) {
        SortedBlock(q, batch, k, num_actions, d, p, b, a, col);
        Scalarize(col, k, d, w, z);
        values[(static_cast<size_t>(b) * num_policies + p) * num_actions + a] =
            risk.Evaluate(std::span<const double>(z, k), edges, points);
      }
    }
  }
}

void GpiValues(const float* psi, int num_policies, int batch, int num_actions,
               int d, std::span<const double> w, std::span<double> values) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(values.size(),
               static_cast<size_t>(batch) * num_policies * num_actions);
  for (int p = 0; p < num_policies; ++p) {
    for (int b = 0; b < batch; ++b) {
      const float* row = psi + (static_cast<size_t>(p) * batch + b) *
                                   num_actions * d;  // [A, D]
      double* out =
          values.data() +
          (static_cast<size_t>(b) * num_policies + p) * num_actions;  // [A]
      // ψ(s, a)ᵀw (Eq. 2)
      for (int a = 0; a < num_actions; ++a) {
        double v = 0.0;
        for (int i = 0; i < d; ++i) v += row[a * d + i] * w[i];
        out[a] = v;
      }
    }
  }
}

// ---------------------------------------------------------------------------

BatchedGpiEvaluator::BatchedGpiEvaluator() = default;
BatchedGpiEvaluator::~BatchedGpiEvaluator() = default;
BatchedGpiEvaluator::BatchedGpiEvaluator(BatchedGpiEvaluator&&) noexcept =
    default;
BatchedGpiEvaluator& BatchedGpiEvaluator::operator=(
    BatchedGpiEvaluator&&) noexcept = default;

bool BatchedGpiEvaluator::Sync(std::span<const Policy* const> policies) {
  if (policies.empty()) return false;
  const PolicyKind kind = policies[0]->Kind();
  if (kind == PolicyKind::kOther) return false;
  for (const Policy* p : policies) {
    if (p->Kind() != kind) return false;
    // every DSF slot is evaluated at one shared set of K midpoints or at
    // its own proposals, so a policy at resampled fractions (the IQN acting
    // view) stays out, and so does a mix of the two
    if (kind == PolicyKind::kDsfNet &&
        (!AsDsf(*p).at_midpoints() ||
         p->FractionsDependOnState() !=
             policies[0]->FractionsDependOnState())) {
      return false;
    }
  }
  const bool proposed =
      kind == PolicyKind::kDsfNet && policies[0]->FractionsDependOnState();
  const int num_policies = static_cast<int>(policies.size());

  // Whether a policy fits the current stack.
  const auto fits = [&](const Policy& p) {
    if (kind == PolicyKind::kSfNet) return sf_->Matches(AsSf(p).network());
    return p.NumQuantiles() == eval_quantiles_ &&
           dsf_->Matches(AsDsf(p).network()) &&
           (!proposed ||
            AsDsf(p).proposal()->embedding_dim() == dsf_->hidden());
  };

  // A new kind, a new P, or a first policy of another architecture:
  // reallocate the stack in the first policy's shape, every slot stale.
  const bool stale0 = slots_.empty() || slots_[0].policy != policies[0];
  if (kind != kind_ || num_policies != static_cast<int>(slots_.size()) ||
      (kind == PolicyKind::kDsfNet && proposed != proposed_) ||
      (stale0 && !fits(*policies[0]))) {
    c10::InferenceMode guard;
    kind_ = kind;
    slots_.assign(num_policies, Slot{});
    sf_.reset();
    dsf_.reset();
    if (kind == PolicyKind::kSfNet) {
      sf_ = std::make_unique<StackedSfNetworks>(num_policies,
                                                AsSf(*policies[0]).network());
    } else {
      const DsfNetPolicy& first = AsDsf(*policies[0]);
      dsf_ =
          std::make_unique<StackedDsfNetworks>(num_policies, first.network());
      eval_quantiles_ = first.NumQuantiles();
      eval_tau_ = first.eval_tau().clone();  // [1, K]
      proposed_ = proposed;
    }
    tau_stale_ = true;
  }

  // Copy the parameters of every slot whose policy or version changed.
  for (int i = 0; i < num_policies; ++i) {
    const Policy& p = *policies[i];
    const uint64_t version =
        kind == PolicyKind::kSfNet ? AsSf(p).version() : AsDsf(p).version();
    Slot& slot = slots_[i];
    if (slot.policy == &p && slot.version == version) continue;
    if (!fits(p)) {
      slot = Slot{};
      return false;
    }
    if (kind == PolicyKind::kSfNet) {
      sf_->Set(i, AsSf(p).network());
    } else {
      dsf_->Set(i, AsDsf(p).network());
      tau_stale_ = true;
    }
    slot = Slot{&p, version};
    ++refreshes_;
  }
  return true;
}

const BinWeightCache& BatchedGpiEvaluator::WeightsFor(
    const RiskOperator& risk, const Fractions& fractions) {
  for (const BinWeightCache& c : weights_) {
    if (&c.op() == &risk && std::ranges::equal(c.tau(), fractions.tau) &&
        std::ranges::equal(c.tau_hat(), fractions.tau_hat)) {
      return c;
    }
  }
  weights_.emplace_back(risk, fractions.tau, fractions.tau_hat);
  return weights_.back();
}

void BatchedGpiEvaluator::Evaluate(std::span<const Policy* const> policies,
                                   const torch::Tensor& obs,
                                   std::span<const double> w,
                                   const RiskOperator& risk) {
  DSF_CHECK_MSG(Sync(policies),
                "the policies are not one kind of network policy of one "
                "architecture; use GpiEvaluator");
  DSF_CHECK_EQ(obs.dim(), 2);
  const int num_policies = static_cast<int>(policies.size());
  const int batch = static_cast<int>(obs.size(0));
  const int num_actions = policies[0]->NumActions();
  const int d = policies[0]->FeatureDim();
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  values_.resize(static_cast<size_t>(batch) * num_policies * num_actions);
  c10::InferenceMode guard;

  // SF: ψ [P, B, A, D] in one stacked forward, then ψᵀw.
  if (kind_ == PolicyKind::kSfNet) {
    const torch::Tensor psi = sf_->Forward(obs);  // [P, B, A, D]
    GpiValues(psi.data_ptr<float>(), num_policies, batch, num_actions, d, w,
              values_);
    return;
  }

  // FQF: each slot's proposal for each observation, from its own torso
  // embedding, then the quantiles there and the operator at those fractions.
  if (proposed_) {
    const int k = eval_quantiles_;
    const torch::Tensor e = dsf_->Embed(obs);  // [P, B, H]
    if (!slot_tau_hat_.defined() ||
        slot_tau_hat_.sizes() != at::IntArrayRef{num_policies, batch, k}) {
      slot_tau_hat_ = torch::empty({num_policies, batch, k}, torch::kFloat32);
    }
    slot_tau_.resize(static_cast<size_t>(num_policies) * batch * (k + 1));
    slot_tau_mid_.resize(static_cast<size_t>(num_policies) * batch * k);
    for (int p = 0; p < num_policies; ++p) {
      const DsfNetPolicy& policy = AsDsf(*policies[p]);
      FractionProposalNet& proposal =
          const_cast<FractionProposalNet&>(policy.proposal());
      // the proposal net where its learner keeps it (learner.dsfdqn.device),
      // the stack on the CPU
      const ProposedFractions f =
          proposal->forward(e[p].to(policy.device()));  // [B, K(+1)]
      slot_tau_hat_[p].copy_(f.tau_hat);
      // this slot's edges and midpoints in double, for the operator
      ProposedFractionsInDouble(
          f.tau,
          std::span<double>(slot_tau_).subspan(
              static_cast<size_t>(p) * batch * (k + 1), batch * (k + 1)),
          std::span<double>(slot_tau_mid_)
              .subspan(static_cast<size_t>(p) * batch * k, batch * k));
    }
    const torch::Tensor c =
        dsf_->SlotTauEmbedding(slot_tau_hat_);      // [P, B, K, H]
    const torch::Tensor q = dsf_->Quantiles(e, c);  // [P, B, K, A, D]
    DgpiValuesAt(q.data_ptr<float>(), num_policies, batch, k, num_actions, d, w,
                 risk, slot_tau_, slot_tau_mid_, scratch_, values_);
    return;
  }

  // DSF: the τ-embedding of the K midpoints depends only on the parameters,
  // so it is recomputed only after a slot changed.
  if (tau_stale_) {
    tau_embed_ = dsf_->TauEmbedding(eval_tau_);  // [P, 1, K, H]
    tau_stale_ = false;
  }
  const torch::Tensor e = dsf_->Embed(obs);                // [P, B, H]
  const torch::Tensor q = dsf_->Quantiles(e, tau_embed_);  // [P, B, K, A, D]
  const BinWeightCache& weights =
      WeightsFor(risk, policies[0]->EvalFractions());
  DgpiValues(q.data_ptr<float>(), num_policies, batch, eval_quantiles_,
             num_actions, d, w, weights, scratch_, values_);
}

void BatchedGpiEvaluator::Choose(std::span<const Policy* const> policies,
                                 const torch::Tensor& obs,
                                 std::span<const double> w,
                                 const RiskOperator& risk,
                                 std::span<GpiChoice> out) {
  Evaluate(policies, obs, w, risk);
  const int num_policies = static_cast<int>(policies.size());
  const int num_actions = policies[0]->NumActions();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(obs.size(0)));
  const size_t block = static_cast<size_t>(num_policies) * num_actions;
  for (size_t b = 0; b < out.size(); ++b) {
    out[b] =
        GpiArgmax(std::span<const double>(values_).subspan(b * block, block),
                  num_policies, num_actions);
  }
}

GpiChoice BatchedGpiEvaluator::Choose(std::span<const Policy* const> policies,
                                      const Observation& s,
                                      std::span<const double> w,
                                      const RiskOperator& risk) {
  GpiChoice choice;
  Choose(policies, ObservationTensor(s), w, risk,
         std::span<GpiChoice>(&choice, 1));
  return choice;
}

void BatchedGpiEvaluator::ActionValues(std::span<const Policy* const> policies,
                                       const Observation& s,
                                       std::span<const double> w,
                                       const RiskOperator& risk,
                                       std::span<double> out) {
  Evaluate(policies, ObservationTensor(s), w, risk);
  DSF_CHECK_EQ(out.size(), values_.size());
  std::copy(values_.begin(), values_.end(), out.begin());
}

}  // namespace dsf
