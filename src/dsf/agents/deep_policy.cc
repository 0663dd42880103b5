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
  // K sorted U(0,1) draws, edges k/K (IQN acting, docs/design.md §5.2)
  Fractions sampled = SampledFractions(eval_.size(), rng);
  std::ranges::copy(sampled.tau_hat, eval_.tau_hat.begin());
  std::ranges::copy(sampled.tau, eval_.tau.begin());
  WriteEvalTau();
  at_midpoints_ = false;
  MarkChanged();
}

torch::Tensor DsfNetPolicy::Forward(const Observation& s,
                                    torch::Tensor* edges) const {
  torch::NoGradGuard no_grad;
  DsfNetwork& net = const_cast<DsfNetwork&>(network_);
  if (!FractionsDependOnState()) {
    return net->forward(ObservationTensor(s), eval_tau_);  // [1, K, A, D]
  }
  // FQF: the proposal for s from the same torso embedding
  const torch::Tensor e = net->Embed(ObservationTensor(s));  // [1, H]
  const ProposedFractions proposed =
      const_cast<FractionProposalNet&>(proposal_)->forward(e);
  if (edges != nullptr) *edges = proposed.tau;  // [1, K+1]
  return net->Quantiles(e, proposed.tau_hat);   // [1, K, A, D]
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
  torch::Tensor edges;  // [1, K+1], proposal policies only
  // [1, K, A, D] → [A, K, D], sorted along K per (a, feature).
  const torch::Tensor q =
      std::get<0>(Forward(s, &edges)[0].permute({1, 0, 2}).sort(/*dim=*/1))
          .contiguous();
  const float* p = q.data_ptr<float>();
  for (int i = 0; i < a * k * d; ++i) out[i] = p[i];
  if (fractions == nullptr) return;
  if (!FractionsDependOnState()) {
    fractions->tau.assign(eval_.tau.begin(), eval_.tau.end());
    fractions->tau_hat.assign(eval_.tau_hat.begin(), eval_.tau_hat.end());
    return;
  }
  fractions->tau.resize(k + 1);
  fractions->tau_hat.resize(k);
  ProposedFractionsInDouble(edges, fractions->tau, fractions->tau_hat);
}

void DsfNetPolicy::Psi(const Observation& s, std::span<double> out) const {
  const int a = NumActions();
  const int d = FeatureDim();
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(a * d));
  torch::NoGradGuard no_grad;
  torch::Tensor edges;  // [1, K+1], proposal policies only
  const torch::Tensor q = Forward(s, &edges)[0];  // [K, A, D]
  // Σ_k (τ_{k+1} − τ_k) D(τ̂_k): equal masses 1/K at the midpoints, the
  // proposal's bin masses for s otherwise
  const torch::Tensor mean =
      (FractionsDependOnState() ? (q * edges[0].diff().view({-1, 1, 1})).sum(0)
                                : q.mean(/*dim=*/0))
          .contiguous();  // [A, D]
  const float* p = mean.data_ptr<float>();
  for (int i = 0; i < a * d; ++i) out[i] = p[i];
}

}  // namespace dsf
