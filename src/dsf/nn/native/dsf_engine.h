// The native DSFDQN update (docs/design.md §5.2, §10): what DsfdqnLearner's
// libtorch update does (agents/dsfdqn.cc, dsfdqn_fractions.cc), on buffers
// allocated once, with direct sgemm calls and fused loops.
//
// One update on a minibatch of B transitions (s, a, φ, s', terminated,
// importance weight):
//   τ̂   [B, N]  the N midpoints (2k+1)/2N (fixed), or B·N draws U(0,1) of
//               the update's rng in memory order (sampled);
//   a'  [B]     argmax_b max_P φ[D_P(s', b)ᵀw] over the library networks
//               and the online one, each at the K midpoints under the risk
//               operator (ActionRiskValues), lowest action among ties; the
//               library networks stacked (dsf_stack.h: one torso product,
//               their midpoints' τ-embeddings kept while their values stay
//               the same);
//   τ'  [B, M]  the M midpoints, or B·M draws after τ̂'s (sampled);
//   y   [B, M, D] = φ + γ(1 − terminated) D_target,τ'(s', a');
//   loss = (1/B) Σ_b weight_b L_b, L_b the quantile loss of `loss` between
//          D_τ̂(s, a) and y with masses 1/M (nn/native/dsf_td_loss.h);
// then the gradient through the online network, clipping by global norm,
// Adam at the scheduled step size, and the target update (Polyak every
// update, or a hard copy every target_every updates).
//
// Proposed fractions (FQF, nn/native/fraction_proposal.h): τ̂ is the online
// proposal for s (from its torso embedding), τ' and the masses the online
// proposal for s' (M = N), and every network's values for a' are taken at
// its own proposal for s' (RiskValuesAt: the quantiles there, each feature
// sorted, scalarized, then the operator at that row's edges); the proposal
// is trained by the fraction loss (the online network's Dᵀw at the
// interior edges and at τ̂, the taken action, no gradient) with its own
// Adam, stepped after the quantile network's.
//
// The online torso runs once on [s; s'] stacked; D(s, a) and D_target(s',
// a') compute only the D head rows of the chosen action. No heap
// allocation after the constructor (dsf_engine_allocation_test.cc) but
// when the library's values change (the first update with a new
// library: its stack).
#ifndef DSF_NN_NATIVE_DSF_ENGINE_H_
#define DSF_NN_NATIVE_DSF_ENGINE_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/native/dsf_stack.h"
#include "dsf/nn/native/dsf_td_loss.h"
#include "dsf/nn/native/fraction_proposal.h"
#include "dsf/nn/native/optim.h"
#include "dsf/risk/bin_weight_cache.h"

namespace dsf::native {

// Everything one DSFDQN update needs to know (DsfdqnConfig and EnvSpec).
struct DsfEngineSettings {
  int obs_dim = 1;            // O
  int num_actions = 1;        // A
  int feature_dim = 1;        // D
  int hidden = 256;           // H
  int num_cosines = 64;       // C
  int batch_size = 256;       // B
  int num_quantiles = 32;     // N, training fractions per sample
  int target_quantiles = 32;  // M, target fractions per sample
  int eval_quantiles = 32;    // K, midpoints of the target action's values
  bool sampled = true;        // τ̂, τ' ~ U(0,1) (IQN); false: midpoints
  bool proposed = false;      // FQF (overrides sampled); M = K = N
  int proposal_hidden = 128;  // its two hidden layers
  double proposal_lr = 1e-5;  // its own Adam step size
  double entropy_coef = 0.0;  // the entropy bonus's weight
  DsfTdLossKind loss = DsfTdLossKind::kBoth;
  double kappa = 1.0;  // Huber threshold κ; 0 = pinball loss
  double gamma = 0.9;
  double lr = 1e-3;              // Adam step size at the start of the schedule
  double lr_end = 1e-4;          // after lr_decay_updates updates
  int64_t lr_decay_updates = 0;  // linear decay length; 0 = constant lr
  double grad_clip = 0.0;        // largest global L2 norm; 0 = none
  bool polyak = false;           // Polyak target averaging, else hard copies
  double polyak_rate = 0.005;
  int64_t target_every = 500;  // hard: updates between target copies
  AdamSettings adam;
};

// Views of a minibatch (ReplayBuffer::Batch's arrays), B rows.
struct DsfBatch {
  std::span<const float> obs;         // [B·O]
  std::span<const int64_t> action;    // [B] in [0, A)
  std::span<const float> phi;         // [B·D]
  std::span<const float> next_obs;    // [B·O]
  std::span<const float> terminated;  // [B] 1 = no bootstrap
  std::span<const float> weights;     // [B] importance weights
};

// φ[D(s, b)ᵀw] of one network for `states` states from their features h
// [states·K, H] at the K midpoints of `risk` (ActionRiskValues of
// agents/dsfdqn.h): with equal bin weights of a linear operator, the head
// scalarized with w on the mean of h over K; otherwise every action's
// quantiles, each feature's K sorted along τ, scalarized with w, then the
// operator. Writes values [states, A]; scratch as DsfRiskValuesScratch.
class DsfRiskValues {
 public:
  // REQUIRES: risk.size() == K; risk outlives this.
  DsfRiskValues(const DsfShape& shape, const BinWeightCache& risk,
                int max_states);
  void Compute(std::span<const float> params, const float* h, int states,
               std::span<const float> w, float* values);
  bool uniform() const { return uniform_; }
  const BinWeightCache& risk() const { return risk_; }

 private:
  DsfShape shape_;
  const BinWeightCache& risk_;
  int k_;
  bool uniform_;
  std::vector<float> weights_;   // [K] bin weights in float
  std::vector<float> mean_h_;    // [B, H]
  std::vector<float> w_weight_;  // [A, H]
  std::vector<float> w_bias_;    // [A]
  std::vector<float> q_;         // [B·K, A·D]
  std::vector<float> column_;    // [K] one feature's quantiles
  std::vector<float> z_;         // [K]
  std::vector<double> z64_;      // [K]
};

class DsfEngine {
 public:
  // Allocates everything. REQUIRES: every size >= 1, gamma in [0, 1],
  // kappa >= 0, target_every >= 1, eval_risk.size() == eval_quantiles (the
  // operator at the K midpoints); eval_risk outlives the engine.
  DsfEngine(const DsfEngineSettings& settings, const BinWeightCache& eval_risk);

  // A fresh task: online parameters drawn from rng (InitDsfNet), the target
  // a copy, a fresh Adam, no updates; proposed: then a fresh proposal from
  // rng and its fresh Adam.
  void Reset(Rng& rng);

  // ComputeGradient, then Step. Returns the minibatch loss.
  double Update(const DsfBatch& batch, std::span<const float> w,
                std::span<const std::span<const float>> library, Rng& rng,
                std::span<float> sample_loss,
                std::span<const std::span<const float>> library_proposals = {});

  // The fractions (sampled: drawn from rng), a', y, the loss, the
  // per-sample losses sample_loss [B] and the gradient into grad().
  // `library`: parameters of finished networks of this shape, for the GPI
  // target action (empty: the online network's own); proposed: with
  // `library_proposals`, their proposals' parameters, one each.
  // REQUIRES: batch of B rows; w [D]; each library entry NumParams() long.
  double ComputeGradient(
      const DsfBatch& batch, std::span<const float> w,
      std::span<const std::span<const float>> library, Rng& rng,
      std::span<float> sample_loss,
      std::span<const std::span<const float>> library_proposals = {});

  // Clips grad() (grad_clip > 0), an Adam step at the scheduled step size
  // for the update after updates() updates, counts the update and updates
  // the target network.
  void Step();

  // The step size for a constant schedule (lr_decay_updates = 0), as
  // DsfdqnLearner::set_learning_rate. REQUIRES: lr > 0.
  void set_lr(double lr);

  const DsfEngineSettings& settings() const { return settings_; }
  const DsfShape& shape() const { return shape_; }
  std::span<float> online() { return online_; }
  std::span<const float> online() const { return online_; }
  std::span<float> target() { return target_; }
  std::span<const float> target() const { return target_; }
  std::span<float> grad() { return grad_; }
  std::span<const float> grad() const { return grad_; }
  AdamState& adam() { return adam_; }
  const AdamState& adam() const { return adam_; }
  // The online proposal (proposed fractions). REQUIRES: settings().proposed.
  FractionProposal& proposal();
  const FractionProposal& proposal() const;
  int64_t updates() const { return updates_; }
  void set_updates(int64_t updates) { updates_ = updates; }
  // What the last ComputeGradient used: τ̂ [B·N], τ' [B·M], a' [B], y
  // [B·M·D], D(s, a) [B·N·D].
  std::span<const float> tau_hat() const { return tau_hat_; }
  std::span<const float> target_tau() const { return target_tau_; }
  std::span<const int64_t> next_action() const { return next_action_; }
  std::span<const float> td_target() const { return y_; }
  std::span<const float> prediction() const { return pred_; }

 private:
  // values [B, A] of `params` at s' (torso embedding e [B, H]).
  void Values(std::span<const float> params, const float* e,
              std::span<const float> w, float* values);
  // The same at each row's own proposed fractions `at` (RiskValuesAt).
  void ValuesAt(std::span<const float> params, const float* e,
                const ProposalOutput& at, std::span<const float> w,
                float* values);

  DsfEngineSettings settings_;
  DsfShape shape_;
  DsfTdLossShape loss_shape_;
  std::vector<float> online_, target_, grad_;  // [P]
  AdamState adam_;
  int64_t updates_ = 0;

  std::vector<float> x2_;      // [2B, O] s then s'
  std::vector<float> e2_;      // [2B, H] online torso of s, s'
  std::vector<float> e_side_;  // [B, H] library and target torsos of s'
  // The library networks of the last update, stacked (not proposed):
  // restacked, allocating, only when their values change.
  DsfStack library_stack_;
  DsfActivations train_acts_;  // B·N rows at τ̂
  DsfActivations side_acts_;   // B·max(K, M) rows
  DsfBackwardScratch backward_;
  DsfRiskValues risk_values_;
  std::vector<float> eval_tau_;       // [B·K] midpoints
  std::vector<float> tau_hat_;        // [B·N]
  std::vector<float> target_tau_;     // [B·M]
  std::vector<float> mass_;           // [B·M] 1/M
  std::vector<float> values_;         // [B, A]
  std::vector<float> values_other_;   // [B, A]
  std::vector<int64_t> next_action_;  // [B]
  std::vector<float> next_q_;         // [B·M·D]
  std::vector<float> y_;              // [B·M·D]
  std::vector<float> pred_;           // [B·N·D]
  std::vector<float> g_;              // [B·N·D]
  std::vector<float> loss_scratch_;
  // proposed only
  std::unique_ptr<FractionProposal> proposal_;
  std::unique_ptr<ProposalOutput> next_out_;  // the online proposal for s'
  std::unique_ptr<ProposalOutput> side_out_;  // a finished one's for s'
  std::vector<float> q_all_;                  // [B·N, A·D]
  std::vector<double> edges64_;               // [N+1]
  std::vector<double> mids64_;                // [N]
  std::vector<double> c64_;                   // [N]
  std::vector<float> c_;                      // [N]
  std::vector<float> column_;                 // [N]
  std::vector<float> z_;                      // [N]
  std::vector<double> z64_;                   // [N]
  std::vector<float> edge_q_;                 // [B·(N−1)·D]
  std::vector<float> z_edges_;                // [B·(N−1)]
  std::vector<float> z_hat_;                  // [B·N]
  std::vector<float> d_interior_;             // [B·(N−1)]
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_DSF_ENGINE_H_
