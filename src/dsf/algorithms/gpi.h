// Generalized policy improvement (Eq. 2) and its distributional form DGPI
// (Definition 2): π(s) = argmax_a max_i φ[D_i(s, a)ᵀw] over a library.
#ifndef DSF_ALGORITHMS_GPI_H_
#define DSF_ALGORITHMS_GPI_H_

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/envs/environment.h"
#include "dsf/risk/bin_weight_cache.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {

class BatchedGpiEvaluator;  // algorithms/batched_gpi.h
class NativeSfStack;        // gpi.cc
class NativeDsfStack;       // gpi.cc

// The policies learned so far (owned).
class Library {
 public:
  void Add(std::unique_ptr<Policy> policy);
  int size() const { return static_cast<int>(policies_.size()); }
  bool empty() const { return policies_.empty(); }
  const Policy& at(int i) const { return *policies_[i]; }
  // Non-owning views of every member, in order.
  std::vector<const Policy*> Members() const;
  // The same, writable: for a learner that updates earlier members while
  // it trains (Learner::UseLibrary, the tabular `update_library`).
  std::vector<Policy*> MutableMembers();

 private:
  std::vector<std::unique_ptr<Policy>> policies_;
};

struct GpiChoice {
  int action = 0;      // argmax_a max_i value(i, a)
  int policy = 0;      // the i attaining it
  double value = 0.0;  // the maximum: the (D)GPI value of s for w
};

// Argmax over a [P*A] table of values (row-major: policy, action); ties go
// to the lowest action, then the lowest policy.
GpiChoice GpiArgmax(std::span<const double> values, int num_policies,
                    int num_actions);

// Evaluates (D)GPI for one observation. For SF policies the value of (i, a)
// is ψ_i(s, a)ᵀw; for distributional policies it is φ[D_i(s, a)ᵀw]. Holds
// scratch buffers and the risk operators' bin weights for every set of
// evaluation fractions it has seen, so one evaluator per thread; no
// allocation and no distortion evaluation per call once warmed up.
// A library made only of SF network policies, or only of DSF network
// policies, is evaluated in one stacked forward by a BatchedGpiEvaluator
// held here (same values, see batched_gpi.h). A library made only of
// native SF policies (NativeSfPolicy, one shape) is evaluated natively:
// the members that own their parameters in one stacked forward
// (nn/native/mlp.h StackedMlp), restacked only when that set changes, a
// member viewing parameters that change (the policy being learned) by its
// own forward. So is a library made only of native DSF policies
// (NativeDsfPolicy, one shape and K): the members that own their
// parameters and are at their K midpoints in one stack
// (nn/native/dsf_stack.h: one torso product, each member's τ-embedding of
// the midpoints computed when it is stacked, then its hidden layer and
// head; the head once on the mean over K when the operator's bin weights
// are equal), any other member (the policy being learned, the IQN acting
// view) by its own forward. In both, the values are the per-policy path's
// to float rounding (batched_gpi_test.cc: 1e-5). Any other library is
// evaluated one policy at a time.
// A policy whose fractions vary (Policy::FractionsVary: the IQN acting view
// at fresh samples, an FQF policy at its proposal for each state) is
// evaluated with bin weights computed for that call: caching them would add
// one cache entry per step. The IQN acting view is always evaluated on its
// own; a library of FQF policies is still batched (batched_gpi.h).
// REQUIRES: every risk operator passed in outlives the evaluator (cached
// weights are keyed by its address).
class GpiEvaluator {
 public:
  GpiEvaluator(int num_actions, int feature_dim);
  ~GpiEvaluator();
  GpiEvaluator(GpiEvaluator&&) noexcept;
  GpiEvaluator& operator=(GpiEvaluator&&) noexcept;

  // Values of one policy for every action into out [A].
  void ActionValues(const Policy& policy, const Observation& s,
                    std::span<const double> w, const RiskOperator& risk,
                    std::span<double> out);

  // (D)GPI over `policies` (non-empty).
  GpiChoice Choose(std::span<const Policy* const> policies,
                   const Observation& s, std::span<const double> w,
                   const RiskOperator& risk);

  // (D)GPI over `library` (may be empty) plus `extra`, which is evaluated
  // apart, at its own fractions; in the choice, extra is policy
  // library.size() (ties as GpiArgmax). The library takes the batched path
  // when it can and extra never joins its stack, so a change of extra on
  // every call (fresh fractions, a parameter update) costs one forward of
  // batch 1 and copies no stacked parameters: the training loop's acting
  // policy with IQN fractions (Learner::ActingPolicy) is this extra.
  GpiChoice Choose(std::span<const Policy* const> library, const Policy& extra,
                   const Observation& s, std::span<const double> w,
                   const RiskOperator& risk);

  // The value of every (policy, action) of `library` (non-empty) into
  // values [P*A] (row-major: policy, action), each row what ActionValues
  // gives for that policy, to float rounding: batched when it can be, else
  // one policy at a time (what both Choose use).
  void LibraryValues(std::span<const Policy* const> library,
                     const Observation& s, std::span<const double> w,
                     const RiskOperator& risk, std::span<double> values);

  // Parameter copies the batched path has made so far (its refreshes()),
  // for tests and logs: a frozen library is copied once.
  int64_t batched_refreshes() const;
  // Times the native paths (SF and DSF) have stacked a library's
  // parameters so far.
  int64_t native_restacks() const;

 private:
  int num_actions_;
  int feature_dim_;
  std::vector<double> psi_;        // [A*D]
  std::vector<double> quantiles_;  // [A*N*D]
  Fractions fractions_;            // of the last varying policy
  std::vector<double> values_;     // [P*A]
  // Bin weights of (risk, fractions) pairs seen so far; policies of one
  // library nearly always share one set of fixed fractions.
  const BinWeightCache& WeightsFor(const RiskOperator& risk,
                                   const Fractions& fractions);
  std::vector<BinWeightCache> weights_;
  // The batched path for network libraries, made on first use.
  std::unique_ptr<BatchedGpiEvaluator> batched_;
  // The native stacked paths, made on first use.
  std::unique_ptr<NativeSfStack> native_;
  std::unique_ptr<NativeDsfStack> native_dsf_;
};

}  // namespace dsf

#endif  // DSF_ALGORITHMS_GPI_H_
