// DSFDQN policy of the native engine (learner.dsfdqn.engine = "native";
// docs/design.md §5.2, §10): D_τ(s, ·) from native parameters
// (nn/native/dsf_net.h), one batch-1 forward on buffers allocated once.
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

namespace dsf {

class PolicyReader;  // agents/policy_io.h

// The policy of DsfNetPolicy at K fractions (the K midpoints, or K fresh
// sorted U(0,1) draws after ResampleFractions, the IQN learner's acting
// view), computed natively. While its task is learned it views the
// learner's online parameters; FinishTask gives it its own copy (Own). The
// batched library evaluator stacks libtorch networks, so this policy is
// kOther to it (evaluated one by one). Not thread-safe (one scratch).
class NativeDsfPolicy final : public Policy {
 public:
  // At the K = eval_quantiles midpoints. REQUIRES: params.size() ==
  // shape.NumParams(), task.size() == shape.features; params outlive the
  // policy until Own is called.
  NativeDsfPolicy(const native::DsfShape& shape, std::span<const float> params,
                  std::vector<double> task, int eval_quantiles);

  // From now on reads `params`, which the policy keeps alive.
  void Own(std::shared_ptr<const std::vector<float>> params);

  int NumActions() const override { return shape_.actions; }
  int FeatureDim() const override { return shape_.features; }
  int ObsDim() const override { return shape_.obs; }
  int NumQuantiles() const override { return eval_.size(); }
  std::span<const double> Task() const override { return task_; }
  // Σ_k D(τ̂_k) / K [A, D].
  void Psi(const Observation& s, std::span<double> out) const override;
  // [A*K*D], each feature's K quantiles sorted along τ.
  void Quantiles(const Observation& s, std::span<double> out) const override;
  const Fractions& EvalFractions() const override { return eval_; }
  bool FractionsVary() const override { return !at_midpoints_; }
  void QuantilesAt(const Observation& s, std::span<double> out,
                   Fractions* fractions) const override;

  // K fresh sorted τ̂ ~ U(0,1) with edges k/K, drawn as SampledFractions
  // draws them, in place (no allocation). at_midpoints() is false from then
  // on.
  void ResampleFractions(Rng& rng);
  bool at_midpoints() const { return at_midpoints_; }

  // Policy file kind 7 (agents/policy_io.h): the body of kind 4, byte for
  // byte what a DsfNetPolicy with these parameters and K writes (the
  // libtorch archive included); only the tag differs, so that a file reads
  // back as the engine's own policy class. Every reader takes both kinds.
  static constexpr uint32_t kFileKind = 7;
  uint32_t FileKind() const override { return kFileKind; }
  Status WriteFileBody(PolicyWriter& out) const override;
  static StatusOr<std::unique_ptr<Policy>> ReadFileBody(PolicyReader& in);

  const native::DsfShape& shape() const { return shape_; }
  std::span<const float> params() const { return params_; }
  // Whether it reads its own copy (Own), frozen, rather than a view of
  // parameters that its owner may change (GpiEvaluator stacks only these).
  bool owns_params() const { return owned_ != nullptr; }

 private:
  // quantiles_ [K, A·D] at eval_tau_ for s.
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
};

}  // namespace dsf

#endif  // DSF_AGENTS_NATIVE_DSF_POLICY_H_
