#include "dsf/agents/dsfdqn.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "dsf/agents/deep_training.h"
#include "dsf/core/check.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

torch::Tensor Param(DsfNetworkImpl& net, const char* name) {
  const auto params = net.named_parameters();
  const torch::Tensor* t = params.find(name);
  DSF_CHECK_MSG(t != nullptr, "DsfNetwork has no parameter " << name);
  return *t;
}

}  // namespace

DsfNetParams ParamsOf(DsfNetworkImpl& net) {
  DsfNetParams p;
  p.embedding_w = Param(net, "tau_embedding.weight");
  p.embedding_b = Param(net, "tau_embedding.bias");
  p.hidden_w = Param(net, "hidden.weight");
  p.hidden_b = Param(net, "hidden.bias");
  p.head_w = Param(net, "head.weight");
  p.head_b = Param(net, "head.bias");
  p.num_actions = net.num_actions();
  p.feature_dim = net.feature_dim();
  return p;
}

torch::Tensor HiddenFeatures(const DsfNetParams& p,
                             const torch::Tensor& embedding,
                             const torch::Tensor& tau) {
  DSF_CHECK_EQ(embedding.dim(), 2);
  DSF_CHECK_EQ(tau.dim(), 2);
  DSF_CHECK_EQ(tau.size(0), embedding.size(0));
  DSF_CHECK_EQ(embedding.size(1), p.hidden_w.size(0));
  // Rows flattened to [B·N, ·] for the matmuls: libtorch 1.13's linear on
  // 3-d inputs measured 5-15x slower than addmm on the same rows.
  const int64_t b = tau.size(0), n = tau.size(1);
  const int64_t h_dim = p.hidden_w.size(0);
  // c = ReLU(emb(cos(π i τ)))
  const torch::Tensor cos =
      CosineEmbedding(tau, static_cast<int>(p.embedding_w.size(1)))
          .reshape({b * n, -1});  // [B·N, C]
  const torch::Tensor c = torch::relu(
      torch::addmm(p.embedding_b, cos, p.embedding_w.t()));  // [B·N, H]
  // h = ReLU(hidden(e ⊙ c))
  const torch::Tensor x =
      (embedding.unsqueeze(1) * c.view({b, n, h_dim})).view({b * n, h_dim});
  return torch::relu(torch::addmm(p.hidden_b, x, p.hidden_w.t()))
      .view({b, n, h_dim});  // [B, N, H]
}

torch::Tensor TakenActionQuantiles(const DsfNetParams& p,
                                   const torch::Tensor& embedding,
                                   const torch::Tensor& tau,
                                   const torch::Tensor& action) {
  DSF_CHECK_EQ(action.dim(), 1);
  DSF_CHECK_EQ(action.size(0), embedding.size(0));
  DSF_CHECK(action.scalar_type() == torch::kInt64);
  const int64_t a = p.num_actions, d = p.feature_dim;
  const int64_t h_dim = p.head_w.size(1);
  const torch::Tensor h = HiddenFeatures(p, embedding, tau);  // [B, N, H]
  // the taken action's head rows
  const torch::Tensor w =
      p.head_w.view({a, d, h_dim}).index_select(0, action);  // [B, D, H]
  const torch::Tensor b =
      p.head_b.view({a, d}).index_select(0, action);            // [B, D]
  return torch::baddbmm(b.unsqueeze(1), h, w.transpose(1, 2));  // [B, N, D]
}

torch::Tensor RiskValues(const torch::Tensor& q, const torch::Tensor& w,
                         const BinWeightCache& risk) {
  DSF_CHECK_EQ(q.dim(), 4);
  const int64_t b = q.size(0), k = q.size(1), a = q.size(2), d = q.size(3);
  DSF_CHECK_EQ(k, static_cast<int64_t>(risk.size()));
  DSF_CHECK_EQ(w.numel(), d);
  // monotone rearrangement per feature, then Z = Dᵀw
  const torch::Tensor sorted = std::get<0>(q.sort(/*dim=*/1));  // [B, K, A, D]
  const torch::Tensor z = torch::matmul(sorted, w);             // [B, K, A]
  if (risk.op().IsLinear()) {
    // Σ_k c_k z_k
    const std::span<const double> c = risk.weights();
    const torch::Tensor ct =
        torch::tensor(std::vector<double>(c.begin(), c.end()), torch::kFloat64)
            .to(z.device(), z.scalar_type());
    return (z * ct.view({1, k, 1})).sum(1);  // [B, A]
  }
  // not linear (mean-variance): the operator itself on each sorted column,
  // on the CPU
  const torch::Tensor zc = z.to(torch::kCPU, torch::kFloat64)
                               .permute({0, 2, 1})
                               .contiguous();                 // [B, A, K]
  torch::Tensor out = torch::empty({b, a}, torch::kFloat64);  // [B, A]
  const double* zp = zc.data_ptr<double>();
  double* op = out.data_ptr<double>();
  for (int64_t r = 0; r < b * a; ++r) {
    op[r] = risk.Evaluate(std::span<const double>(zp + r * k, k));
  }
  return out.to(z.device(), z.scalar_type());
}

torch::Tensor RiskValuesAt(const torch::Tensor& q, const torch::Tensor& tau,
                           const torch::Tensor& w, const RiskOperator& risk) {
  DSF_CHECK_EQ(q.dim(), 4);
  const int64_t b = q.size(0), k = q.size(1), a = q.size(2), d = q.size(3);
  DSF_CHECK_EQ(tau.dim(), 2);
  DSF_CHECK_EQ(tau.size(0), b);
  DSF_CHECK_EQ(tau.size(1), k + 1);
  DSF_CHECK_EQ(w.numel(), d);
  // monotone rearrangement per feature, then Z = Dᵀw
  const torch::Tensor sorted = std::get<0>(q.sort(/*dim=*/1));  // [B, K, A, D]
  const torch::Tensor z = torch::matmul(sorted, w);             // [B, K, A]
  // each row's edges and midpoints in double
  std::vector<double> edges(static_cast<size_t>(b) * (k + 1));
  std::vector<double> mids(static_cast<size_t>(b) * k);
  ProposedFractionsInDouble(tau, edges, mids);
  auto row_edges = [&](int64_t r) {
    return std::span<const double>(edges).subspan(r * (k + 1), k + 1);
  };
  auto row_mids = [&](int64_t r) {
    return std::span<const double>(mids).subspan(r * k, k);
  };
  if (risk.IsLinear()) {
    // Σ_k c_k z_k with each row's bin weights c [B, K]
    torch::Tensor c = torch::empty({b, k}, torch::kFloat64);
    double* cp = c.data_ptr<double>();
    for (int64_t r = 0; r < b; ++r) {
      risk.BinWeights(row_edges(r), row_mids(r),
                      std::span<double>(cp + r * k, k));
    }
    return (z * c.to(z.device(), z.scalar_type()).unsqueeze(2))
        .sum(1);  // [B, A]
  }
  // not linear (mean-variance): the operator on each sorted column, on the
  // CPU
  const torch::Tensor zc = z.to(torch::kCPU, torch::kFloat64)
                               .permute({0, 2, 1})
                               .contiguous();                 // [B, A, K]
  torch::Tensor out = torch::empty({b, a}, torch::kFloat64);  // [B, A]
  const double* zp = zc.data_ptr<double>();
  double* op = out.data_ptr<double>();
  for (int64_t r = 0; r < b; ++r) {
    for (int64_t i = 0; i < a; ++i) {
      op[r * a + i] =
          risk.Evaluate(std::span<const double>(zp + (r * a + i) * k, k),
                        row_edges(r), row_mids(r));
    }
  }
  return out.to(z.device(), z.scalar_type());
}

torch::Tensor ActionRiskValues(const DsfNetParams& p,
                               const torch::Tensor& embedding,
                               const torch::Tensor& eval_tau,
                               const torch::Tensor& w,
                               const BinWeightCache& risk) {
  const int64_t a = p.num_actions, d = p.feature_dim;
  const int64_t b = embedding.size(0), k = eval_tau.size(1);
  const int64_t h_dim = p.head_w.size(1);
  const torch::Tensor h = HiddenFeatures(p, embedding, eval_tau);  // [B, K, H]
  const std::span<const double> c = risk.weights();
  const bool uniform =
      risk.op().IsLinear() && std::all_of(c.begin(), c.end(), [&](double x) {
        return std::abs(x - c[0]) <= 1e-12;
      });
  if (uniform) {
    // mean over K commutes with the affine head: scalarize the head with w
    const torch::Tensor head_w =
        (p.head_w.view({a, d, h_dim}) * w.view({1, d, 1})).sum(1);     // [A, H]
    const torch::Tensor head_b = torch::mv(p.head_b.view({a, d}), w);  // [A]
    return torch::addmm(head_b, h.mean(1), head_w.t());                // [B, A]
  }
  const torch::Tensor q =
      torch::linear(h, p.head_w, p.head_b).view({b, k, a, d});  // [B, K, A, D]
  return RiskValues(q, w, risk);                                // [B, A]
}

Status ValidateDsfdqnConfig(const DsfdqnConfig& config) {
  if (!ParseFractionKind(config.fractions).ok()) {
    return Status::InvalidArgument("dsfdqn.fractions \"" + config.fractions +
                                   "\" is not fixed, sampled or proposed");
  }
  if (!ParseDsfLossKind(config.loss).ok()) {
    return Status::InvalidArgument("dsfdqn.loss \"" + config.loss +
                                   "\" is not both, marginal or projected");
  }
  if (config.engine != "torch" && config.engine != "native") {
    return Status::InvalidArgument("dsfdqn.engine \"" + config.engine +
                                   "\" is not torch or native");
  }
  DSF_RETURN_IF_ERROR(
      CheckTorchDevice("learner.dsfdqn", config.device, config.engine));
  if (config.fractions == "proposed") {
    if (config.proposal.num_fractions != config.num_quantiles) {
      return Status::InvalidArgument(
          "dsfdqn.proposal.num_fractions = " +
          std::to_string(config.proposal.num_fractions) +
          " but dsfdqn.num_quantiles = " +
          std::to_string(config.num_quantiles) +
          ": the proposal net proposes the N training fractions, set both "
          "to the same value");
    }
    if (config.target_quantiles != config.num_quantiles) {
      return Status::InvalidArgument(
          "dsfdqn.target_quantiles = " +
          std::to_string(config.target_quantiles) +
          " but dsfdqn.num_quantiles = " +
          std::to_string(config.num_quantiles) +
          ": with fractions = \"proposed\" the target fractions are the "
          "proposal for s', N of them; set target_quantiles to N");
    }
    if (config.eval_quantiles != config.num_quantiles) {
      return Status::InvalidArgument(
          "dsfdqn.eval_quantiles = " + std::to_string(config.eval_quantiles) +
          " but dsfdqn.num_quantiles = " +
          std::to_string(config.num_quantiles) +
          ": with fractions = \"proposed\" a policy is evaluated at its "
          "proposal's N fractions for each state; set eval_quantiles to N");
    }
  }
  return Status::Ok();
}

DsfdqnLearner::DsfdqnLearner(const DsfdqnConfig& config, const EnvSpec& spec,
                             const RiskOperator& risk)
    : config_(config),
      risk_(risk),
      obs_dim_(spec.obs_dim),
      num_actions_(spec.num_actions),
      feature_dim_(spec.feature_dim),
      gamma_(spec.gamma),
      loss_kind_(ParseDsfLossKind(config.loss).value()),
      replay_(config.train.replay, spec.obs_dim, spec.feature_dim) {
  KeepTensorBuffersInHeap();
  const Status valid = ValidateDsfdqnConfig(config);
  DSF_CHECK_MSG(valid.ok(), valid.message());
  device_ = TorchDevice(config.device);
  DSF_CHECK_GE(obs_dim_, 1);
  DSF_CHECK_GE(num_actions_, 1);
  DSF_CHECK_GE(feature_dim_, 1);
  fractions_ = MakeFractionStrategy(config, risk);
  if (config_.engine == "native") {
    const Fractions eval = FixedFractions(config_.eval_quantiles);
    native_eval_risk_ =
        std::make_unique<BinWeightCache>(risk, eval.tau, eval.tau_hat);
    native::DsfEngineSettings s;
    s.obs_dim = obs_dim_;
    s.num_actions = num_actions_;
    s.feature_dim = feature_dim_;
    s.hidden = config_.network.hidden;
    s.num_cosines = config_.network.num_cosines;
    s.batch_size = config_.train.batch_size;
    s.num_quantiles = config_.num_quantiles;
    s.target_quantiles = config_.target_quantiles;
    s.eval_quantiles = config_.eval_quantiles;
    s.sampled = fractions_->kind() == FractionKind::kSampled;
    s.proposed = fractions_->kind() == FractionKind::kProposed;
    s.proposal_hidden = config_.proposal.hidden;
    s.proposal_lr = config_.proposal.lr;
    s.entropy_coef = config_.proposal.entropy_coef;
    s.loss = loss_kind_ == DsfLossKind::kMarginal
                 ? native::DsfTdLossKind::kMarginal
                 : (loss_kind_ == DsfLossKind::kProjected
                        ? native::DsfTdLossKind::kProjected
                        : native::DsfTdLossKind::kBoth);
    s.kappa = config_.kappa;
    s.gamma = gamma_;
    s.lr = config_.train.lr;
    s.lr_end = config_.train.lr_end;
    s.lr_decay_updates = config_.train.lr_decay_updates;
    s.grad_clip = config_.train.grad_clip;
    s.polyak = config_.train.target_update == "polyak";
    s.polyak_rate = config_.train.polyak;
    s.target_every = config_.train.target_every;
    native_ = std::make_unique<native::DsfEngine>(s, *native_eval_risk_);
    native_sample_loss_.resize(config_.train.batch_size);
  }
}

const native::DsfEngine& DsfdqnLearner::native_engine() const {
  DSF_CHECK_MSG(native_ != nullptr, "learner.dsfdqn.engine is not native");
  return *native_;
}

void DsfdqnLearner::MakeNetworks(FractionStrategy& fractions) {
  // drawn on the CPU (libtorch's global CPU generator), then moved: the
  // same initial weights on every device
  online_ = DsfNetwork(obs_dim_, num_actions_, feature_dim_, config_.network);
  target_ = DsfNetwork(obs_dim_, num_actions_, feature_dim_, config_.network);
  if (!device_.is_cpu()) {
    online_->to(device_);
    target_->to(device_);
  }
  HardUpdate(*target_, *online_);
  optimizer_ = std::make_unique<torch::optim::Adam>(
      online_->parameters(), torch::optim::AdamOptions(config_.train.lr));
  fractions.BeginTask(online_);
}

void DsfdqnLearner::CacheParams() {
  online_params_ = ParamsOf(*online_);
  target_params_ = ParamsOf(*target_);
  current_ = fractions_->MakePolicy(online_, w_);
  acting_ = fractions_->MakeActingPolicy(online_, w_);
}

void DsfdqnLearner::BeginTask(std::span<const double> w) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(feature_dim_));
  w_.assign(w.begin(), w.end());
  if (native_ != nullptr) return NativeBeginTask();
  w_tensor_ = torch::tensor(w_, torch::kFloat64).to(device_, torch::kFloat32);
  SeedTorchForTask(config_.train.seed, tasks_);
  ++tasks_;
  MakeNetworks(*fractions_);
  CacheParams();
  updates_ = 0;
  in_task_ = true;
}

const Policy& DsfdqnLearner::Current() const {
  DSF_CHECK_MSG(in_task_, "no task in progress: call BeginTask");
  if (native_ != nullptr) return *native_current_;
  return *current_;
}

const Policy& DsfdqnLearner::ActingPolicy(Rng& rng) {
  DSF_CHECK_MSG(in_task_, "no task in progress: call BeginTask");
  if (native_ != nullptr) {
    if (native_acting_ == nullptr) return *native_current_;
    native_acting_->ResampleFractions(rng);
    return *native_acting_;
  }
  if (acting_ == nullptr) return *current_;
  // fresh τ for this action (IQN); Current() is left as it is
  acting_->ResampleFractions(rng);
  return *acting_;
}

void DsfdqnLearner::Observe(const Transition& t, Rng& rng) {
  DSF_CHECK_MSG(in_task_, "Observe outside a task");
  DSF_CHECK_MSG(t.action >= 0 && t.action < num_actions_,
                "action " << t.action << " out of range");
  replay_.Add(t.obs.x, t.action, t.phi, t.next_obs.x, t.terminated);
  ++steps_;
  if (replay_.size() < config_.train.learning_starts) return;
  if (replay_.next_slot() % config_.train.update_every != 0) return;
  for (int u = 0; u < config_.train.updates_per_step; ++u) Update(rng);
}

torch::Tensor DsfdqnLearner::TargetActions(const torch::Tensor& next_obs) {
  DSF_CHECK_MSG(in_task_, "TargetActions outside a task");
  DSF_CHECK_MSG(native_ == nullptr,
                "TargetActions is the torch engine's; the native engine's "
                "a' of the last update is native_engine().next_action()");
  torch::NoGradGuard no_grad;
  const torch::Tensor obs = next_obs.to(device_);
  const torch::Tensor e = online_->Embed(obs);  // [B, H]
  return TargetActions(obs, e, fractions_->EvalFractions(e)).to(torch::kCPU);
}

torch::Tensor DsfdqnLearner::TargetActions(
    const torch::Tensor& next_obs, const torch::Tensor& online_embedding,
    const ProposedFractions& online_fractions) {
  // this policy's φ[D(s', b)ᵀw] [B, A] (Algorithm 1, line 15)
  torch::Tensor values = fractions_->EvalValues(
      online_params_, online_, online_embedding, online_fractions, w_tensor_);
  if (config_.train.target_action == "gpi") {
    // DGPI: the best over the finished networks too (Definition 2), each
    // at its own evaluation fractions for s'
    for (size_t i = 0; i < finished_.size(); ++i) {
      const torch::Tensor e = finished_[i]->Embed(next_obs);  // [B, H]
      values = torch::maximum(
          values,
          fractions_->EvalValues(finished_params_[i], finished_[i], e,
                                 fractions_->FinishedEvalFractions(i, e),
                                 w_tensor_));  // [B, A]
    }
  }
  return values.argmax(1);  // [B]
}

void DsfdqnLearner::Update(Rng& rng) {
  DSF_CHECK_MSG(in_task_, "Update outside a task");
  if (native_ != nullptr) return NativeUpdate(rng);
  const int64_t b = config_.train.batch_size;
  replay_.Sample(static_cast<int>(b), rng, &batch_);
  const BatchTensors t =
      ToDevice(ViewBatch(batch_, obs_dim_, feature_dim_), device_);

  // D_τ̂(s, a) of the taken actions [B, N, D] at the training fractions
  // (Appendix F.2).
  const torch::Tensor e = online_->Embed(t.obs);  // [B, H]
  const FractionStrategy::Training train =
      fractions_->TrainingFractions(e, rng);
  const torch::Tensor pred =
      TakenActionQuantiles(online_params_, e, train.tau_hat, t.action);

  // Target φ + γ(1 − term) D_target,τ'(s', a') [B, M, D] (lines 14-15).
  torch::Tensor target;
  torch::Tensor target_mass;  // [B, M]
  {
    torch::NoGradGuard no_grad;
    // the online torso and its evaluation fractions for s': shared by the
    // target action and the target fractions
    const torch::Tensor next_e = online_->Embed(t.next_obs);  // [B, H]
    const ProposedFractions next = fractions_->EvalFractions(next_e);
    const torch::Tensor next_action =
        TargetActions(t.next_obs, next_e, next);  // [B]
    const FractionStrategy::Target fractions =
        fractions_->TargetFractions(next, rng);
    target_mass = fractions.mass;
    const torch::Tensor next_q = TakenActionQuantiles(
        target_params_, target_->Embed(t.next_obs), fractions.tau,
        next_action);  // [B, M, D]
    const torch::Tensor bootstrap =
        (gamma_ * (1.0f - t.terminated)).view({b, 1, 1});  // [B, 1, 1]
    target =
        torch::addcmul(t.phi.unsqueeze(1), bootstrap, next_q);  // [B, M, D]
  }

  // The quantile loss of config.loss with importance weights (line 16),
  // and the strategy's own term (FQF's fraction loss).
  const torch::Tensor sample_loss =
      DsfSampleLoss(loss_kind_, pred, train.tau_hat, target, target_mass,
                    w_tensor_, config_.kappa);                          // [B]
  const torch::Tensor loss = WeightedMeanLoss(sample_loss, t.weights);  // []
  const torch::Tensor objective = fractions_->Objective(
      loss, train, online_params_, e, t.action, pred, w_tensor_);
  OptimizerStep(config_.train, updates_, objective, *optimizer_,
                fractions_->optimizer(), *online_, *target_);
  ++updates_;
  last_loss_ = loss.item<double>();

  // Priorities from each sample's loss.
  if (replay_.prioritized()) {
    const torch::Tensor p =
        sample_loss.detach().to(torch::kCPU).contiguous();  // [B]
    replay_.UpdatePriorities(
        std::span<const int64_t>(batch_.indices).subspan(0, b),
        std::span<const float>(p.data_ptr<float>(), static_cast<size_t>(b)));
  }

  current_->MarkChanged();
  if (acting_ != nullptr) acting_->MarkChanged();
}

void DsfdqnLearner::set_learning_rate(double lr) {
  DSF_CHECK_MSG(in_task_, "set_learning_rate outside a task");
  DSF_CHECK_GT(lr, 0.0);
  if (native_ != nullptr) return native_->set_lr(lr);
  SetLearningRate(*optimizer_, lr);
}

std::unique_ptr<Policy> DsfdqnLearner::FinishTask() {
  DSF_CHECK_MSG(in_task_, "FinishTask without BeginTask");
  in_task_ = false;
  if (native_ != nullptr) return NativeFinishTask();
  finished_.push_back(online_);
  fractions_->FinishTask();
  finished_params_.push_back(online_params_);
  finished_w_.push_back(w_);
  current_->MarkChanged();
  acting_.reset();
  return std::move(current_);
}

}  // namespace dsf
