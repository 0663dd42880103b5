#include "dsf/algorithms/batched_gpi.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/agents/test_util.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/rng.h"
#include "dsf/core/weights.h"
#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// Reacher's obs, A and D (docs/design.md §4.2) with narrow networks, K = 8
// evaluation quantiles, 6 observations per batch: the comparisons below are
// about the arithmetic, which does not depend on the width.
constexpr int kObs = 6;
constexpr int kA = 9;
constexpr int kD = 4;
constexpr int kH = 32;
constexpr int kK = 8;
constexpr int kB = 6;
// Batched and separate forwards round differently in float; values are of
// order 1, so they agree to ~1e-6. The test allows
// 1e-5, 10x that.
constexpr double kTol = 1e-5;

using testing::Risk;

class BatchedGpiTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

std::vector<std::unique_ptr<Policy>> SfLibrary(int p, int64_t seed,
                                               int hidden = kH) {
  SfNetworkConfig config;
  config.hidden = hidden;
  std::vector<std::unique_ptr<Policy>> out;
  for (int i = 0; i < p; ++i) {
    SeedTorchForTask(seed, i);
    out.push_back(std::make_unique<SfNetPolicy>(
        SfNetwork(kObs, kA, kD, config), std::vector<double>(kD, 1.0 / kD)));
  }
  return out;
}

// With proposals, FQF policies: each network with its own proposal net,
// whose weights are scaled up so that its fractions are far from k/K and
// differ by state.
std::vector<std::unique_ptr<Policy>> DsfLibrary(int p, int64_t seed,
                                                bool proposals = false) {
  DsfNetworkConfig config;
  config.hidden = kH;
  std::vector<std::unique_ptr<Policy>> out;
  for (int i = 0; i < p; ++i) {
    SeedTorchForTask(seed, i);
    DsfNetwork net(kObs, kA, kD, config);
    std::vector<double> w(kD, 1.0 / kD);
    if (!proposals) {
      out.push_back(
          std::make_unique<DsfNetPolicy>(std::move(net), std::move(w), kK));
      continue;
    }
    FractionProposalNet proposal(
        kH, FractionProposalConfig{.hidden = 16, .num_fractions = kK});
    torch::NoGradGuard no_grad;
    for (auto& t : proposal->parameters()) t.mul_(2.5f);
    out.push_back(std::make_unique<DsfNetPolicy>(std::move(net), std::move(w),
                                                 std::move(proposal)));
  }
  return out;
}

std::vector<const Policy*> Views(
    const std::vector<std::unique_ptr<Policy>>& owned) {
  std::vector<const Policy*> out;
  for (const auto& p : owned) out.push_back(p.get());
  return out;
}

// kB observations with x ~ N(0, 1) and the same rows as a [B, obs] tensor.
struct Batch {
  std::vector<Observation> obs;
  torch::Tensor tensor;
};
Batch RandomBatch(Rng& rng) {
  Batch batch;
  batch.tensor = torch::empty({kB, kObs});
  for (int b = 0; b < kB; ++b) {
    Observation o;
    for (int i = 0; i < kObs; ++i) {
      o.x.push_back(static_cast<float>(rng.Normal()));
      batch.tensor[b][i] = o.x.back();
    }
    batch.obs.push_back(o);
  }
  return batch;
}

// The old path: each policy's own Psi / Quantiles, one at a time [P*A].
std::vector<double> SeparateValues(const std::vector<const Policy*>& policies,
                                   const Observation& s,
                                   std::span<const double> w,
                                   const RiskOperator& risk) {
  GpiEvaluator gpi(kA, kD);
  std::vector<double> values(policies.size() * kA);
  for (size_t i = 0; i < policies.size(); ++i) {
    gpi.ActionValues(*policies[i], s, w, risk,
                     std::span<double>(values).subspan(i * kA, kA));
  }
  return values;
}

// For every observation of a batch: the batched values equal the separate
// ones to kTol, the batched choice is GpiArgmax of the separate values.
void ExpectBatchedEqualsSeparate(const std::vector<const Policy*>& policies,
                                 const RiskOperator& risk, Rng& rng) {
  const int p = static_cast<int>(policies.size());
  const std::vector<double> w = SampleDirichlet1(kD, rng);
  const Batch batch = RandomBatch(rng);
  BatchedGpiEvaluator batched;
  ASSERT_TRUE(batched.Sync(policies));
  std::vector<GpiChoice> choices(kB);
  batched.Choose(policies, batch.tensor, w, risk, choices);
  std::vector<double> values(static_cast<size_t>(p) * kA);
  for (int b = 0; b < kB; ++b) {
    const std::vector<double> separate =
        SeparateValues(policies, batch.obs[b], w, risk);
    batched.ActionValues(policies, batch.obs[b], w, risk, values);
    for (size_t j = 0; j < values.size(); ++j) {
      ASSERT_NEAR(values[j], separate[j], kTol)
          << risk.Name() << " P " << p << " obs " << b << " entry " << j;
    }
    const GpiChoice want = GpiArgmax(separate, p, kA);
    EXPECT_EQ(choices[b].action, want.action) << risk.Name() << " obs " << b;
    EXPECT_EQ(choices[b].policy, want.policy) << risk.Name() << " obs " << b;
    EXPECT_NEAR(choices[b].value, want.value, kTol);
    // GpiEvaluator::Choose dispatches here and agrees
    GpiEvaluator gpi(kA, kD);
    const GpiChoice hooked = gpi.Choose(policies, batch.obs[b], w, risk);
    EXPECT_EQ(hooked.action, want.action);
    EXPECT_EQ(hooked.policy, want.policy);
    EXPECT_NEAR(hooked.value, want.value, kTol);
  }
}

TEST_F(BatchedGpiTest, SfLibraryEqualsSeparateEvaluation) {
  const auto neutral = Risk("neutral");
  Rng rng(3);
  for (int p : {1, 3, 16}) {
    const auto owned = SfLibrary(p, 10 + p);
    ExpectBatchedEqualsSeparate(Views(owned), *neutral, rng);
  }
}

TEST_F(BatchedGpiTest, DsfLibraryEqualsSeparateEvaluationUnderEveryRisk) {
  Rng rng(5);
  for (const char* spec :
       {"neutral", "cvar(0.25)", "wang(0.75)", "mean_variance(0.1)"}) {
    const auto risk = Risk(spec);
    for (int p : {1, 3, 16}) {
      const auto owned = DsfLibrary(p, 20 + p);
      ExpectBatchedEqualsSeparate(Views(owned), *risk, rng);
    }
  }
}

// A library of FQF policies is batched too, each (policy, observation) at
// its own proposal: the same values as one policy at a time.
TEST_F(BatchedGpiTest, ProposalLibraryEqualsSeparateEvaluationUnderEveryRisk) {
  Rng rng(7);
  for (const char* spec : {"neutral", "cvar(0.25)", "wang(0.75)", "var(0.25)",
                           "mean_variance(0.1)"}) {
    const auto risk = Risk(spec);
    for (int p : {1, 3, 16}) {
      const auto owned = DsfLibrary(p, 40 + p, /*proposals=*/true);
      ExpectBatchedEqualsSeparate(Views(owned), *risk, rng);
    }
  }
}

// A library that mixes FQF and midpoint policies has no one set of
// fractions per slot kind: Sync refuses it and GpiEvaluator evaluates it one
// policy at a time.
TEST_F(BatchedGpiTest, ProposalAndMidpointPoliciesAreNotStackedTogether) {
  const auto risk = Risk("cvar(0.25)");
  Rng rng(9);
  auto owned = DsfLibrary(2, 70);
  for (auto& p : DsfLibrary(2, 80, /*proposals=*/true)) {
    owned.push_back(std::move(p));
  }
  const std::vector<const Policy*> mixed = Views(owned);
  BatchedGpiEvaluator batched;
  EXPECT_FALSE(batched.Sync(mixed));
  const Batch batch = RandomBatch(rng);
  const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
  GpiEvaluator gpi(kA, kD);
  const GpiChoice got = gpi.Choose(mixed, batch.obs[0], w, *risk);
  const GpiChoice want =
      GpiArgmax(SeparateValues(mixed, batch.obs[0], w, *risk), 4, kA);
  EXPECT_EQ(got.action, want.action);
  EXPECT_EQ(got.policy, want.policy);
  EXPECT_DOUBLE_EQ(got.value, want.value);
}

// Random networks' quantiles are not monotone in τ, so the choice really
// depends on the per-feature sort and on the operator: CVaR(0.25) and
// neutral pick different actions somewhere in the batch (else the DSF test
// above would not tell the operators apart).
TEST_F(BatchedGpiTest, RiskOperatorChangesTheDgpiChoice) {
  const auto owned = DsfLibrary(3, 7);
  const std::vector<const Policy*> policies = Views(owned);
  Rng rng(9);
  const std::vector<double> w(kD, 0.25);
  BatchedGpiEvaluator batched;
  const auto neutral = Risk("neutral");
  const auto cvar = Risk("cvar(0.25)");
  int differ = 0;
  for (int round = 0; round < 4; ++round) {
    const Batch batch = RandomBatch(rng);
    std::vector<GpiChoice> a(kB), b(kB);
    batched.Choose(policies, batch.tensor, w, *neutral, a);
    batched.Choose(policies, batch.tensor, w, *cvar, b);
    for (int i = 0; i < kB; ++i) {
      differ += a[i].action != b[i].action || a[i].policy != b[i].policy;
      // CVaR(0.25) ≤ mean for any distribution
      EXPECT_LE(b[i].value, a[i].value + 1e-12);
    }
  }
  EXPECT_GT(differ, 0);
}

// Hand-computed: P = B = A = 1, K = 2, D = 2. Feature 0 has quantiles
// (3, 1), feature 1 (0, 2); sorted per feature (1, 3) and (0, 2). With
// w = (0.5, 0.5): z = (0.5, 2.5), so neutral = 1.5 and CVaR(0.5) = 0.5
// (without the sort z would be (1.5, 1.5) and CVaR 1.5).
TEST(DgpiValues, SortsEachFeatureBeforeScalarizing) {
  const std::vector<float> q = {3, 0, 1, 2};  // [K=2, D=2]
  const std::vector<double> w = {0.5, 0.5};
  const Fractions f = FixedFractions(2);
  std::vector<double> scratch;
  std::vector<double> value(1);
  const auto neutral = Risk("neutral");
  DgpiValues(q.data(), 1, 1, 2, 1, 2, w,
             BinWeightCache(*neutral, f.tau, f.tau_hat), scratch, value);
  EXPECT_DOUBLE_EQ(value[0], 1.5);
  const auto cvar = Risk("cvar(0.5)");
  DgpiValues(q.data(), 1, 1, 2, 1, 2, w,
             BinWeightCache(*cvar, f.tau, f.tau_hat), scratch, value);
  EXPECT_DOUBLE_EQ(value[0], 0.5);
  // mean-variance(1): 1.5 − 1 · std{0.5, 2.5} = 1.5 − 1 = 0.5
  const auto mv = Risk("mean_variance(1)");
  DgpiValues(q.data(), 1, 1, 2, 1, 2, w, BinWeightCache(*mv, f.tau, f.tau_hat),
             scratch, value);
  EXPECT_DOUBLE_EQ(value[0], 0.5);
}

// Hand-computed: ψ [P=2, B=1, A=2, D=2] = policy 0 (1, 2), (3, 4); policy 1
// (0, 1), (5, 0). w = (0.5, 0.25): values [B, P, A] = 1, 2.5, 0.25, 2.5.
TEST(GpiValues, IsPsiTransposeWInBatchPolicyActionOrder) {
  const std::vector<float> psi = {1, 2, 3, 4, 0, 1, 5, 0};
  const std::vector<double> w = {0.5, 0.25};
  std::vector<double> values(4);
  GpiValues(psi.data(), 2, 1, 2, 2, w, values);
  EXPECT_EQ(values, (std::vector<double>{1.0, 2.5, 0.25, 2.5}));
}

// The policy being learned changes after every update: MarkChanged makes
// the evaluator copy that slot again (and only that slot).
TEST_F(BatchedGpiTest, RefreshesAChangedPolicyAndOnlyIt) {
  for (PolicyKind kind : {PolicyKind::kSfNet, PolicyKind::kDsfNet}) {
    const auto owned =
        kind == PolicyKind::kSfNet ? SfLibrary(3, 40) : DsfLibrary(3, 40);
    const std::vector<const Policy*> policies = Views(owned);
    const auto risk = Risk("wang(0.75)");
    Rng rng(11);
    const Batch batch = RandomBatch(rng);
    const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
    BatchedGpiEvaluator batched;
    std::vector<double> before(3 * kA), after(3 * kA);
    batched.ActionValues(policies, batch.obs[0], w, *risk, before);
    EXPECT_EQ(batched.refreshes(), 3);
    batched.ActionValues(policies, batch.obs[0], w, *risk, after);
    EXPECT_EQ(batched.refreshes(), 3) << "nothing changed, nothing copied";

    // policy 1's parameters change: every output +1 through the last bias
    {
      torch::NoGradGuard no_grad;
      // tensors share storage: adding to a const module's parameter
      // changes the network
      const torch::nn::Module& net =
          kind == PolicyKind::kSfNet
              ? static_cast<const torch::nn::Module&>(
                    *static_cast<SfNetPolicy&>(*owned[1]).network())
              : static_cast<const torch::nn::Module&>(
                    *static_cast<DsfNetPolicy&>(*owned[1]).network());
      std::vector<torch::Tensor> params = net.parameters();
      params.back().add_(1.0);
    }
    // not yet marked: the cached copy still answers
    batched.ActionValues(policies, batch.obs[0], w, *risk, after);
    EXPECT_EQ(after, before);
    if (kind == PolicyKind::kSfNet) {
      static_cast<SfNetPolicy&>(*owned[1]).MarkChanged();
    } else {
      static_cast<DsfNetPolicy&>(*owned[1]).MarkChanged();
    }
    batched.ActionValues(policies, batch.obs[0], w, *risk, after);
    EXPECT_EQ(batched.refreshes(), 4);
    const std::vector<double> separate =
        SeparateValues(policies, batch.obs[0], w, *risk);
    for (int j = 0; j < 3 * kA; ++j) {
      EXPECT_NEAR(after[j], separate[j], kTol) << j;
      // +1 on every feature of every quantile adds Σw = 1 to policy 1's
      // values (a shift passes through sort and every operator), and
      // leaves the others unchanged
      const double shift = (j / kA == 1) ? 1.0 : 0.0;
      EXPECT_NEAR(after[j], before[j] + shift, kTol) << j;
    }
  }
}

// A library that grows by one (a task finished) and one whose member was
// replaced by another object are re-synced to the new members.
TEST_F(BatchedGpiTest, FollowsALibraryThatGrowsOrChangesMembers) {
  const auto owned = SfLibrary(4, 50);
  std::vector<const Policy*> policies = Views(owned);
  const auto neutral = Risk("neutral");
  Rng rng(13);
  const Batch batch = RandomBatch(rng);
  const std::vector<double> w = {0.4, 0.3, 0.2, 0.1};
  BatchedGpiEvaluator batched;
  for (int p : {2, 3}) {
    std::vector<const Policy*> sub(policies.begin(), policies.begin() + p);
    std::vector<double> values(p * kA);
    batched.ActionValues(sub, batch.obs[1], w, *neutral, values);
    const std::vector<double> separate =
        SeparateValues(sub, batch.obs[1], w, *neutral);
    for (int j = 0; j < p * kA; ++j) EXPECT_NEAR(values[j], separate[j], kTol);
  }
  // slot 1 now holds policy 3
  std::vector<const Policy*> swapped = {policies[0], policies[3], policies[2]};
  const int64_t copies = batched.refreshes();
  std::vector<double> values(3 * kA);
  batched.ActionValues(swapped, batch.obs[1], w, *neutral, values);
  EXPECT_EQ(batched.refreshes(), copies + 1);
  const std::vector<double> separate =
      SeparateValues(swapped, batch.obs[1], w, *neutral);
  for (int j = 0; j < 3 * kA; ++j) EXPECT_NEAR(values[j], separate[j], kTol);
}

// Tabular + network members, or networks of two widths, cannot be stacked:
// Sync says so and GpiEvaluator::Choose takes the per-policy path.
TEST_F(BatchedGpiTest, MixedLibrariesFallBackToThePerPolicyPath) {
  const auto risk = Risk("neutral");
  Rng rng(17);
  const Batch batch = RandomBatch(rng);
  Observation s = batch.obs[2];
  s.state = 0;  // the tabular member's state
  const std::vector<double> w = {0.25, 0.25, 0.25, 0.25};

  // a tabular member whose ψ(0, 4) = (8, 8, 8, 8) beats every net value
  std::vector<double> psi(kA * kD, -8.0);
  for (int i = 0; i < kD; ++i) psi[4 * kD + i] = 8.0;
  auto owned = SfLibrary(2, 60);
  owned.push_back(std::make_unique<TabularSfPolicy>(
      1, kA, kD, std::vector<double>(kD, 0.25), psi));
  const std::vector<const Policy*> mixed = Views(owned);
  BatchedGpiEvaluator batched;
  EXPECT_FALSE(batched.Sync(mixed));
  GpiEvaluator gpi(kA, kD);
  const GpiChoice c = gpi.Choose(mixed, s, w, *risk);
  EXPECT_EQ(c.policy, 2);
  EXPECT_EQ(c.action, 4);
  EXPECT_DOUBLE_EQ(c.value, 8.0);
  // the tabular member first: the fallback still evaluates the nets too
  std::vector<const Policy*> reordered = {mixed[2], mixed[0], mixed[1]};
  const std::vector<double> separate = SeparateValues(mixed, s, w, *risk);
  const GpiChoice want = GpiArgmax(separate, 3, kA);
  const GpiChoice got = gpi.Choose(mixed, s, w, *risk);
  EXPECT_EQ(got.action, want.action);
  EXPECT_EQ(got.policy, want.policy);
  EXPECT_EQ(gpi.Choose(reordered, s, w, *risk).policy, 0);

  // two SF widths: not one architecture
  auto narrow = SfLibrary(1, 61, kH);
  auto wide = SfLibrary(1, 62, 2 * kH);
  const std::vector<const Policy*> widths = {narrow[0].get(), wide[0].get()};
  EXPECT_FALSE(batched.Sync(widths));
  const std::vector<double> sep = SeparateValues(widths, s, w, *risk);
  const GpiChoice want2 = GpiArgmax(sep, 2, kA);
  const GpiChoice got2 = gpi.Choose(widths, s, w, *risk);
  EXPECT_EQ(got2.action, want2.action);
  EXPECT_EQ(got2.policy, want2.policy);
  EXPECT_DOUBLE_EQ(got2.value, want2.value);  // the very same arithmetic
}

// ---------------------------------------------------------------------------
// Native SF policies (NativeSfPolicy): GpiEvaluator's native stacked path.

namespace native_stack {

// P native SF policies of Reacher's shape (H kH, 2 hidden layers), each
// owning its parameters, drawn from seed.
std::vector<std::unique_ptr<Policy>> NativeLibrary(int p, uint64_t seed) {
  const native::MlpShape shape{kObs, kH, 2, kA * kD};
  Rng rng(seed);
  std::vector<std::unique_ptr<Policy>> out;
  for (int i = 0; i < p; ++i) {
    auto params = std::make_shared<std::vector<float>>(shape.NumParams());
    native::InitMlp(shape, rng, *params);
    auto policy = std::make_unique<NativeSfPolicy>(
        shape, kA, *params, std::vector<double>(kD, 1.0 / kD));
    policy->Own(params);
    out.push_back(std::move(policy));
  }
  return out;
}

std::vector<const Policy*> View(
    const std::vector<std::unique_ptr<Policy>>& library) {
  std::vector<const Policy*> out;
  for (const auto& p : library) out.push_back(p.get());
  return out;
}

// The per-policy path: each policy's ActionValues, then GpiArgmax.
GpiChoice PerPolicy(std::span<const Policy* const> policies,
                    const Observation& s, std::span<const double> w,
                    const RiskOperator& risk) {
  GpiEvaluator one(kA, kD);
  std::vector<double> values(policies.size() * kA);
  for (size_t i = 0; i < policies.size(); ++i) {
    one.ActionValues(*policies[i], s, w, risk,
                     std::span<double>(values).subspan(i * kA, kA));
  }
  return GpiArgmax(values, static_cast<int>(policies.size()), kA);
}

}  // namespace native_stack

// Over P = 1, 4 and 16 frozen members and one member viewing parameters
// that change between calls (the policy being learned, evaluated by its
// own forward), the stacked native path chooses what the per-policy path
// does at 30 random observations and w each, its value within kTol; the
// stack is made once, and again only when the library grows or a member
// comes to own its parameters.
TEST_F(BatchedGpiTest, NativeSfLibraryEqualsThePerPolicyPath) {
  using native_stack::NativeLibrary;
  using native_stack::PerPolicy;
  const std::unique_ptr<RiskOperator> owned_risk = Risk("neutral");
  const RiskOperator& risk = *owned_risk;
  for (int p : {1, 4, 16}) {
    const std::vector<std::unique_ptr<Policy>> library =
        NativeLibrary(p, 10 + p);
    const native::MlpShape shape{kObs, kH, 2, kA * kD};
    std::vector<float> learning(shape.NumParams());
    Rng rng(p);
    native::InitMlp(shape, rng, learning);
    NativeSfPolicy current(shape, kA, learning,
                           std::vector<double>(kD, 1.0 / kD));
    std::vector<const Policy*> policies = native_stack::View(library);
    policies.push_back(&current);
    GpiEvaluator gpi(kA, kD);
    int from_current = 0;
    for (int k = 0; k < 30; ++k) {
      Observation s;
      for (int i = 0; i < kObs; ++i) s.x.push_back(float(rng.Uniform(-2, 2)));
      std::vector<double> w(kD);
      for (double& x : w) x = rng.Uniform(-1, 1);
      // the learner's update between two steps
      for (float& x : learning) x += float(rng.Uniform(-0.01, 0.01));
      const GpiChoice got = gpi.Choose(policies, s, w, risk);
      const GpiChoice want = PerPolicy(policies, s, w, risk);
      EXPECT_EQ(got.action, want.action) << "P " << p << ", call " << k;
      EXPECT_EQ(got.policy, want.policy) << "P " << p << ", call " << k;
      EXPECT_NEAR(got.value, want.value, kTol) << "P " << p << ", call " << k;
      from_current += got.policy == p;
      // Choose(library, extra): the same set, the same choice
      const GpiChoice apart =
          gpi.Choose(std::span<const Policy* const>(policies).first(p), current,
                     s, w, risk);
      EXPECT_EQ(apart.action, got.action);
      EXPECT_EQ(apart.policy, got.policy);
    }
    EXPECT_GT(from_current, 0) << "P " << p;
    // the frozen members were stacked once, for both forms of Choose
    EXPECT_EQ(gpi.native_restacks(), 1) << "P " << p;

    // FinishTask: the current policy gets its own copy, and is stacked.
    current.Own(std::make_shared<const std::vector<float>>(learning));
    Observation s;
    s.x.assign(kObs, 0.5f);
    const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
    const GpiChoice got = gpi.Choose(policies, s, w, risk);
    const GpiChoice want = PerPolicy(policies, s, w, risk);
    EXPECT_EQ(got.action, want.action);
    EXPECT_NEAR(got.value, want.value, kTol);
    EXPECT_EQ(gpi.native_restacks(), 2) << "P " << p;
  }
}

// A library of native policies of two shapes, or mixed with a libtorch
// policy, is evaluated one policy at a time: the same values.
TEST_F(BatchedGpiTest, MixedNativeLibrariesTakeThePerPolicyPath) {
  const std::unique_ptr<RiskOperator> owned_risk = Risk("neutral");
  const RiskOperator& risk = *owned_risk;
  std::vector<std::unique_ptr<Policy>> library =
      native_stack::NativeLibrary(2, 3);
  const native::MlpShape wide{kObs, 2 * kH, 2, kA * kD};
  auto params = std::make_shared<std::vector<float>>(wide.NumParams());
  Rng rng(4);
  native::InitMlp(wide, rng, *params);
  auto other = std::make_unique<NativeSfPolicy>(
      wide, kA, *params, std::vector<double>(kD, 1.0 / kD));
  other->Own(params);
  library.push_back(std::move(other));
  std::vector<std::unique_ptr<Policy>> torch_one = SfLibrary(1, 5);
  for (const bool with_torch : {false, true}) {
    std::vector<const Policy*> policies = native_stack::View(library);
    if (with_torch) policies.push_back(torch_one[0].get());
    GpiEvaluator gpi(kA, kD);
    Observation s;
    for (int i = 0; i < kObs; ++i) s.x.push_back(float(rng.Uniform(-2, 2)));
    const std::vector<double> w = {0.4, -0.3, 0.2, 0.1};
    const GpiChoice got = gpi.Choose(policies, s, w, risk);
    const GpiChoice want = native_stack::PerPolicy(policies, s, w, risk);
    EXPECT_EQ(got.action, want.action);
    EXPECT_EQ(got.policy, want.policy);
    EXPECT_EQ(got.value, want.value);
    EXPECT_EQ(gpi.native_restacks(), 0);
  }
}

// ---------------------------------------------------------------------------
// Native DSF policies (NativeDsfPolicy): GpiEvaluator's native DSF stack.

namespace native_dsf_stack {

// Reacher's obs, A and D, H kH, C 16 cosines, K = kK midpoints.
native::DsfShape Shape(int hidden = kH) {
  return {.obs = kObs,
          .actions = kA,
          .features = kD,
          .hidden = hidden,
          .cosines = 16};
}

// A policy viewing params, or owning a copy of them (own).
std::unique_ptr<NativeDsfPolicy> Member(const native::DsfShape& shape,
                                        std::span<const float> params, bool own,
                                        int k = kK) {
  auto policy = std::make_unique<NativeDsfPolicy>(
      shape, params, std::vector<double>(kD, 1.0 / kD), k);
  if (own) {
    policy->Own(std::make_shared<const std::vector<float>>(params.begin(),
                                                           params.end()));
  }
  return policy;
}

// P owning members drawn from seed.
std::vector<std::unique_ptr<Policy>> Library(int p, uint64_t seed,
                                             int hidden = kH) {
  const native::DsfShape shape = Shape(hidden);
  Rng rng(seed);
  std::vector<std::unique_ptr<Policy>> out;
  std::vector<float> params(shape.NumParams());
  for (int i = 0; i < p; ++i) {
    native::InitDsfNet(shape, rng, params);
    out.push_back(Member(shape, params, /*own=*/true));
  }
  return out;
}

// values [P*A] one policy at a time (GpiEvaluator::ActionValues).
std::vector<double> PerPolicy(std::span<const Policy* const> policies,
                              const Observation& s, std::span<const double> w,
                              const RiskOperator& risk) {
  GpiEvaluator one(kA, kD);
  std::vector<double> values(policies.size() * kA);
  for (size_t i = 0; i < policies.size(); ++i) {
    one.ActionValues(*policies[i], s, w, risk,
                     std::span<double>(values).subspan(i * kA, kA));
  }
  return values;
}

// The gap between the best and the second-best value: a choice is compared
// only where the two paths' rounding cannot reorder them.
double Gap(std::span<const double> values) {
  std::vector<double> v(values.begin(), values.end());
  std::sort(v.begin(), v.end(), std::greater<>());
  return v[0] - v[1];
}

}  // namespace native_dsf_stack

// Over P = 1, 4 and 16 frozen members, one member viewing parameters that
// change between calls (the policy being learned) and one IQN acting view
// at fresh fractions (both evaluated by their own forward), under the
// neutral operator (equal bin weights: the head on the mean over K) and
// CVaR(0.25) (sorted quantiles): every (policy, action) value equals the
// per-policy path's within 1e-5 relative (float rounding of the two
// forwards: at most 4.6e-8 seen, OpenBLAS Haswell and Zen kernels) at 30
// random observations and w each, and the choice is GpiArgmax's of the
// per-policy values wherever their best two are more than 1e-4 apart; the
// frozen members are stacked once, and again when the learned member comes
// to own its parameters.
TEST_F(BatchedGpiTest, NativeDsfLibraryEqualsThePerPolicyPath) {
  using native_dsf_stack::Gap;
  using native_dsf_stack::Member;
  using native_dsf_stack::PerPolicy;
  const native::DsfShape shape = native_dsf_stack::Shape();
  for (const char* risk_name : {"neutral", "cvar(0.25)"}) {
    const std::unique_ptr<RiskOperator> owned_risk = Risk(risk_name);
    const RiskOperator& risk = *owned_risk;
    for (int p : {1, 4, 16}) {
      SCOPED_TRACE(::testing::Message() << risk_name << ", P " << p);
      const std::vector<std::unique_ptr<Policy>> library =
          native_dsf_stack::Library(p, 20 + p);
      std::vector<float> learning(shape.NumParams());
      Rng rng(p);
      native::InitDsfNet(shape, rng, learning);
      const std::unique_ptr<NativeDsfPolicy> current =
          Member(shape, learning, /*own=*/false);
      const std::unique_ptr<NativeDsfPolicy> acting =
          Member(shape, learning, /*own=*/false);
      std::vector<const Policy*> policies = native_stack::View(library);
      policies.push_back(current.get());
      policies.push_back(acting.get());
      GpiEvaluator gpi(kA, kD);
      std::vector<double> got(policies.size() * kA);
      int compared = 0;
      for (int k = 0; k < 30; ++k) {
        Observation s;
        for (int i = 0; i < kObs; ++i) {
          s.x.push_back(float(rng.Uniform(-2, 2)));
        }
        std::vector<double> w(kD);
        for (double& x : w) x = rng.Uniform(0, 1);
        // the learner's update and a fresh draw of the acting fractions
        for (float& x : learning) x += float(rng.Uniform(-0.01, 0.01));
        acting->ResampleFractions(rng);
        gpi.LibraryValues(policies, s, w, risk, got);
        const std::vector<double> want = PerPolicy(policies, s, w, risk);
        for (size_t i = 0; i < want.size(); ++i) {
          EXPECT_NEAR(got[i], want[i], 1e-5 * std::max(1.0, std::abs(want[i])))
              << "call " << k << ", policy " << i / kA << ", action " << i % kA;
        }
        const GpiChoice choice = gpi.Choose(policies, s, w, risk);
        const GpiChoice expected =
            GpiArgmax(want, static_cast<int>(policies.size()), kA);
        if (Gap(want) > 1e-4) {
          EXPECT_EQ(choice.action, expected.action) << "call " << k;
          EXPECT_EQ(choice.policy, expected.policy) << "call " << k;
          ++compared;
        }
        EXPECT_NEAR(choice.value, expected.value,
                    1e-5 * std::max(1.0, std::abs(expected.value)));
        // Choose(library, extra) with the acting view apart: the same set
        const GpiChoice apart =
            gpi.Choose(std::span<const Policy* const>(policies).first(p + 1),
                       *acting, s, w, risk);
        EXPECT_EQ(apart.action, choice.action);
        EXPECT_EQ(apart.policy, choice.policy);
      }
      EXPECT_GT(compared, 20);
      EXPECT_EQ(gpi.native_restacks(), 1);

      // FinishTask: the learned member gets its own copy, and is stacked.
      current->Own(std::make_shared<const std::vector<float>>(learning));
      Observation s;
      s.x.assign(kObs, 0.5f);
      const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
      gpi.LibraryValues(policies, s, w, risk, got);
      const std::vector<double> want = PerPolicy(policies, s, w, risk);
      for (size_t i = 0; i < want.size(); ++i) {
        EXPECT_NEAR(got[i], want[i], 1e-5 * std::max(1.0, std::abs(want[i])));
      }
      EXPECT_EQ(gpi.native_restacks(), 2);
    }
  }
}

// Two stacked members with the same parameters tie on every action: the
// choice goes to the lower of the two, as GpiArgmax's rule, ahead of a
// member that is lower everywhere (its head bias lowered by 100).
TEST_F(BatchedGpiTest, NativeDsfStackBreaksTiesAsGpiArgmax) {
  const native::DsfShape shape = native_dsf_stack::Shape();
  std::vector<float> a(shape.NumParams()), low(shape.NumParams());
  Rng rng(7);
  native::InitDsfNet(shape, rng, a);
  native::InitDsfNet(shape, rng, low);
  float* bias = low.data() + shape.BiasOffset(native::DsfShape::kHead);
  for (int j = 0; j < shape.out(); ++j) bias[j] -= 100.0f;
  const auto lowest = native_dsf_stack::Member(shape, low, true);
  const auto twin0 = native_dsf_stack::Member(shape, a, true);
  const auto twin1 = native_dsf_stack::Member(shape, a, true);
  const std::vector<const Policy*> policies = {lowest.get(), twin0.get(),
                                               twin1.get()};
  for (const char* risk_name : {"neutral", "cvar(0.25)"}) {
    const std::unique_ptr<RiskOperator> owned_risk = Risk(risk_name);
    const RiskOperator& risk = *owned_risk;
    GpiEvaluator gpi(kA, kD);
    for (int k = 0; k < 20; ++k) {
      Observation s;
      for (int i = 0; i < kObs; ++i) s.x.push_back(float(rng.Uniform(-2, 2)));
      const std::vector<double> w = {0.4, 0.3, 0.2, 0.1};
      std::vector<double> values(3 * kA);
      gpi.LibraryValues(policies, s, w, risk, values);
      for (int act = 0; act < kA; ++act) {
        EXPECT_EQ(values[kA + act], values[2 * kA + act]) << risk_name;
      }
      const GpiChoice choice = gpi.Choose(policies, s, w, risk);
      EXPECT_EQ(choice.policy, 1) << risk_name;
      EXPECT_EQ(choice.action, GpiArgmax(values, 3, kA).action);
    }
    EXPECT_EQ(gpi.native_restacks(), 1);
  }
}

// A library of native DSF policies of two shapes, of two K, or mixed with
// a native SF policy, is evaluated one policy at a time: the very values of
// the per-policy path, and nothing stacked.
TEST_F(BatchedGpiTest, MixedNativeDsfLibrariesTakeThePerPolicyPath) {
  const std::unique_ptr<RiskOperator> owned_risk = Risk("cvar(0.25)");
  const RiskOperator& risk = *owned_risk;
  const native::DsfShape shape = native_dsf_stack::Shape();
  const native::DsfShape wide = native_dsf_stack::Shape(2 * kH);
  Rng rng(9);
  std::vector<float> p0(shape.NumParams()), p1(wide.NumParams());
  native::InitDsfNet(shape, rng, p0);
  native::InitDsfNet(wide, rng, p1);
  const auto narrow = native_dsf_stack::Member(shape, p0, true);
  const auto other_shape = native_dsf_stack::Member(wide, p1, true);
  const auto other_k = native_dsf_stack::Member(shape, p0, true, 2 * kK);
  const std::vector<std::unique_ptr<Policy>> sf =
      native_stack::NativeLibrary(1, 3);
  const std::vector<std::vector<const Policy*>> libraries = {
      {narrow.get(), other_shape.get()},
      {narrow.get(), other_k.get()},
      {narrow.get(), sf[0].get()}};
  for (const std::vector<const Policy*>& policies : libraries) {
    GpiEvaluator gpi(kA, kD);
    Observation s;
    for (int i = 0; i < kObs; ++i) s.x.push_back(float(rng.Uniform(-2, 2)));
    const std::vector<double> w = {0.4, 0.3, 0.2, 0.1};
    std::vector<double> got(policies.size() * kA);
    gpi.LibraryValues(policies, s, w, risk, got);
    EXPECT_EQ(got, native_dsf_stack::PerPolicy(policies, s, w, risk));
    EXPECT_EQ(gpi.native_restacks(), 0);
  }
}

}  // namespace
}  // namespace dsf
