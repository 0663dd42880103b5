// SFDQN (Barreto et al. 2017; docs/design.md §5.1): successor features ψ(s, a)
// learned by a network with a target network, the vector TD target
// y = φ + γ(1 − terminated) ψ_target(s', a') and a Huber loss per feature,
// optimized with Adam, from a replay buffer shared by the whole library.
//
// The math of one update is free functions (SfTargetAction, SfTdTarget,
// SfTdLoss) over networks and minibatch tensors; SfdqnLearner is the
// stateful shell: replay, networks, optimizer, counters.
#ifndef DSF_AGENTS_SFDQN_H_
#define DSF_AGENTS_SFDQN_H_

#include <torch/torch.h>

#include <cstdint>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/learner.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/agents/sfdqn_config.h"
#include "dsf/nn/native/sf_engine.h"
#include "dsf/nn/networks.h"

namespace dsf {

// ψ(s, ·)ᵀw [B, A] with the output layer scalarized first (docs/design.md §10):
// its A·D rows are contracted with w into A rows before the matmul, so the
// last layer costs H·A instead of H·A·D per state. Equal to
// (network(obs) · w).sum(-1) up to float rounding. No gradient.
// REQUIRES: obs [B, O] float, w [D] float.
torch::Tensor ScalarizedPsi(const SfNetwork& network, const torch::Tensor& obs,
                            const torch::Tensor& w);

// a' = argmax_b max_i ψ_i(s', b)ᵀw over `networks` (one network: its greedy
// action, Algorithm 1 line 15; several: the GPI action of Eq. 2), lowest
// action among ties. No gradient.
// REQUIRES: networks non-empty; next_obs [B, O], w [D] float.
// Returns [B] int64.
torch::Tensor SfTargetAction(std::span<const SfNetwork> networks,
                             const torch::Tensor& next_obs,
                             const torch::Tensor& w);

// The vector TD target y = φ + γ(1 − terminated) ψ_target(s', a')
// (docs/design.md §5.1). No gradient.
// REQUIRES: next_obs [B, O], phi [B, D], terminated [B] float (1 = no
// bootstrap); next_action [B] int64 in [0, A). Returns [B, D].
torch::Tensor SfTdTarget(const SfNetwork& target, const torch::Tensor& next_obs,
                         const torch::Tensor& next_action,
                         const torch::Tensor& phi,
                         const torch::Tensor& terminated, double gamma);

struct SfLoss {
  torch::Tensor loss;    // [] Σ_i (1/B) Σ_b weight_b · Huber_κ(δ_bi)
  torch::Tensor td_abs;  // [B] Σ_i |δ_bi| (detached), the new priorities
};

// Huber loss per feature of δ = ψ_online(s, a) − y, summed over features,
// weighted by the importance weights and averaged over the batch. Huber_κ(x)
// = x²/2 for |x| <= κ, κ(|x| − κ/2) beyond; κ = 0 means x²/2 everywhere
// (the κ → ∞ limit, so the gradient is δ). Gradients flow into `online`.
// REQUIRES: obs [B, O], target [B, D], weights [B] float; action [B] int64;
// huber >= 0.
SfLoss SfTdLoss(const SfNetwork& online, const torch::Tensor& obs,
                const torch::Tensor& action, const torch::Tensor& target,
                const torch::Tensor& weights, double huber);

// User-facing checks of an SFDQN config beyond field ranges: its device
// (CheckTorchDevice of agents/deep_training.h: a known value, the torch
// engine for a device other than the CPU, a CUDA device libtorch can use).
Status ValidateSfdqnConfig(const SfdqnConfig& config);

// The SFDQN learner. Each task gets a fresh online network (seeded from
// (config.train.seed, task index)), its target copy and a fresh Adam; the
// replay buffer lives as long as the learner and is shared by every task
// (docs/design.md §5.2). Observe stores the transition and, once the buffer
// holds learning_starts transitions, runs updates_per_step updates on
// minibatches drawn with the caller's Rng.
//
// Policies: Current() is an SfNetPolicy sharing the online network (marked
// changed after every update); FinishTask hands it over, and with
// target_action = "gpi" the learner keeps sharing the finished networks to
// compute GPI target actions in later tasks.
//
// With engine = "native" (docs/design.md §5.1, §10) the networks, the
// update and acting live in a native::SfEngine (nn/native/sf_engine.h):
// the same update without libtorch, each task's network drawn from an Rng
// seeded from (config.train.seed, task index). Current() is then a
// NativeSfPolicy viewing the engine's online parameters, FinishTask gives
// it a copy of them (kept for GPI targets with "gpi"), and online() and
// target() are refused (native_engine() holds the parameters). Its state
// (SaveState) has a format of its own; its policy files are those of the
// torch engine.
//
// With the torch engine on config.device (docs/design.md §9) the networks
// (made on the CPU from the task's seed, then moved, so every device starts
// from the same weights), Adam's moments, w and each minibatch live there;
// priorities, policies' ψ and the state come back to the CPU, and the state
// is written from CPU copies (WriteModule), readable on any device.
class SfdqnLearner final : public Learner {
 public:
  // REQUIRES: ValidateFields(config) and ValidateSfdqnConfig(config) are
  // OK; spec.obs_dim, num_actions, feature_dim >= 1.
  SfdqnLearner(const SfdqnConfig& config, const EnvSpec& spec);

  void BeginTask(std::span<const double> w) override;
  const Policy& Current() const override;
  void Observe(const Transition& t, Rng& rng) override;
  std::unique_ptr<Policy> FinishTask() override;

  // Writes (versioned): the shape and config dimensions, the task index,
  // counters, whether a task is in progress and then its w, online and
  // target networks and Adam state, the finished networks kept for GPI
  // targets, and the replay buffer (the native engine: the same, its
  // networks and Adam moments as raw float32 arrays).
  Status SaveState(std::ostream& out) const override;
  // Restores what SaveState wrote into a learner made from the same config
  // and spec. Errors: a stream that is not an SFDQN state, a state of the
  // other engine, another format version, a state of another shape (obs,
  // actions, features, hidden width or depth, target action or replay
  // settings), truncated data. On error the learner is as freshly made (no
  // task, empty buffer). libtorch's global generator is left as it was.
  Status RestoreState(std::istream& in) override;

  // One gradient update on a minibatch drawn with rng (what Observe runs
  // after learning_starts). REQUIRES: inside a task; replay non-empty.
  void Update(Rng& rng);

  const ReplayBuffer& replay() const { return replay_; }
  // Tasks begun so far (the index of the current task is task_index() − 1).
  int64_t task_index() const { return task_index_; }
  // Gradient updates in the current task.
  int64_t updates() const { return updates_; }
  // Online and target networks of the current task. REQUIRES: inside a
  // task; the torch engine.
  const SfNetwork& online() const;
  const SfNetwork& target() const;
  // The native engine (its online and target parameters, Adam state).
  // REQUIRES: engine = "native".
  bool native() const { return native_ != nullptr; }
  const native::SfEngine& native_engine() const;

 private:
  bool InTask() const {
    return current_ != nullptr || native_current_ != nullptr;
  }
  // The native engine's share of BeginTask, Update, FinishTask, SaveState,
  // RestoreState and Clear (sfdqn_native.cc).
  void NativeBeginTask();
  void NativeUpdate(Rng& rng);
  std::unique_ptr<Policy> NativeFinishTask();
  Status NativeSaveState(std::ostream& out) const;
  Status NativeRestoreState(std::istream& in);
  void NativeClear();
  // SaveState's magic strings of the two engines.
  static constexpr char kTorchStateMagic[8] = {'D', 'S', 'F', 'S',
                                               'F', 'D', 'Q', 'N'};
  static constexpr char kNativeStateMagic[8] = {'D', 'S', 'F', 'S',
                                                'F', 'N', 'A', 'T'};
  // OK for this engine's magic string; an error that names the engine of
  // the other's, or says it is no SFDQN state.
  Status CheckStateMagic(const char (&magic)[8]) const;
  // Refuses a state header (shape, counters; SaveState's i64 × 8) that
  // does not fit this learner.
  Status CheckStateHeader(std::span<const int64_t, 8> header) const;
  // Online and target networks, Adam and the current policy for w_.
  void MakeTaskModules();
  // Back to the state of a freshly made learner.
  void Clear();

  SfdqnConfig config_;
  int obs_dim_;
  int num_actions_;
  int feature_dim_;
  double gamma_;
  bool gpi_target_;  // target_action == "gpi"
  torch::Device device_;  // the torch engine's (config.device)

  ReplayBuffer replay_;
  ReplayBuffer::Batch batch_;      // reused by every update
  std::vector<float> priorities_;  // [B] scratch for UpdatePriorities

  int64_t task_index_ = 0;
  int64_t updates_ = 0;
  std::vector<double> w_;   // [D]
  torch::Tensor w_tensor_;  // [D] float
  SfNetwork online_{nullptr};
  SfNetwork target_{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer_;
  std::unique_ptr<SfNetPolicy> current_;
  // GPI target set: the finished networks ("gpi" only), then online_.
  std::vector<SfNetwork> gpi_networks_;

  // engine = "native": the engine (null for torch), the current policy,
  // the finished networks' parameters ("gpi" only), views of them for the
  // engine, and w in float.
  std::unique_ptr<native::SfEngine> native_;
  std::unique_ptr<NativeSfPolicy> native_current_;
  std::vector<std::shared_ptr<const std::vector<float>>> native_finished_;
  std::vector<std::span<const float>> native_library_;
  std::vector<float> w_float_;  // [D]
};

}  // namespace dsf

#endif  // DSF_AGENTS_SFDQN_H_
