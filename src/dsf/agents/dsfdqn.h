// DSFDQN: deep distributional successor features (Section 4 and Algorithm 1
// of the paper, docs/design.md §5.2), in libtorch.
//
// A DsfNetwork D_τ(s, a) ∈ R^D is trained by the quantile Huber loss of
// nn/dsf_loss.h (marginal, projected or both) against the distributional
// Bellman target φ + γ(1 − terminated) D_target,τ'(s', a') with
// a' = argmax_b φ[D(s', b)ᵀw] under the risk operator. Training fractions
// are fixed (QR-DQN midpoints), sampled (IQN, U(0,1) per sample per update,
// drawn from the Rng given to Observe so runs are reproducible and resumable)
// or proposed (FQF: a FractionProposalNet with its own Adam, trained by the
// fraction loss). Evaluation (DsfNetPolicy, Current()) and the target action
// use K fixed midpoints for fixed and sampled fractions, and the proposal's
// fractions for the state for proposed ones (FQF's Σ Δτ D(τ̂)). Acting
// during training (ActingPolicy) uses K fresh samples per greedy action for
// IQN, and the evaluation fractions for the other two kinds.
//
// The free functions below are the update's kernels on one network's
// parameters; they are public for tests and the update benchmark.
// FractionStrategy is what differs by fraction kind (dsfdqn_fractions.cc);
// the learner's state is written and read in dsfdqn_state.cc.
#ifndef DSF_AGENTS_DSFDQN_H_
#define DSF_AGENTS_DSFDQN_H_

#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <span>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/dsfdqn_config.h"
#include "dsf/agents/learner.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/distributional/fractions.h"
#include "dsf/nn/dsf_loss.h"
#include "dsf/nn/native/dsf_engine.h"
#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/networks.h"
#include "dsf/risk/bin_weight_cache.h"

namespace dsf {

// The parameter tensors of a DsfNetwork by role (views of the module's own
// tensors: they follow optimizer steps, target copies and loads).
struct DsfNetParams {
  torch::Tensor embedding_w, embedding_b;  // τ-embedding [H, n_cos], [H]
  torch::Tensor hidden_w, hidden_b;        // [H, H], [H]
  torch::Tensor head_w, head_b;            // [A·D, H], [A·D]
  int num_actions = 0;
  int feature_dim = 0;
};
DsfNetParams ParamsOf(DsfNetworkImpl& net);

// The post-embedding features h = ReLU(hidden(e ⊙ ReLU(emb(cos(π i τ))))),
// the input of the head. REQUIRES: embedding [B, H], tau [B, N].
// Returns [B, N, H].
torch::Tensor HiddenFeatures(const DsfNetParams& p,
                             const torch::Tensor& embedding,
                             const torch::Tensor& tau);

// D_τ(s, a_b) of one action per sample, with the head's rows gathered
// before the product (B·N·H·D multiply-adds instead of B·N·H·A·D).
// Equals net.Quantiles(embedding, tau)[b, :, action_b, :].
// REQUIRES: embedding [B, H], tau [B, N] float, action [B] int64.
// Returns [B, N, D].
torch::Tensor TakenActionQuantiles(const DsfNetParams& p,
                                   const torch::Tensor& embedding,
                                   const torch::Tensor& tau,
                                   const torch::Tensor& action);

// φ[D(s, a)ᵀw] [B, A] of quantiles q [B, K, A, D] at the cache's K fixed
// fractions: each feature's K quantiles sorted along τ (monotone
// rearrangement), scalarized with w [D], then the operator's bin weights, or,
// for mean-variance (not linear), E − β·std evaluated exactly.
torch::Tensor RiskValues(const torch::Tensor& q, const torch::Tensor& w,
                         const BinWeightCache& risk);

// φ[D(s, a)ᵀw] [B, A] of quantiles q [B, K, A, D] at each row's own
// fractions, edges tau [B, K+1] (midpoints (τ_k + τ_{k+1})/2): sorted and
// scalarized as RiskValues, then the operator at that row's fractions (its
// bin weights once per row for a linear operator, the operator itself on
// every column for mean-variance). The FQF learner's target action.
torch::Tensor RiskValuesAt(const torch::Tensor& q, const torch::Tensor& tau,
                           const torch::Tensor& w, const RiskOperator& risk);

// RiskValues(quantiles of net at eval_tau) [B, A] for embedding [B, H] and
// eval_tau [B, K] (the cache's fractions). When every bin weight is equal
// (neutral at midpoints, where sorting does not change the value) the head
// is scalarized with w first and applied to the mean of h over K:
// B·H·A multiply-adds instead of B·K·H·A·D, and the same value.
torch::Tensor ActionRiskValues(const DsfNetParams& p,
                               const torch::Tensor& embedding,
                               const torch::Tensor& eval_tau,
                               const torch::Tensor& w,
                               const BinWeightCache& risk);

// User-facing checks of a DSFDQN config beyond field ranges: the proposal
// net proposes proposal.num_fractions = N fractions, and the target
// fractions of "proposed" are the proposal of s', so M must equal N too;
// the device is one this build can run the engine on (CheckTorchDevice of
// agents/deep_training.h).
Status ValidateDsfdqnConfig(const DsfdqnConfig& config);

// The fraction kind of a DSFDQN learner (docs/design.md §5.2, Appendix F.2
// of the paper), the one place the learner's update, policies and state
// differ by kind:
//   - fixed (QR-DQN): trains at the N midpoints (2k+1)/2N, bootstraps at the
//     M midpoints with masses 1/M, evaluates at the K midpoints;
//   - sampled (IQN): trains at B·N and bootstraps at B·M fresh U(0,1) draws
//     of the update's Rng (masses 1/M), evaluates at the K midpoints and
//     acts at K fresh samples per greedy action;
//   - proposed (FQF): a FractionProposalNet per quantile network, with its
//     own Adam, trained by the fraction loss; trains at the proposal for s,
//     bootstraps at the online proposal for s' (masses τ_{j+1} − τ_j), and
//     each network is evaluated at its own proposal for the state.
// The online network's modules of the kind (FQF's proposal net and Adam)
// live here from BeginTask on, and are kept with the finished networks.
class FractionStrategy {
 public:
  // An update's training fractions for its sampled states s.
  struct Training {
    torch::Tensor tau_hat;  // [B, N] τ̂ of the quantile loss, no gradient
    ProposedFractions proposed;  // FQF: the proposal for s; empty otherwise
  };
  // The target's fractions τ' [B, M] and their masses [B, M].
  struct Target {
    torch::Tensor tau;
    torch::Tensor mass;
  };

  virtual ~FractionStrategy() = default;
  virtual FractionKind kind() const = 0;

  // A new task of the online network `online`: FQF makes a fresh proposal
  // net (from libtorch's global generator, after the quantile networks) and
  // its Adam; the others have nothing to make.
  virtual void BeginTask(const DsfNetwork& online);
  // The task's modules stay with the finished online network (FQF: its
  // proposal, for the GPI target action of later tasks).
  virtual void FinishTask();
  // Current(): `online` at the evaluation fractions.
  virtual std::unique_ptr<DsfNetPolicy> MakePolicy(
      DsfNetwork online, std::vector<double> w) const = 0;
  // ActingPolicy's own view of `online` (IQN: resampled before every greedy
  // training action), or null: act with MakePolicy's.
  virtual std::unique_ptr<DsfNetPolicy> MakeActingPolicy(
      DsfNetwork online, std::vector<double> w) const;

  // The training fractions for states with online torso embedding e [B, H];
  // sampled draws B·N from rng.
  virtual Training TrainingFractions(const torch::Tensor& e, Rng& rng) = 0;
  // The evaluation fractions of the online network, or of finished network
  // `finished`, for states with that network's embedding e [B, H]: FQF's
  // proposal there; empty (the K midpoints) for the other kinds.
  virtual ProposedFractions EvalFractions(const torch::Tensor& e) = 0;
  virtual ProposedFractions FinishedEvalFractions(size_t finished,
                                                  const torch::Tensor& e) = 0;
  // φ[D(s, b)ᵀw] [B, A] of one network (params of net) from its embedding
  // e [B, H] at `fractions`, its EvalFractions for the same states.
  virtual torch::Tensor EvalValues(const DsfNetParams& params, DsfNetwork& net,
                                   const torch::Tensor& e,
                                   const ProposedFractions& fractions,
                                   const torch::Tensor& w) = 0;
  // The target fractions; `next` is EvalFractions of the online embedding
  // of s'. sampled draws B·M from rng.
  virtual Target TargetFractions(const ProposedFractions& next, Rng& rng) = 0;
  // What the update minimizes: the quantile loss `loss` [], plus for FQF the
  // fraction loss of `train.proposed` on Z = Dᵀw of the taken actions
  // `action` [B]: the online network (params, embedding e of s) queried at
  // the interior edges without gradient, and the prediction pred [B, N, D]
  // detached.
  virtual torch::Tensor Objective(const torch::Tensor& loss,
                                  const Training& train,
                                  const DsfNetParams& params,
                                  const torch::Tensor& e,
                                  const torch::Tensor& action,
                                  const torch::Tensor& pred,
                                  const torch::Tensor& w);
  // The optimizer of the kind's own modules, stepped after the quantile
  // network's (FQF: the proposal's Adam); null for the other kinds.
  virtual torch::optim::Optimizer* optimizer();
  // The online proposal net; an empty holder unless FQF.
  virtual FractionProposalNet proposal() const;

  // The learner's state (dsfdqn_state.cc): the kind's modules of finished
  // network i, written after that network, and of the task in progress,
  // after its optimizer. Nothing for fixed and sampled.
  virtual Status SaveFinished(size_t i, std::ostream& out) const;
  virtual Status SaveTask(std::ostream& out) const;
  // Reads what SaveFinished wrote for the next finished network `net` (the
  // i-th), appending it to the finished ones; ReadTask what SaveTask wrote,
  // into the modules of BeginTask.
  virtual Status ReadFinished(std::istream& in, size_t i,
                              const DsfNetwork& net);
  virtual Status ReadTask(std::istream& in);
};

// The strategy of config.fractions. REQUIRES: ValidateDsfdqnConfig(config)
// is OK. risk must outlive it.
std::unique_ptr<FractionStrategy> MakeFractionStrategy(
    const DsfdqnConfig& config, const RiskOperator& risk);

// With engine = "native" (docs/design.md §5.2, §10) the networks, the
// update and acting live in a native::DsfEngine (nn/native/dsf_engine.h):
// the same update from the same Rng draws, without libtorch, for every
// fraction kind. Current() is a NativeDsfPolicy viewing the engine's online
// parameters (FQF: and its online proposal, evaluated at the proposal for
// each state; IQN's acting view another one, resampled before every greedy
// action), FinishTask gives it its own copy; online(), target(), proposal()
// and TargetActions are refused. Its state has its own magic ("DSFDQNNT")
// and each engine's restore names the other's state.
//
// With the torch engine on config.device (docs/design.md §9) the networks
// and the proposal net (made on the CPU from the task's seed, then moved,
// so every device starts from the same weights), both Adams' moments, w,
// the fractions and each minibatch live there; target actions,
// priorities, losses and policies' values come back to the CPU, and the
// state is written from CPU copies (WriteModule), readable on any device.
class DsfdqnLearner final : public Learner {
 public:
  // REQUIRES: ValidateDsfdqnConfig(config).ok(); spec has obs_dim,
  // num_actions, feature_dim >= 1. risk must outlive the learner.
  DsfdqnLearner(const DsfdqnConfig& config, const EnvSpec& spec,
                const RiskOperator& risk);

  // Fresh online and target networks (and proposal net) seeded from
  // (train.seed, task index), fresh optimizers; the replay buffer is kept.
  void BeginTask(std::span<const double> w) override;
  const Policy& Current() const override;
  // fractions == "sampled": a view of the online network (shared, so every
  // update shows) at K = eval_quantiles fresh sorted τ ~ U(0,1), edges k/K,
  // drawn from rng on each call (IQN acts with fresh samples, docs/design.md
  // §5.2, §7). "fixed": Current() at the midpoints; "proposed": Current()
  // at the proposal net's fractions for the state acted in (FQF). Neither
  // draws anything.
  const Policy& ActingPolicy(Rng& rng) override;
  // Stores the transition; once the buffer holds learning_starts
  // transitions, runs updates_per_step updates.
  void Observe(const Transition& t, Rng& rng) override;
  // The policy shares the online network, which is frozen from now on and
  // kept for target_action = "gpi".
  std::unique_ptr<Policy> FinishTask() override;

  // Task index, counters, w, networks, both optimizers, the proposal net,
  // finished networks (with their proposal nets) and the replay buffer
  // (format version 2).
  Status SaveState(std::ostream& out) const override;
  Status RestoreState(std::istream& in) override;

  // One update of Algorithm 1, lines 13-16, on a minibatch drawn with rng.
  // REQUIRES: inside a task; the replay buffer is not empty.
  void Update(Rng& rng);

  // a' = argmax_b max_P φ[D_P(s', b)ᵀw] [B] int64 for next_obs [B, O]: P is
  // the online network alone ("own") or the finished networks plus it
  // ("gpi"). next_obs on any device; the actions on the CPU.
  // REQUIRES: inside a task.
  torch::Tensor TargetActions(const torch::Tensor& next_obs);

  // The native engine (engine = "native"). REQUIRES: native().
  bool native() const { return native_ != nullptr; }
  const native::DsfEngine& native_engine() const;

  // REQUIRES (all but replay, updates, tasks): inside a task; the torch
  // engine.
  DsfNetwork& online() { return online_; }
  DsfNetwork& target() { return target_; }
  // Empty unless fractions == "proposed".
  FractionProposalNet proposal() const { return fractions_->proposal(); }
  const ReplayBuffer& replay() const { return replay_; }
  int64_t updates() const { return updates_; }  // in this task
  int64_t tasks() const { return tasks_; }      // BeginTask calls so far
  // Sets the Adam step size of the quantile network for the rest of the
  // task (an annealing schedule of the caller; train.lr_decay_updates > 0
  // overrides it at every update). REQUIRES: inside a task; lr > 0.
  void set_learning_rate(double lr);
  // The minibatch quantile loss of the last update.
  double last_loss() const { return last_loss_; }

 private:
  // Fresh online and target networks and Adam, then the modules of
  // `fractions` (the learner's, or the one a restore reads into).
  void MakeNetworks(FractionStrategy& fractions);
  // The parameter views and the policies of the online network.
  void CacheParams();
  // The native engine's share of BeginTask, Update, FinishTask, SaveState
  // and RestoreState (dsfdqn_native.cc).
  void NativeBeginTask();
  void NativeUpdate(Rng& rng);
  std::unique_ptr<Policy> NativeFinishTask();
  Status NativeSaveState(std::ostream& out) const;
  Status NativeRestoreState(std::istream& in);
  // SaveState's magic strings of the two engines; OK for this engine's
  // magic, an error naming the engine of the other's.
  static constexpr char kTorchStateMagic[8] = {'D', 'S', 'F', 'D',
                                               'Q', 'N', 'S', 'T'};
  static constexpr char kNativeStateMagic[8] = {'D', 'S', 'F', 'D',
                                                'Q', 'N', 'N', 'T'};
  Status CheckStateMagic(const char* magic) const;
  // The shape a saved state records and a restoring learner must have
  // (dsfdqn_state.cc): obs, actions, features, hidden, cosines, the three
  // quantile counts, the fraction kind, the proposal's hidden width.
  std::array<int32_t, 10> StateShape() const;

  DsfdqnConfig config_;
  const RiskOperator& risk_;
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  double gamma_;
  DsfLossKind loss_kind_;
  torch::Device device_ = torch::kCPU;  // the torch engine's (config.device)
  std::unique_ptr<FractionStrategy> fractions_;

  ReplayBuffer replay_;
  ReplayBuffer::Batch batch_;

  // The task.
  bool in_task_ = false;
  int64_t tasks_ = 0;
  int64_t updates_ = 0;
  int64_t steps_ = 0;  // transitions observed over the learner's life
  double last_loss_ = 0.0;
  std::vector<double> w_;   // [D]
  torch::Tensor w_tensor_;  // [D] float
  DsfNetwork online_{nullptr};
  DsfNetwork target_{nullptr};
  DsfNetParams online_params_;
  DsfNetParams target_params_;
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<DsfNetPolicy> current_;
  // The strategy's acting view of online_ (IQN: the same network as
  // current_, its own fractions); null otherwise and outside a task.
  std::unique_ptr<DsfNetPolicy> acting_;

  // TargetActions with the online network's embedding of next_obs and its
  // evaluation fractions there, computed by the caller, which needs them
  // again for the target fractions. No gradient.
  torch::Tensor TargetActions(const torch::Tensor& next_obs,
                              const torch::Tensor& online_embedding,
                              const ProposedFractions& online_fractions);

  // engine = "native": the operator at the K midpoints (the target
  // action's values), the engine (null for torch), the current and IQN
  // acting policies, the finished networks' parameters and (FQF) their
  // proposals' (the GPI target set views them when target_action = "gpi"),
  // per-sample losses, w in float.
  std::unique_ptr<BinWeightCache> native_eval_risk_;
  std::unique_ptr<native::DsfEngine> native_;
  std::unique_ptr<NativeDsfPolicy> native_current_;
  std::unique_ptr<NativeDsfPolicy> native_acting_;
  std::vector<std::shared_ptr<const std::vector<float>>> native_finished_;
  std::vector<std::span<const float>> native_library_;
  std::vector<std::shared_ptr<const std::vector<float>>>
      native_finished_proposals_;
  std::vector<std::span<const float>> native_library_proposals_;
  std::vector<float> native_sample_loss_;
  std::vector<float> w_float_;

  // Finished networks and their tasks, for target_action = "gpi" (their
  // proposal nets, for "proposed", are kept by fractions_).
  std::vector<DsfNetwork> finished_;
  std::vector<DsfNetParams> finished_params_;
  std::vector<std::vector<double>> finished_w_;
};

// Between the engines (agents/native_dsf_policy.h): the DsfNetwork of `shape`
// holding native parameters `params` (dsf_net.h's layout: the tensors of its
// parameters() in order), and back. Building the network leaves libtorch's
// global generator as it was. REQUIRES: params.size() == shape.NumParams() (and
// the network's shape).
DsfNetwork DsfNetworkFromNative(const native::DsfShape& shape,
                                std::span<const float> params);
void CopyDsfToNative(const DsfNetworkImpl& network, std::span<float> params);
// The same for an FQF proposal net (nn/native/fraction_proposal.h's
// layout: the tensors of FractionProposalNetImpl's parameters() in order).
// REQUIRES: params.size() == shape.NumParams() (and the net's shape).
FractionProposalNet FractionProposalNetFromNative(
    const native::ProposalShape& shape, std::span<const float> params);
void CopyProposalToNative(const FractionProposalNetImpl& net,
                          std::span<float> params);

}  // namespace dsf

#endif  // DSF_AGENTS_DSFDQN_H_
