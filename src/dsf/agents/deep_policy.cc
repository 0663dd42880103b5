#include "dsf/agents/deep_policy.h"

#include <algorithm>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {

torch::Tensor ObservationTensor(const Observation& obs) {
  return torch::from_blob(const_cast<float*>(obs.x.data()),
                          {1, static_cast<int64_t>(obs.x.size())},
                          torch::kFloat32);
}

SfNetPolicy::SfNetPolicy(SfNetwork network, std::vector<double> task)
    : network_(std::move(network)), task_(std::move(task)) {
  DSF_CHECK_EQ(static_cast<int>(task_.size()), network_->feature_dim());
}

void SfNetPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int a = NumActions();
  const int d = FeatureDim();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * d));
  torch::NoGradGuard no_grad;
  const torch::Tensor psi = const_cast<SfNetwork&>(network_)
                                ->forward(ObservationTensor(s))
                                .contiguous();  // [1, A, D]
  const float* p = psi.data_ptr<float>();
  for (int i = 0; i < a * d; ++i) out[i] = p[i];
}

void SfNetPolicy::Quantiles(const Observation&, std::span<double>) const {
  DSF_CHECK_MSG(false, "an SF policy has no quantiles (NumQuantiles() == 0)");
}

const Fractions& SfNetPolicy::EvalFractions() const {
  DSF_CHECK_MSG(false, "an SF policy has no fractions (NumQuantiles() == 0)");
  static const Fractions kNone;
  return kNone;
}

DsfNetPolicy::DsfNetPolicy(DsfNetwork network, std::vector<double> task,
                           int eval_quantiles)
    : network_(std::move(network)),
      task_(std::move(task)),
      eval_(FixedFractions(eval_quantiles)) {
  DSF_CHECK_GE(eval_quantiles, 1);
  DSF_CHECK_EQ(static_cast<int>(task_.size()), network_->feature_dim());
  eval_tau_ = torch::empty({1, eval_quantiles}, torch::kFloat32);
  WriteEvalTau();
}

DsfNetPolicy::DsfNetPolicy(DsfNetwork network, std::vector<double> task,
                           FractionProposalNet proposal)
    : DsfNetPolicy(std::move(network), std::move(task),
                   proposal->num_fractions()) {
  DSF_CHECK_EQ(proposal->embedding_dim(), network_->hidden());
  proposal_ = std::move(proposal);
}

const Fractions& DsfNetPolicy::EvalFractions() const {
  DSF_CHECK_MSG(!FractionsDependOnState(),
                "an FQF policy's fractions depend on the state: read them "
                "with QuantilesAt");
  return eval_;
}

void DsfNetPolicy::WriteEvalTau() {
  float* t = eval_tau_.data_ptr<float>();
  for (int k = 0; k < eval_.size(); ++k) {
    t[k] = static_cast<float>(eval_.tau_hat[k]);
  }
}

void DsfNetPolicy::ResampleFractions(Rng& rng) {
  DSF_CHECK_MSG(!FractionsDependOnState(),
                "an FQF policy is evaluated at its proposal's fractions");
  // K sorted U(0,1) draws, edges k/K (IQN acting, DESIGN.md §5.2)
  Fractions sampled = SampledFractions(eval_.size(), rng);
  std::ranges::copy(sampled.tau_hat, eval_.tau_hat.begin());
  std::ranges::copy(sampled.tau, eval_.tau.begin());
  WriteEvalTau();
  at_midpoints_ = false;
  MarkChanged();
}

torch::Tensor DsfNetPolicy::Forward(const Observation& s,
                                    Fractions* fractions) const {
  torch::NoGradGuard no_grad;
  DsfNetwork& net = const_cast<DsfNetwork&>(network_);
  if (!FractionsDependOnState()) {
    return net->forward(ObservationTensor(s), eval_tau_);  // [1, K, A, D]
  }
  // FQF: the proposal for s from the same torso embedding
  const torch::Tensor e = net->Embed(ObservationTensor(s));  // [1, H]
  const ProposedFractions proposed =
      const_cast<FractionProposalNet&>(proposal_)->forward(e);
  if (fractions != nullptr) {
    const int k = eval_.size();
    const torch::Tensor tau =
        proposed.tau.to(torch::kFloat64).contiguous();  // [1, K+1]
    const double* t = tau.data_ptr<double>();
    fractions->tau.assign(t, t + k + 1);
    fractions->tau_hat.resize(k);
    for (int j = 0; j < k; ++j) {
      // the midpoint of the double edges, as the float forward computes it
      fractions->tau_hat[j] = 0.5 * (t[j] + t[j + 1]);
    }
  }
  return net->Quantiles(e, proposed.tau_hat);  // [1, K, A, D]
}

void DsfNetPolicy::Quantiles(const Observation& s,
                             std::span<double> out) const {
  QuantilesAt(s, out, nullptr);
}

void DsfNetPolicy::QuantilesAt(const Observation& s, std::span<double> out,
                               Fractions* fractions) const {
  const int a = NumActions();
  const int d = FeatureDim();
  const int k = NumQuantiles();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * k * d));
  // [1, K, A, D] → [A, K, D], sorted along K per (a, feature).
  const torch::Tensor q =
      std::get<0>(Forward(s, fractions)[0].permute({1, 0, 2}).sort(/*dim=*/1))
          .contiguous();
  const float* p = q.data_ptr<float>();
  for (int i = 0; i < a * k * d; ++i) out[i] = p[i];
  if (fractions != nullptr && !FractionsDependOnState()) {
    fractions->tau.assign(eval_.tau.begin(), eval_.tau.end());
    fractions->tau_hat.assign(eval_.tau_hat.begin(), eval_.tau_hat.end());
  }
}

void DsfNetPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int a = NumActions();
  const int d = FeatureDim();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * d));
  torch::NoGradGuard no_grad;
  torch::Tensor mean;  // [A, D]
  if (!FractionsDependOnState()) {
    // equal masses 1/K
    mean = Forward(s, nullptr)[0].mean(/*dim=*/0).contiguous();
  } else {
    // Σ_k (τ_{k+1} − τ_k) D(τ̂_k), the masses of the proposal for s
    const torch::Tensor e =
        const_cast<DsfNetwork&>(network_)->Embed(ObservationTensor(s));
    const ProposedFractions proposed =
        const_cast<FractionProposalNet&>(proposal_)->forward(e);
    const torch::Tensor q = const_cast<DsfNetwork&>(network_)->Quantiles(
        e, proposed.tau_hat)[0];                             // [K, A, D]
    const torch::Tensor mass = proposed.tau[0].diff();       // [K]
    mean = (q * mass.view({-1, 1, 1})).sum(0).contiguous();  // [A, D]
  }
  const float* p = mean.data_ptr<float>();
  for (int i = 0; i < a * d; ++i) out[i] = p[i];
}

}  // namespace dsf
