// Policies of the deep learners (docs/design.md §5.1, §5.2): a network and the
// task it was trained for.
//
// A policy either owns a frozen network (a finished library member) or
// shares the learner's online network while that task is being learned. The
// owner calls MarkChanged() after every change of the parameters, so that a
// batched library evaluator (algorithms/batched_gpi.h) knows when to copy
// them again; version() is that change count.
//
// These per-observation methods run one forward of batch 1 (no gradient);
// a library of them is evaluated in one batched call by GpiEvaluator.
//
// The network may live on any device (a learner's torch engine on
// learner.<kind>.device, docs/design.md §9): the observation goes there and
// the values come back to the CPU. device() is the network's device when
// the policy was made; a policy read from a file is on the CPU.
#ifndef DSF_AGENTS_DEEP_POLICY_H_
#define DSF_AGENTS_DEEP_POLICY_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/distributional/fractions.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/networks.h"

namespace dsf {

class PolicyReader;  // agents/policy_io.h

// Observation x as a [1, obs_dim] float tensor viewing obs.x (no copy; valid
// while obs lives and is not resized).
torch::Tensor ObservationTensor(const Observation& obs);

// SFDQN policy: ψ(s, ·) = network(s) [A, D].
class SfNetPolicy final : public Policy {
 public:
  SfNetPolicy(SfNetwork network, std::vector<double> task);

  PolicyKind Kind() const override { return PolicyKind::kSfNet; }
  int NumActions() const override { return network_->num_actions(); }
  int FeatureDim() const override { return network_->feature_dim(); }
  int ObsDim() const override { return network_->obs_dim(); }
  int NumQuantiles() const override { return 0; }
  std::span<const double> Task() const override { return task_; }
  void Psi(const Observation& s, std::span<double> out) const override;
  // An SF policy has no quantiles: both abort.
  void Quantiles(const Observation& s, std::span<double> out) const override;
  const Fractions& EvalFractions() const override;

  // Policy file kind 3 (agents/policy_io.h): u64 × 5 O, A, D, hidden,
  // hidden_layers; f64 × D task w; the network's parameters and buffers as
  // one length-prefixed libtorch archive (WriteModule), float32 bit for bit.
  static constexpr uint32_t kFileKind = 3;
  uint32_t FileKind() const override { return kFileKind; }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);

  const SfNetwork& network() const { return network_; }
  torch::Device device() const { return device_; }
  uint64_t version() const { return version_; }
  void MarkChanged() { ++version_; }

 private:
  SfNetwork network_;  // forward is non-const in libtorch; guarded by NoGrad
  torch::Device device_;  // network_'s
  std::vector<double> task_;
  uint64_t version_ = 0;
};

// The SfNetwork of `shape` (an MLP obs → H → ... → A·D) holding native
// parameters `params` (nn/native/mlp.h's layout: the tensors of SfNetwork's
// parameters() in order), and back. Building the network leaves libtorch's
// global generator as it was. REQUIRES: shape.out == num_actions · D;
// params.size() == shape.NumParams() (and the network of that shape).
SfNetwork SfNetworkFromNative(const native::MlpShape& shape, int num_actions,
                              std::span<const float> params);
void CopyToNative(const SfNetworkImpl& network, std::span<float> params);

// SFDQN policy of the native engine (learner.sfdqn.engine = "native";
// docs/design.md §5.1): ψ(s, ·) [A, D] from native parameters, one batch-1
// forward on buffers allocated once (nn/native/mlp.h). While its task is
// learned it views the learner's online parameters; FinishTask gives it
// its own copy (Own). The batched library evaluator stacks libtorch
// networks, so this policy is kOther to it; GpiEvaluator stacks a library
// of these natively instead (algorithms/gpi.h). Psi
// reuses one scratch buffer: not thread-safe (as the learner).
class NativeSfPolicy final : public Policy {
 public:
  // REQUIRES: shape.out == num_actions · task.size(); params.size() ==
  // shape.NumParams(); params outlive the policy until Own is called.
  NativeSfPolicy(const native::MlpShape& shape, int num_actions,
                 std::span<const float> params, std::vector<double> task);

  // From now on reads `params`, which the policy keeps alive.
  // REQUIRES: params->size() == shape().NumParams().
  void Own(std::shared_ptr<const std::vector<float>> params);

  int NumActions() const override { return num_actions_; }
  int FeatureDim() const override { return static_cast<int>(task_.size()); }
  int ObsDim() const override { return shape_.in; }
  int NumQuantiles() const override { return 0; }
  std::span<const double> Task() const override { return task_; }
  void Psi(const Observation& s, std::span<double> out) const override;
  // An SF policy has no quantiles: both abort.
  void Quantiles(const Observation& s, std::span<double> out) const override;
  const Fractions& EvalFractions() const override;

  // Policy file kind 6 (agents/policy_io.h): the body of kind 3, byte for
  // byte what an SfNetPolicy with these parameters writes (the libtorch
  // archive included); only the tag differs, so that a file reads back as
  // the engine's own policy class and a resumed or re-evaluated library
  // computes exactly what the running one did. Every reader takes both
  // kinds; a kind 6 file becomes kind 3 by rewriting the tag.
  static constexpr uint32_t kFileKind = 6;
  uint32_t FileKind() const override { return kFileKind; }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);

  const native::MlpShape& shape() const { return shape_; }
  std::span<const float> params() const { return params_; }
  // Whether it reads its own copy (Own), frozen, rather than a view of
  // parameters that its owner may change.
  bool owns_params() const { return owned_ != nullptr; }

 private:
  native::MlpShape shape_;
  int num_actions_;
  std::span<const float> params_;
  std::shared_ptr<const std::vector<float>> owned_;  // null while viewing
  std::vector<double> task_;
  mutable std::vector<float> scratch_;  // [2H]
  mutable std::vector<float> out_;      // [A·D]
};

// DSFDQN policy: D_τ(s, ·) = network(s, τ) [A, D], evaluated
// deterministically (docs/design.md §7) at
//   - the K fixed midpoints τ̂_k = (2k+1)/2K for fixed (QR-DQN) and sampled
//     (IQN) training fractions, or
//   - the fractions its FQF proposal net gives for s, for proposed training
//     fractions: the network was trained only there, and FQF's value is
//     Σ_k (τ_{k+1} − τ_k) D(τ̂_k) at them (Yang et al. 2019). Measured on
//     the DSFDQN acceptance MDP, the midpoints instead underestimate ψ of
//     such a network by up to 6.1% of the ψ range, its own fractions by 4.0%.
//
// The one exception is the IQN learner's acting view (DsfdqnLearner::
// ActingPolicy): a second policy on the online network whose fractions are
// redrawn by ResampleFractions before every greedy training action
// (docs/design.md §5.2: fresh samples "each update and each action"). Library
// members and Current() are never resampled.
class DsfNetPolicy final : public Policy {
 public:
  // At K = eval_quantiles midpoints. REQUIRES: eval_quantiles >= 1.
  DsfNetPolicy(DsfNetwork network, std::vector<double> task,
               int eval_quantiles);
  // At the fractions `proposal` gives for each state (K = its
  // num_fractions()); proposal reads network's torso embedding.
  // REQUIRES: proposal->embedding_dim() == network->hidden().
  DsfNetPolicy(DsfNetwork network, std::vector<double> task,
               FractionProposalNet proposal);

  PolicyKind Kind() const override { return PolicyKind::kDsfNet; }
  int NumActions() const override { return network_->num_actions(); }
  int FeatureDim() const override { return network_->feature_dim(); }
  int ObsDim() const override { return network_->obs_dim(); }
  int NumQuantiles() const override { return eval_.size(); }
  std::span<const double> Task() const override { return task_; }
  // The mean of D(s, a): Σ_k (τ_{k+1} − τ_k) D(τ̂_k), the average of the K
  // quantiles at the midpoints.
  void Psi(const Observation& s, std::span<double> out) const override;
  // [A*K*D], each feature's K quantiles sorted along τ (monotone
  // rearrangement, docs/design.md §6).
  void Quantiles(const Observation& s, std::span<double> out) const override;
  // REQUIRES: !FractionsDependOnState() (a proposal policy has none).
  const Fractions& EvalFractions() const override;
  bool FractionsDependOnState() const override { return !proposal_.is_empty(); }
  bool FractionsVary() const override {
    return FractionsDependOnState() || !at_midpoints_;
  }
  void QuantilesAt(const Observation& s, std::span<double> out,
                   Fractions* fractions) const override;

  // Policy file kinds (agents/policy_io.h): 4 at K midpoints, u64 × 6 O, A,
  // D, hidden, num_cosines, K; 5 with a proposal net, u64 × 7 O, A, D,
  // hidden, num_cosines, K proposed fractions, proposal hidden. Then f64 × D
  // task w and the network's libtorch archive (as kind 3); kind 5 then the
  // proposal net's archive.
  static constexpr uint32_t kFileKindMidpoints = 4;
  static constexpr uint32_t kFileKindProposed = 5;
  uint32_t FileKind() const override {
    return FractionsDependOnState() ? kFileKindProposed : kFileKindMidpoints;
  }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadMidpointsFileBody(
      PolicyReader& in);
  static StatusOr<std::unique_ptr<Policy>> ReadProposedFileBody(
      PolicyReader& in);

  // Replaces the evaluation fractions by K fresh sorted τ̂ ~ U(0,1) with
  // edges k/K (SampledFractions(K, rng)), so that risk operators apply
  // their bin weights to the sorted samples. eval_tau() is rewritten in
  // place (no reallocation) and version() changes. From the first call on,
  // at_midpoints() is false and the batched library evaluator refuses the
  // policy (it evaluates every slot at shared midpoints).
  // REQUIRES: !FractionsDependOnState().
  void ResampleFractions(Rng& rng);
  // True until the first ResampleFractions.
  bool at_midpoints() const { return at_midpoints_; }

  const DsfNetwork& network() const { return network_; }
  // The FQF proposal net; empty (is_empty()) for a midpoint policy.
  const FractionProposalNet& proposal() const { return proposal_; }
  // The network's device (and the proposal net's).
  torch::Device device() const { return device_; }
  // The K evaluation fractions τ̂ as a [1, K] float tensor on the CPU: the
  // midpoints, or the last samples after ResampleFractions. Unused by a
  // proposal policy.
  const torch::Tensor& eval_tau() const { return eval_tau_; }
  uint64_t version() const { return version_; }
  void MarkChanged() { ++version_; }

 private:
  // eval_tau_ = eval_.tau_hat in float.
  void WriteEvalTau();
  // D at this policy's fractions for s, [1, K, A, D] on device() (no
  // gradient); for a proposal policy also the proposed edges [1, K+1] into
  // *edges (if not null).
  torch::Tensor Forward(const Observation& s, torch::Tensor* edges) const;

  DsfNetwork network_;
  torch::Device device_;  // network_'s
  FractionProposalNet proposal_{nullptr};
  std::vector<double> task_;
  Fractions eval_;
  torch::Tensor eval_tau_;  // [1, K]
  bool at_midpoints_ = true;
  uint64_t version_ = 0;
};

}  // namespace dsf

#endif  // DSF_AGENTS_DEEP_POLICY_H_
