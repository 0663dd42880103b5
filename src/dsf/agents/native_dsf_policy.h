// DSFDQN policy of the native engine (learner.dsfdqn.engine = "native";
// docs/design.md §5.2, §10): D_τ(s, ·) from native parameters
// (nn/native/dsf_net.h), and for FQF the fractions from a native proposal
// net (nn/native/fraction_proposal.h), one batch-1 forward on buffers
// allocated once.
#ifndef DSF_AGENTS_NATIVE_DSF_POLICY_H_
#define DSF_AGENTS_NATIVE_DSF_POLICY_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/distributional/fractions.h"
#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/native/fraction_proposal.h"

namespace dsf {

class PolicyReader;  // agents/policy_io.h

// The policy of DsfNetPolicy, computed natively, at
//   - K fractions: the K midpoints, or K fresh sorted U(0,1) draws after
//     ResampleFractions (the IQN learner's acting view), or
//   - the fractions its FQF proposal (nn/native/fraction_proposal.h) gives
//     for each state, read from the network's torso embedding, as the
//     torch FQF policy (DsfNetPolicy with a proposal net; docs/design.md
//     §5.2, §7): the learner's policies for fractions = "proposed".
// While its task is learned it views the learner's online parameters (and
// proposal); FinishTask gives it its own copy (Own). The batched library
// evaluator stacks libtorch networks, so this policy is kOther to it
// (evaluated one by one). Not thread-safe (one scratch).
class NativeDsfPolicy final : public Policy {
 public:
  // At the K = eval_quantiles midpoints. REQUIRES: params.size() ==
  // shape.NumParams(), task.size() == shape.features; params outlive the
  // policy until Own is called.
  NativeDsfPolicy(const native::DsfShape& shape, std::span<const float> params,
                  std::vector<double> task, int eval_quantiles);
  // At the proposal's K = proposal_shape.fractions fractions for each
  // state. REQUIRES: as above, and proposal_shape.embedding == shape.hidden,
  // proposal_params.size() == proposal_shape.NumParams(); both outlive the
  // policy until Own is called.
  NativeDsfPolicy(const native::DsfShape& shape, std::span<const float> params,
                  std::vector<double> task,
                  const native::ProposalShape& proposal_shape,
                  std::span<const float> proposal_params);

  // From now on reads `params` (and `proposal`, which a proposal policy
  // needs and a midpoint policy refuses), which the policy keeps alive.
  void Own(std::shared_ptr<const std::vector<float>> params,
           std::shared_ptr<const std::vector<float>> proposal = nullptr);

  int NumActions() const override { return shape_.actions; }
  int FeatureDim() const override { return shape_.features; }
  int ObsDim() const override { return shape_.obs; }
  int NumQuantiles() const override { return eval_.size(); }
  std::span<const double> Task() const override { return task_; }
  // The mean of D(s, a) [A, D]: Σ_k (τ_{k+1} − τ_k) D(τ̂_k), the average of
  // the K quantiles at fixed or resampled fractions.
  void Psi(const Observation& s, std::span<double> out) const override;
  // [A*K*D], each feature's K quantiles sorted along τ.
  void Quantiles(const Observation& s, std::span<double> out) const override;
  // REQUIRES: !FractionsDependOnState() (a proposal policy has none).
  const Fractions& EvalFractions() const override;
  bool FractionsDependOnState() const override { return proposed(); }
  bool FractionsVary() const override { return proposed() || !at_midpoints_; }
  void QuantilesAt(const Observation& s, std::span<double> out,
                   Fractions* fractions) const override;

  // K fresh sorted τ̂ ~ U(0,1) with edges k/K, drawn as SampledFractions
  // draws them, in place (no allocation). at_midpoints() is false from then
  // on. REQUIRES: !FractionsDependOnState().
  void ResampleFractions(Rng& rng);
  bool at_midpoints() const { return at_midpoints_; }

  // Policy file kinds 7 and 8 (agents/policy_io.h): the body of kind 4 (at
  // K midpoints) or kind 5 (with a proposal net), byte for byte what a
  // DsfNetPolicy with these parameters writes (the libtorch archives
  // included); only the tag differs, so that a file reads back as the
  // engine's own policy class. Every reader takes both kinds of each pair.
  static constexpr uint32_t kFileKind = 7;
  static constexpr uint32_t kFileKindProposed = 8;
  uint32_t FileKind() const override {
    return proposed() ? kFileKindProposed : kFileKind;
  }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);
  static StatusOr<std::unique_ptr<Policy>> ReadProposedFileBody(
      PolicyReader& in);

  const native::DsfShape& shape() const { return shape_; }
  std::span<const float> params() const { return params_; }
  // Whether it reads its own copy (Own), frozen, rather than a view of
  // parameters that its owner may change (GpiEvaluator stacks only these).
  bool owns_params() const { return owned_ != nullptr; }
  // A proposal policy's proposal (empty params otherwise).
  bool proposed() const { return proposal_ != nullptr; }
  const native::ProposalShape& proposal_shape() const {
    return proposal_shape_;
  }
  std::span<const float> proposal_params() const { return proposal_params_; }

 private:
  // quantiles_ [K, A·D] for s at eval_tau_, or at the proposal for s
  // (then in proposal_'s output).
  void Forward(const Observation& s) const;

  native::DsfShape shape_;
  std::span<const float> params_;
  std::shared_ptr<const std::vector<float>> owned_;  // null while viewing
  std::vector<double> task_;
  Fractions eval_;
  std::vector<float> eval_tau_;  // [K] eval_.tau_hat in float
  bool at_midpoints_ = true;
  mutable native::DsfSingleForward forward_;
  mutable std::vector<float> quantiles_;  // [K, A·D]
  mutable std::vector<float> column_;     // [K]
  // FQF: the proposal's shape and parameters, their owned copy, and the
  // last forward's fractions (one row); null proposal_ at K fractions.
  native::ProposalShape proposal_shape_;
  std::span<const float> proposal_params_;
  std::shared_ptr<const std::vector<float>> owned_proposal_;
  mutable std::unique_ptr<native::ProposalOutput> proposal_;
};

}  // namespace dsf

#endif  // DSF_AGENTS_NATIVE_DSF_POLICY_H_
