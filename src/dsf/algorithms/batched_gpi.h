// Batched (D)GPI over a library of network policies (docs/design.md §7):
// the P policies are evaluated for a batch of B observations in one stacked
// forward (nn/stacked_networks.h) instead of P·B separate ones.
//
// The evaluator keeps the stacked parameters of the last library it saw and
// copies a policy's parameters again only when its slot's pointer or
// version() changed (deep_policy.h: the owner bumps version() after every
// update, so the policy being learned is re-copied, the frozen members are
// not). Values are what GpiEvaluator computes one policy at a time:
//   SF   ψ_i(s, a)ᵀw;
//   DSF  φ[D_i(s, a)ᵀw] on each feature's K quantiles sorted along τ, at
//        the policies' K evaluation midpoints, through the operator's bin
//        weights (BinWeightCache) — mean-variance exactly, on the scalarized
//        quantiles (docs/design.md §6). A library of FQF policies
//        (Policy::FractionsDependOnState) is evaluated at each policy's
//        proposal for each observation: one stacked torso, P proposal-net
//        forwards on its slots (each a small MLP at batch B), then one
//        stacked τ-embedding and head at the P·B proposals, with the
//        operator applied at each (policy, observation)'s own fractions.
// The stack lives on the CPU: Sync copies the parameters from wherever a
// policy's network lives (a learner's learner.<kind>.device); FQF proposal
// nets run where they are, on the CPU's embeddings moved there.
// The network output is float; the sort, the scalarization and the risk
// value run in double on it exactly as the per-policy path does, so the two
// differ only by the float rounding of the forwards (tested to 1e-5). Ties
// as GpiArgmax: lowest action, then lowest policy.
#ifndef DSF_ALGORITHMS_BATCHED_GPI_H_
#define DSF_ALGORITHMS_BATCHED_GPI_H_

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/nn/stacked_networks.h"
#include "dsf/risk/bin_weight_cache.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

// φ[D(s, a)ᵀw] for a block of float quantiles q [P, B, K, A, D] (row-major,
// unsorted along K) into values [B, P, A]: each (p, b, a, feature) column
// of K is sorted in double, scalarized with w, and evaluated by `weights`
// (whose K must match). scratch is resized to K·D + K and reused.
void DgpiValues(const float* q, int num_policies, int batch, int k,
                int num_actions, int d, std::span<const double> w,
                const BinWeightCache& weights, std::vector<double>& scratch,
                std::span<double> values);

// DgpiValues with the fractions of each (p, b) block: edges tau
// [P, B, K+1] and points tau_hat [P, B, K] (row-major, double), the
// operator evaluated at them (RiskOperator::Evaluate) instead of through
// cached bin weights.
void DgpiValuesAt(const float* q, int num_policies, int batch, int k,
                  int num_actions, int d, std::span<const double> w,
                  const RiskOperator& risk, std::span<const double> tau,
                  std::span<const double> tau_hat, std::vector<double>& scratch,
                  std::span<double> values);

// ψ(s, a)ᵀw for float ψ [P, B, A, D] into values [B, P, A], in double.
void GpiValues(const float* psi, int num_policies, int batch, int num_actions,
               int d, std::span<const double> w, std::span<double> values);

class BatchedGpiEvaluator {
 public:
  BatchedGpiEvaluator();
  ~BatchedGpiEvaluator();
  BatchedGpiEvaluator(BatchedGpiEvaluator&&) noexcept;
  BatchedGpiEvaluator& operator=(BatchedGpiEvaluator&&) noexcept;

  // Whether `policies` can be evaluated here: non-empty and either all
  // kSfNet of one architecture, or all kDsfNet of one architecture and one
  // K, none at resampled fractions (DsfNetPolicy::at_midpoints()), and
  // either all or none with an FQF proposal net. When true, the cached
  // parameters are brought up to date (only the changed slots are copied;
  // proposal nets are run in place, not copied). A change of P or of kind
  // rebuilds the stack.
  // REQUIRES: a policy that was cached and destroyed is not replaced by
  // another at the same address with the same version() while this
  // evaluator lives (libraries only grow; evaluators live per task).
  bool Sync(std::span<const Policy* const> policies);

  // (D)GPI for each row of obs [B, obs_dim] (float) into out [B].
  // REQUIRES: Sync(policies); w [D], w >= 0 for DSF policies under a
  // non-linear operator (as RiskValue).
  void Choose(std::span<const Policy* const> policies, const torch::Tensor& obs,
              std::span<const double> w, const RiskOperator& risk,
              std::span<GpiChoice> out);

  // One observation.
  GpiChoice Choose(std::span<const Policy* const> policies,
                   const Observation& s, std::span<const double> w,
                   const RiskOperator& risk);

  // The value of every (policy, action) at one observation into out [P*A]
  // (row-major: policy, action), each row what GpiEvaluator::ActionValues
  // returns for that policy. REQUIRES: Sync(policies).
  void ActionValues(std::span<const Policy* const> policies,
                    const Observation& s, std::span<const double> w,
                    const RiskOperator& risk, std::span<double> out);

  // Parameter copies made so far (slots refreshed), for tests and logs.
  int64_t refreshes() const { return refreshes_; }

 private:
  struct Slot {
    const Policy* policy = nullptr;  // nullptr: not filled
    uint64_t version = 0;
  };

  // values_ [B, P, A] for obs [B, obs_dim]. REQUIRES: Sync(policies) true.
  void Evaluate(std::span<const Policy* const> policies,
                const torch::Tensor& obs, std::span<const double> w,
                const RiskOperator& risk);
  const BinWeightCache& WeightsFor(const RiskOperator& risk,
                                   const Fractions& fractions);

  PolicyKind kind_ = PolicyKind::kOther;
  std::vector<Slot> slots_;  // [P]
  std::unique_ptr<StackedSfNetworks> sf_;
  std::unique_ptr<StackedDsfNetworks> dsf_;
  int eval_quantiles_ = 0;            // K of the DSF slots
  bool proposed_ = false;             // the DSF slots have FQF proposal nets
  torch::Tensor slot_tau_hat_;        // [P, B, K] proposals (proposed_)
  std::vector<double> slot_tau_;      // [P, B, K+1] their edges
  std::vector<double> slot_tau_mid_;  // [P, B, K] their midpoints
  torch::Tensor eval_tau_;            // [1, K] shared evaluation midpoints
  torch::Tensor tau_embed_;           // [P, 1, K, H], valid while !tau_stale_
  bool tau_stale_ = true;             // a slot changed since tau_embed_
  int64_t refreshes_ = 0;
  std::vector<double> values_;   // [B, P, A]
  std::vector<double> scratch_;  // [K*D + K]
  std::vector<BinWeightCache> weights_;
};

}  // namespace dsf

#endif  // DSF_ALGORITHMS_BATCHED_GPI_H_
