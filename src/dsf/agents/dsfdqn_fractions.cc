// The three fraction kinds of DSFDQN (docs/design.md §5.2): FractionStrategy
// of agents/dsfdqn.h.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dsf/agents/deep_training.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/core/check.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// [rows, n] float tensor whose every row is the midpoints (2k+1)/2n.
torch::Tensor MidpointRows(int64_t rows, int n) {
  torch::Tensor t = torch::empty({rows, n}, torch::kFloat32);
  float* p = t.data_ptr<float>();
  for (int64_t r = 0; r < rows; ++r) {
    for (int k = 0; k < n; ++k) p[r * n + k] = (2.0f * k + 1.0f) / (2.0f * n);
  }
  return t;
}

// Fills t (on the CPU) with U(0,1) draws of rng, in memory order.
void FillUniform(Rng& rng, torch::Tensor& t) {
  float* p = t.data_ptr<float>();
  const int64_t n = t.numel();
  for (int64_t i = 0; i < n; ++i) p[i] = static_cast<float>(rng.Uniform());
}

// Fixed and sampled fractions: every network is evaluated at the K fixed
// midpoints, and the bootstrap masses are 1/M. The fractions live on the
// learner's device (config.device), as its networks.
class MidpointEvaluation : public FractionStrategy {
 public:
  MidpointEvaluation(const DsfdqnConfig& config, const RiskOperator& risk)
      : device_(TorchDevice(config.device)),
        eval_quantiles_(config.eval_quantiles),
        eval_risk_(risk, FixedFractions(config.eval_quantiles).tau,
                   FixedFractions(config.eval_quantiles).tau_hat),
        eval_tau_(MidpointRows(config.train.batch_size, config.eval_quantiles)
                      .to(device_)),
        uniform_mass_(torch::full(
            {int64_t{config.train.batch_size}, config.target_quantiles},
            1.0f / config.target_quantiles,
            torch::TensorOptions().dtype(torch::kFloat32).device(device_))) {}

  std::unique_ptr<DsfNetPolicy> MakePolicy(
      DsfNetwork online, std::vector<double> w) const override {
    return std::make_unique<DsfNetPolicy>(std::move(online), std::move(w),
                                          eval_quantiles_);
  }
  ProposedFractions EvalFractions(const torch::Tensor&) override { return {}; }
  ProposedFractions FinishedEvalFractions(size_t,
                                          const torch::Tensor&) override {
    return {};
  }
  torch::Tensor EvalValues(const DsfNetParams& params, DsfNetwork&,
                           const torch::Tensor& e, const ProposedFractions&,
                           const torch::Tensor& w) override {
    const int64_t b = e.size(0);
    const torch::Tensor eval_tau =
        b == eval_tau_.size(0) ? eval_tau_
                               : MidpointRows(b, eval_quantiles_).to(device_);
    return ActionRiskValues(params, e, eval_tau, w, eval_risk_);  // [B, A]
  }

 protected:
  const torch::Tensor& uniform_mass() const { return uniform_mass_; }
  torch::Device device() const { return device_; }

 private:
  torch::Device device_;  // the learner's
  int eval_quantiles_;
  BinWeightCache eval_risk_;    // the operator at the K midpoints
  torch::Tensor eval_tau_;      // [B, K] midpoints (2k+1)/2K
  torch::Tensor uniform_mass_;  // [B, M] 1/M each
};

// QR-DQN: the midpoints (2k+1)/2N and (2j+1)/2M.
class FixedStrategy final : public MidpointEvaluation {
 public:
  FixedStrategy(const DsfdqnConfig& config, const RiskOperator& risk)
      : MidpointEvaluation(config, risk),
        tau_hat_(MidpointRows(config.train.batch_size, config.num_quantiles)
                     .to(device())),
        target_tau_(
            MidpointRows(config.train.batch_size, config.target_quantiles)
                .to(device())) {}

  FractionKind kind() const override { return FractionKind::kFixed; }
  Training TrainingFractions(const torch::Tensor&, Rng&) override {
    return {.tau_hat = tau_hat_, .proposed = {}};
  }
  Target TargetFractions(const ProposedFractions&, Rng&) override {
    return {.tau = target_tau_, .mass = uniform_mass()};
  }

 private:
  torch::Tensor tau_hat_;     // [B, N] midpoints (2k+1)/2N
  torch::Tensor target_tau_;  // [B, M] midpoints (2j+1)/2M
};

// IQN: fresh U(0,1) draws for every sample of every update, and an acting
// view resampled before every greedy training action.
class SampledStrategy final : public MidpointEvaluation {
 public:
  SampledStrategy(const DsfdqnConfig& config, const RiskOperator& risk)
      : MidpointEvaluation(config, risk),
        eval_quantiles_(config.eval_quantiles),
        host_tau_hat_(torch::empty(
            {int64_t{config.train.batch_size}, config.num_quantiles},
            torch::kFloat32)),
        host_target_tau_(torch::empty(
            {int64_t{config.train.batch_size}, config.target_quantiles},
            torch::kFloat32)),
        tau_hat_(host_tau_hat_.to(device())),
        target_tau_(host_target_tau_.to(device())) {}

  FractionKind kind() const override { return FractionKind::kSampled; }
  std::unique_ptr<DsfNetPolicy> MakeActingPolicy(
      DsfNetwork online, std::vector<double> w) const override {
    return std::make_unique<DsfNetPolicy>(std::move(online), std::move(w),
                                          eval_quantiles_);
  }
  Training TrainingFractions(const torch::Tensor&, Rng& rng) override {
    FillUniform(rng, host_tau_hat_);
    if (!device().is_cpu()) tau_hat_.copy_(host_tau_hat_);
    return {.tau_hat = tau_hat_, .proposed = {}};
  }
  Target TargetFractions(const ProposedFractions&, Rng& rng) override {
    FillUniform(rng, host_target_tau_);
    if (!device().is_cpu()) target_tau_.copy_(host_target_tau_);
    return {.tau = target_tau_, .mass = uniform_mass()};
  }

 private:
  int eval_quantiles_;
  // [B, N] and [B, M], refilled each update on the CPU (the Rng's draws),
  // then copied to the device: there tau_hat_ and target_tau_, on the CPU
  // the same tensors
  torch::Tensor host_tau_hat_;
  torch::Tensor host_target_tau_;
  torch::Tensor tau_hat_;
  torch::Tensor target_tau_;
};

// FQF: a proposal net per quantile network, reading its torso embedding
// detached, with its own Adam and the fraction loss.
class ProposedStrategy final : public FractionStrategy {
 public:
  ProposedStrategy(const DsfdqnConfig& config, const RiskOperator& risk)
      : config_(config.proposal),
        n_(config.num_quantiles),
        risk_(risk),
        device_(TorchDevice(config.device)) {}

  FractionKind kind() const override { return FractionKind::kProposed; }

  void BeginTask(const DsfNetwork& online) override {
    // drawn on the CPU, then moved (as the quantile networks)
    proposal_ = FractionProposalNet(online->hidden(), config_);
    if (!device_.is_cpu()) proposal_->to(device_);
    optimizer_ = std::make_unique<torch::optim::Adam>(
        proposal_->parameters(), torch::optim::AdamOptions(config_.lr));
  }
  void FinishTask() override { finished_.push_back(proposal_); }
  std::unique_ptr<DsfNetPolicy> MakePolicy(
      DsfNetwork online, std::vector<double> w) const override {
    return std::make_unique<DsfNetPolicy>(std::move(online), std::move(w),
                                          proposal_);
  }

  Training TrainingFractions(const torch::Tensor& e, Rng&) override {
    Training train;
    train.proposed = proposal_->forward(e);  // reads e detached
    train.tau_hat = train.proposed.tau_hat.detach();
    return train;
  }
  ProposedFractions EvalFractions(const torch::Tensor& e) override {
    return proposal_->forward(e);
  }
  ProposedFractions FinishedEvalFractions(size_t finished,
                                          const torch::Tensor& e) override {
    DSF_CHECK_LT(finished, finished_.size());
    return finished_[finished]->forward(e);
  }
  torch::Tensor EvalValues(const DsfNetParams&, DsfNetwork& net,
                           const torch::Tensor& e,
                           const ProposedFractions& fractions,
                           const torch::Tensor& w) override {
    // the quantiles at this network's proposal for the states
    return RiskValuesAt(net->Quantiles(e, fractions.tau_hat), fractions.tau, w,
                        risk_);  // [B, A]
  }
  Target TargetFractions(const ProposedFractions& next, Rng&) override {
    // the proposal for s', with its bin masses τ_{j+1} − τ_j
    return {.tau = next.tau_hat, .mass = next.tau.diff(1, 1)};  // [B, M]
  }

  torch::Tensor Objective(const torch::Tensor& loss, const Training& train,
                          const DsfNetParams& params, const torch::Tensor& e,
                          const torch::Tensor& action,
                          const torch::Tensor& pred,
                          const torch::Tensor& w) override {
    const ProposedFractions& proposed = train.proposed;
    torch::Tensor z_edges;  // [B, N−1]
    {
      torch::NoGradGuard no_grad;
      z_edges =
          torch::matmul(TakenActionQuantiles(
                            params, e.detach(),
                            proposed.tau.narrow(1, 1, n_ - 1).detach(), action),
                        w);
    }
    const torch::Tensor z_hat = torch::matmul(pred.detach(), w);  // [B, N]
    const torch::Tensor fraction_loss =
        FractionLoss(proposed.tau, z_edges, z_hat, proposed.entropy,
                     config_.entropy_coef);  // []
    return loss + fraction_loss;
  }
  torch::optim::Optimizer* optimizer() override { return optimizer_.get(); }
  FractionProposalNet proposal() const override { return proposal_; }

  Status SaveFinished(size_t i, std::ostream& out) const override {
    DSF_CHECK_LT(i, finished_.size());
    return WriteModule(*finished_[i], out);
  }
  Status SaveTask(std::ostream& out) const override {
    DSF_RETURN_IF_ERROR(WriteModule(*proposal_, out));
    return WriteOptimizer(*optimizer_, out);
  }
  Status ReadFinished(std::istream& in, size_t i,
                      const DsfNetwork& net) override {
    DSF_CHECK_EQ(i, finished_.size());
    FractionProposalNet proposal(net->hidden(), config_);
    if (!device_.is_cpu()) proposal->to(device_);
    if (Status s = ReadModule(in, *proposal); !s.ok()) {
      return s.WithContext("finished proposal net " + std::to_string(i));
    }
    finished_.push_back(proposal);
    return Status::Ok();
  }
  Status ReadTask(std::istream& in) override {
    DSF_RETURN_IF_ERROR(ReadModule(in, *proposal_));
    return ReadOptimizer(in, *optimizer_);
  }

 private:
  FractionProposalConfig config_;
  int n_;  // N = the proposal's num_fractions
  const RiskOperator& risk_;
  torch::Device device_;                   // the learner's
  FractionProposalNet proposal_{nullptr};  // of the task in progress
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::vector<FractionProposalNet> finished_;  // one per finished network
};

}  // namespace

// The defaults: a kind with no modules of its own (fixed, sampled).
void FractionStrategy::BeginTask(const DsfNetwork&) {}
void FractionStrategy::FinishTask() {}
std::unique_ptr<DsfNetPolicy> FractionStrategy::MakeActingPolicy(
    DsfNetwork, std::vector<double>) const {
  return nullptr;
}
torch::Tensor FractionStrategy::Objective(const torch::Tensor& loss,
                                          const Training&, const DsfNetParams&,
                                          const torch::Tensor&,
                                          const torch::Tensor&,
                                          const torch::Tensor&,
                                          const torch::Tensor&) {
  return loss;
}
torch::optim::Optimizer* FractionStrategy::optimizer() { return nullptr; }
FractionProposalNet FractionStrategy::proposal() const { return nullptr; }
Status FractionStrategy::SaveFinished(size_t, std::ostream&) const {
  return Status::Ok();
}
Status FractionStrategy::SaveTask(std::ostream&) const { return Status::Ok(); }
Status FractionStrategy::ReadFinished(std::istream&, size_t,
                                      const DsfNetwork&) {
  return Status::Ok();
}
Status FractionStrategy::ReadTask(std::istream&) { return Status::Ok(); }

std::unique_ptr<FractionStrategy> MakeFractionStrategy(
    const DsfdqnConfig& config, const RiskOperator& risk) {
  switch (ParseFractionKind(config.fractions).value()) {
    case FractionKind::kFixed:
      return std::make_unique<FixedStrategy>(config, risk);
    case FractionKind::kSampled:
      return std::make_unique<SampledStrategy>(config, risk);
    case FractionKind::kProposed:
      return std::make_unique<ProposedStrategy>(config, risk);
  }
  DSF_CHECK_MSG(false, "bad fraction kind " << config.fractions);
}

}  // namespace dsf
