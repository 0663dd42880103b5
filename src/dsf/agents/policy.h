// Policy: one member of a policy library (docs/design.md §5.0).
//
// A policy answers, for one observation, its per-action successor features
// ψ(s, ·) or, for a distributional policy, the sorted per-feature quantiles
// of its DSF D(s, ·) at its evaluation fractions. GPI / DGPI (algorithms/)
// combine policies only through this interface.
#ifndef DSF_AGENTS_POLICY_H_
#define DSF_AGENTS_POLICY_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/distributional/fractions.h"
#include "dsf/envs/environment.h"

namespace dsf {

class PolicyWriter;  // agents/policy_io.h

// What a policy is made of, so that (D)GPI can evaluate a whole library of
// network policies in one batched call (algorithms/batched_gpi.h).
enum class PolicyKind {
  kOther,   // tables, exact solutions: evaluated one by one
  kSfNet,   // an SfNetPolicy (agents/deep_policy.h)
  kDsfNet,  // a DsfNetPolicy (agents/deep_policy.h)
};

class Policy {
 public:
  virtual ~Policy() = default;

  virtual PolicyKind Kind() const { return PolicyKind::kOther; }

  // A (actions) and D (features).
  virtual int NumActions() const = 0;
  virtual int FeatureDim() const = 0;

  // The input it was made for, checked against the environment when a
  // policy file is read: the states of a tabular policy (it reads
  // Observation::state) and the observation length of a network policy
  // (Observation::x); 0 where the policy does not depend on it.
  virtual int NumStates() const { return 0; }
  virtual int ObsDim() const { return 0; }

  // N, the quantiles per feature of a distributional policy; 0 for an SF
  // policy, which has only ψ.
  virtual int NumQuantiles() const = 0;

  // The task w this policy was trained for [D].
  virtual std::span<const double> Task() const = 0;

  // ψ(s, a) for every action into out [A*D] (row-major: action, feature).
  // For a distributional policy, the mean of D(s, a) under the bin masses.
  virtual void Psi(const Observation& s, std::span<double> out) const = 0;

  // Sorted per-feature quantiles of D(s, a) at the evaluation fractions for
  // s for every action into out [A*N*D] (action, quantile, feature).
  // REQUIRES: NumQuantiles() > 0.
  virtual void Quantiles(const Observation& s, std::span<double> out) const = 0;

  // The evaluation fractions (N of them), the same for every state.
  // REQUIRES: NumQuantiles() > 0 and !FractionsDependOnState().
  virtual const Fractions& EvalFractions() const = 0;

  // Whether the evaluation fractions are a function of the state: an FQF
  // policy (fractions = "proposed") is evaluated, as it was trained, at its
  // proposal net's fractions for s (docs/design.md §7). Such a policy has no
  // EvalFractions(); read its fractions with QuantilesAt.
  virtual bool FractionsDependOnState() const { return false; }

  // Whether two calls may see different fractions: they depend on the state,
  // or they are redrawn between calls (the IQN acting view,
  // DsfNetPolicy::ResampleFractions). Evaluators do not cache the bin
  // weights of such a policy.
  virtual bool FractionsVary() const { return FractionsDependOnState(); }

  // Quantiles(s, out) and the fractions they are at into *fractions, in one
  // evaluation (one forward for a network policy). fractions' vectors are
  // reused, so a warmed-up caller allocates nothing.
  // REQUIRES: NumQuantiles() > 0.
  virtual void QuantilesAt(const Observation& s, std::span<double> out,
                           Fractions* fractions) const {
    Quantiles(s, out);
    const Fractions& f = EvalFractions();
    fractions->tau.assign(f.tau.begin(), f.tau.end());
    fractions->tau_hat.assign(f.tau_hat.begin(), f.tau_hat.end());
  }

  // Policy files (agents/policy_io.h). FileKind() is the tag this policy is
  // written under, one row of the table of kinds in policy_io.cc that names
  // the class's reader; 0: it cannot be written. WriteFileBody writes
  // everything after the common header (magic, version, tag).
  // REQUIRES (WriteFileBody): FileKind() > 0.
  virtual uint32_t FileKind() const { return 0; }
  virtual Status WriteFileBody(PolicyWriter& out) const {
    return Status::InvalidArgument("this policy has no policy file kind");
  }
};

}  // namespace dsf

#endif  // DSF_AGENTS_POLICY_H_
