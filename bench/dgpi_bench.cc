// (D)GPI action selection over a library of network policies (docs/design.md
// §10) at the Reacher defaults: obs 6, A = 9, D = 4, H = 256,
// K = 32 evaluation quantiles, n_cos = 64; P = 1, 4, 16 policies; a batch of
// 1 or 256 observations per call.
//
//   BM_DgpiBatched/P/B        BatchedGpiEvaluator::Choose: one stacked
//                             forward for all P (the τ-embedding of the K
//                             midpoints cached between calls), then sort,
//                             scalarization, risk value, argmax.
//   BM_DgpiSeparate/P/B       P separate calls: each policy's own network
//                             forward at batch B (τ-embedding of B·K rows,
//                             as DsfNetwork::forward does), the same
//                             reduction per policy, then argmax.
//   BM_DgpiPerPolicyPath/P    the path GpiEvaluator took before batching,
//                             B = 1: per policy Quantiles() + RiskValue.
//   BM_DgpiFqf*               the same for FQF policies (fractions =
//                             "proposed"), each evaluated at its proposal
//                             net's K fractions for each observation: the
//                             batched call runs the stacked torso, P
//                             proposal forwards, one stacked τ-embedding of
//                             P·B·K rows and the head; the separate calls
//                             do the same per policy.
//   BM_Gpi*                   the same for SF policies (ψᵀw).
//   BM_GpiNative/P            GpiEvaluator::Choose at batch 1 over P native
//                             SF policies (agents/deep_policy.h
//                             NativeSfPolicy, frozen): one stacked native
//                             forward (gpi.cc, nn/native/mlp.h StackedMlp).
//   BM_GpiNativePerPolicyPath/P  the same library one policy at a time
//                             (each NativeSfPolicy::Psi, its own gemvs).
//   BM_DgpiNative/P/H/cvar    GpiEvaluator::Choose at batch 1 over P native
//                             DSF policies (agents/native_dsf_policy.h,
//                             frozen) at K midpoints: one stack (gpi.cc,
//                             nn/native/dsf_stack.h: one torso gemv, the
//                             midpoints' τ-embeddings kept from the
//                             stacking, per policy the Hadamard product,
//                             hidden layer and head; the head on the mean
//                             over K when neutral). H 64 with K 8 is the
//                             main job's network (configs/main_reacher.toml),
//                             H 256 with K 32 the Reacher defaults above;
//                             C 64; neutral (cvar 0) or CVaR(0.25) (cvar 1).
//   BM_DgpiNativePerPolicyPath/P/H/cvar  the same library one policy at a
//                             time (each NativeDsfPolicy's own forward with
//                             its τ-embedding, every action's quantiles,
//                             sort, RiskValue).
//   BM_DgpiNativeHidden/H     one network's Hadamard product and hidden
//                             layer at K rows (DsfStack::Features, P = 1):
//                             the part of BM_DgpiNative that every policy
//                             repeats with its own weights.
//   BM_DgpiNativeTarget/P/cvar/stacked  the library part of the native
//                             DSFDQN gpi target action (nn/native/
//                             dsf_engine.h) at the main job's sizes, batch
//                             64 at K 8: the running max over P networks'
//                             DsfRiskValues at s', stacked (1: DsfStack,
//                             the engine's path, its Holds check included)
//                             or each network's own DsfTorso and
//                             DsfFeatures at B·K rows (0: the loop the
//                             stack replaced).
//
// GFLOP/s counts 2·m·n·k per matmul actually run plus one per Hadamard
// product element; bias adds, ReLU, the cosines, sort and the scalarization
// (each O(B·K·(H + A·D)), under 1% of the count) are left out. The cached
// τ-embedding of BM_DgpiBatched costs nothing per call, so it is not
// counted; BM_DgpiSeparate's is. Risk operator: CVaR(0.25) for DSF.
// Times and rates are wall-clock (UseRealTime): libtorch's pool runs on
// other threads than the one Google Benchmark times.
//
// Threads: TorchThreadsConfig's defaults (intra_op 2, OpenBLAS 1), or
// DSF_INTRA_OP / DSF_OPENBLAS from the environment, e.g. DSF_INTRA_OP=1
// on a loaded machine, where a pool thread that is descheduled stalls
// every parallel region.
#include <benchmark/benchmark.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/algorithms/batched_gpi.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/nn/native/dsf_engine.h"
#include "dsf/nn/native/dsf_net.h"
#include "dsf/nn/native/dsf_stack.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr int kObs = 6;
constexpr int kA = 9;
constexpr int kD = 4;
constexpr int kH = 256;
constexpr int kK = 32;
constexpr int kCos = 64;

struct Setup {
  std::vector<std::unique_ptr<Policy>> owned;
  std::vector<const Policy*> policies;
  torch::Tensor obs;                  // [B, obs]
  std::vector<Observation> obs_list;  // the same rows
  std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
  std::unique_ptr<RiskOperator> risk;
};

// The library a benchmark evaluates: SF networks (GPI, neutral), DSF
// networks at K midpoints or FQF networks at their proposals (DGPI,
// CVaR(0.25)).
enum class Library { kSf, kDsf, kFqf };

Setup MakeSetup(Library kind, int p, int b) {
  bench::SetBenchThreads();
  Setup s;
  for (int i = 0; i < p; ++i) {
    SeedTorchForTask(1, i);
    if (kind == Library::kFqf) {
      FractionProposalConfig proposal;
      proposal.num_fractions = kK;
      s.owned.push_back(std::make_unique<DsfNetPolicy>(
          DsfNetwork(kObs, kA, kD), std::vector<double>(kD, 0.25),
          FractionProposalNet(kH, proposal)));
    } else if (kind == Library::kDsf) {
      s.owned.push_back(std::make_unique<DsfNetPolicy>(
          DsfNetwork(kObs, kA, kD), std::vector<double>(kD, 0.25), kK));
    } else {
      s.owned.push_back(std::make_unique<SfNetPolicy>(
          SfNetwork(kObs, kA, kD), std::vector<double>(kD, 0.25)));
    }
    s.policies.push_back(s.owned.back().get());
  }
  torch::manual_seed(2);
  s.obs = torch::randn({b, kObs});
  for (int r = 0; r < b; ++r) {
    Observation o;
    for (int i = 0; i < kObs; ++i) o.x.push_back(s.obs[r][i].item<float>());
    s.obs_list.push_back(o);
  }
  s.risk = std::move(
      MakeRiskOperator(kind == Library::kSf ? "neutral" : "cvar(0.25)")
          .value());
  return s;
}

// FLOPs of one DSF forward of one policy at batch b (see the header).
double DsfFlops(double b, bool tau_embedding) {
  const double per_row = 2.0 * kObs * kH;            // torso
  const double per_quantile = kH                     // Hadamard
                              + 2.0 * kH * kH        // hidden
                              + 2.0 * kH * kA * kD;  // head
  const double embed = tau_embedding ? 2.0 * kCos * kH : 0.0;
  return b * (per_row + kK * (per_quantile + embed));
}

// FLOPs of one FQF policy at batch b: the DSF forward with its τ-embedding
// and the proposal net H → 128 → 128 → K.
double FqfFlops(double b) {
  const double proposal = 2.0 * (kH * 128.0 + 128.0 * 128.0 + 128.0 * kK);
  return DsfFlops(b, true) + b * proposal;
}

// FLOPs of one SF forward of one policy at batch b: obs → H → H → A·D.
double SfFlops(double b) {
  return b * 2.0 * (kObs * kH + kH * kH + kH * kA * kD);
}

// FLOPs of one policy of `kind` at batch b; `shared_embedding`: the
// batched DSF path embeds the K midpoints once for the whole stack.
double PolicyFlops(Library kind, double b, bool shared_embedding) {
  switch (kind) {
    case Library::kSf:
      return SfFlops(b);
    case Library::kDsf:
      return DsfFlops(b, !shared_embedding);
    case Library::kFqf:
      return FqfFlops(b);
  }
  return 0;
}

// The batched evaluator over the whole library at batch b.
void Batched(benchmark::State& state, Library kind) {
  const int p = state.range(0), b = state.range(1);
  Setup s = MakeSetup(kind, p, b);
  BatchedGpiEvaluator gpi;
  std::vector<GpiChoice> out(b);
  if (!gpi.Sync(s.policies)) {
    state.SkipWithError("the library did not stack");
    return;
  }
  gpi.Choose(s.policies, s.obs, s.w, *s.risk, out);  // warm buffers
  for (auto _ : state) {
    gpi.Choose(s.policies, s.obs, s.w, *s.risk, out);
    benchmark::DoNotOptimize(out.data());
  }
  bench::ReportFlops(state,
                     p * PolicyFlops(kind, b, /*shared_embedding=*/true));
}

// GpiEvaluator's per-policy path (what a mixed library takes) at batch 1.
void PerPolicyPath(benchmark::State& state, Library kind) {
  const int p = state.range(0);
  Setup s = MakeSetup(kind, p, 1);
  GpiEvaluator gpi(kA, kD);
  std::vector<double> values(static_cast<size_t>(p) * kA);
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      gpi.ActionValues(*s.policies[i], s.obs_list[0], s.w, *s.risk,
                       std::span<double>(values).subspan(i * kA, kA));
    }
    const GpiChoice c = GpiArgmax(values, p, kA);
    benchmark::DoNotOptimize(c.action);
  }
  bench::ReportFlops(state,
                     p * PolicyFlops(kind, 1, /*shared_embedding=*/false));
}

// One policy's values one [B, 1, A] into slot i of values [B, P, A].
void ScatterPolicy(std::span<const double> one, int i, int p, int b,
                   std::span<double> values) {
  for (int r = 0; r < b; ++r) {
    std::copy_n(one.data() + r * kA, kA,
                values.data() + (static_cast<size_t>(r) * p + i) * kA);
  }
}

// The (D)GPI choice of each observation from values [B, P, A].
void ChooseEach(std::span<const double> values, int p, int b,
                std::span<GpiChoice> out) {
  for (int r = 0; r < b; ++r) {
    out[r] = GpiArgmax(values.subspan(static_cast<size_t>(r) * p * kA, p * kA),
                       p, kA);
  }
}

void BM_DgpiBatched(benchmark::State& state) { Batched(state, Library::kDsf); }

void BM_DgpiSeparate(benchmark::State& state) {
  const int p = state.range(0), b = state.range(1);
  Setup s = MakeSetup(Library::kDsf, p, b);
  const Fractions& f = s.policies[0]->EvalFractions();
  const BinWeightCache weights(*s.risk, f.tau, f.tau_hat);
  std::vector<double> one(static_cast<size_t>(b) * kA);         // [B, 1, A]
  std::vector<double> values(static_cast<size_t>(b) * p * kA);  // [B, P, A]
  std::vector<double> scratch;
  std::vector<GpiChoice> out(b);
  c10::InferenceMode guard;
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      const auto& policy = static_cast<const DsfNetPolicy&>(*s.policies[i]);
      const torch::Tensor q =
          const_cast<DsfNetwork&>(policy.network())
              ->forward(s.obs, policy.eval_tau().expand({b, kK}))
              .contiguous();  // [B, K, A, D]
      DgpiValues(q.data_ptr<float>(), 1, b, kK, kA, kD, s.w, weights, scratch,
                 one);
      ScatterPolicy(one, i, p, b, values);
    }
    ChooseEach(values, p, b, out);
    benchmark::DoNotOptimize(out.data());
  }
  bench::ReportFlops(state, p * DsfFlops(b, true));
}

void BM_DgpiPerPolicyPath(benchmark::State& state) {
  PerPolicyPath(state, Library::kDsf);
}

void BM_DgpiFqfBatched(benchmark::State& state) {
  Batched(state, Library::kFqf);
}

void BM_DgpiFqfSeparate(benchmark::State& state) {
  const int p = state.range(0), b = state.range(1);
  Setup s = MakeSetup(Library::kFqf, p, b);
  std::vector<double> one(static_cast<size_t>(b) * kA);         // [B, 1, A]
  std::vector<double> values(static_cast<size_t>(b) * p * kA);  // [B, P, A]
  std::vector<double> tau(static_cast<size_t>(b) * (kK + 1));
  std::vector<double> tau_hat(static_cast<size_t>(b) * kK);
  std::vector<double> scratch;
  std::vector<GpiChoice> out(b);
  c10::InferenceMode guard;
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      const auto& policy = static_cast<const DsfNetPolicy&>(*s.policies[i]);
      DsfNetwork& net = const_cast<DsfNetwork&>(policy.network());
      const torch::Tensor e = net->Embed(s.obs);  // [B, H]
      const ProposedFractions f =
          const_cast<FractionProposalNet&>(policy.proposal())->forward(e);
      const torch::Tensor q =
          net->Quantiles(e, f.tau_hat).contiguous();  // [B, K, A, D]
      ProposedFractionsInDouble(f.tau, tau, tau_hat);
      DgpiValuesAt(q.data_ptr<float>(), 1, b, kK, kA, kD, s.w, *s.risk, tau,
                   tau_hat, scratch, one);
      ScatterPolicy(one, i, p, b, values);
    }
    ChooseEach(values, p, b, out);
    benchmark::DoNotOptimize(out.data());
  }
  bench::ReportFlops(state, p * FqfFlops(b));
}

void BM_GpiBatched(benchmark::State& state) { Batched(state, Library::kSf); }

void BM_GpiSeparate(benchmark::State& state) {
  const int p = state.range(0), b = state.range(1);
  Setup s = MakeSetup(Library::kSf, p, b);
  std::vector<double> one(static_cast<size_t>(b) * kA);
  std::vector<double> values(static_cast<size_t>(b) * p * kA);
  std::vector<GpiChoice> out(b);
  c10::InferenceMode guard;
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      const auto& policy = static_cast<const SfNetPolicy&>(*s.policies[i]);
      const torch::Tensor psi =
          const_cast<SfNetwork&>(policy.network())->forward(s.obs).contiguous();
      GpiValues(psi.data_ptr<float>(), 1, b, kA, kD, s.w, one);  // [B, 1, A]
      ScatterPolicy(one, i, p, b, values);
    }
    ChooseEach(values, p, b, out);
    benchmark::DoNotOptimize(out.data());
  }
  bench::ReportFlops(state, p * SfFlops(b));
}

void BM_GpiPerPolicyPath(benchmark::State& state) {
  PerPolicyPath(state, Library::kSf);
}

// P frozen native SF policies of the same sizes (obs → H → H → A·D).
struct NativeSetup {
  explicit NativeSetup(int p) {
    bench::SetBenchThreads();
    const native::MlpShape shape{kObs, kH, 2, kA * kD};
    Rng rng(1);
    for (int i = 0; i < p; ++i) {
      auto params = std::make_shared<std::vector<float>>(shape.NumParams());
      native::InitMlp(shape, rng, *params);
      auto policy = std::make_unique<NativeSfPolicy>(
          shape, kA, *params, std::vector<double>(kD, 0.25));
      policy->Own(params);
      policies.push_back(policy.get());
      owned.push_back(std::move(policy));
    }
    for (int i = 0; i < kObs; ++i) obs.x.push_back(float(rng.Normal()));
    risk = std::move(MakeRiskOperator("neutral").value());
  }
  std::vector<std::unique_ptr<Policy>> owned;
  std::vector<const Policy*> policies;
  Observation obs;
  std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
  std::unique_ptr<RiskOperator> risk;
};

void BM_GpiNative(benchmark::State& state) {
  const int p = state.range(0);
  NativeSetup s(p);
  GpiEvaluator gpi(kA, kD);
  gpi.Choose(s.policies, s.obs, s.w, *s.risk);  // stacks
  for (auto _ : state) {
    const GpiChoice c = gpi.Choose(s.policies, s.obs, s.w, *s.risk);
    benchmark::DoNotOptimize(c.action);
  }
  if (gpi.native_restacks() != 1) state.SkipWithError("not stacked once");
  bench::ReportFlops(state, p * SfFlops(1));
}

void BM_GpiNativePerPolicyPath(benchmark::State& state) {
  const int p = state.range(0);
  NativeSetup s(p);
  GpiEvaluator gpi(kA, kD);
  std::vector<double> values(static_cast<size_t>(p) * kA);
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      gpi.ActionValues(*s.policies[i], s.obs, s.w, *s.risk,
                       std::span<double>(values).subspan(i * kA, kA));
    }
    const GpiChoice c = GpiArgmax(values, p, kA);
    benchmark::DoNotOptimize(c.action);
  }
  bench::ReportFlops(state, p * SfFlops(1));
}

// P frozen native DSF policies of width h at K = h / 8 midpoints (64, 8:
// the main job's; 256, 32: the Reacher defaults), obs 6, A 9, D 4, C 64.
struct NativeDsfSetup {
  NativeDsfSetup(int p, int h, bool cvar)
      : shape{.obs = kObs,
              .actions = kA,
              .features = kD,
              .hidden = h,
              .cosines = kCos},
        k(h / 8) {
    bench::SetBenchThreads();
    Rng rng(1);
    for (int i = 0; i < p; ++i) {
      auto params = std::make_shared<std::vector<float>>(shape.NumParams());
      native::InitDsfNet(shape, rng, *params);
      auto policy = std::make_unique<NativeDsfPolicy>(
          shape, *params, std::vector<double>(kD, 0.25), k);
      policy->Own(params);
      policies.push_back(policy.get());
      owned.push_back(std::move(policy));
    }
    for (int i = 0; i < kObs; ++i) obs.x.push_back(float(rng.Normal()));
    risk = std::move(MakeRiskOperator(cvar ? "cvar(0.25)" : "neutral").value());
  }
  native::DsfShape shape;
  int k;
  std::vector<std::unique_ptr<Policy>> owned;
  std::vector<const Policy*> policies;
  Observation obs;
  std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
  std::unique_ptr<RiskOperator> risk;
};

// FLOPs of one native DSF policy at batch 1 (2 per multiply-add, one per
// Hadamard element): torso, Hadamard, hidden layer and head at K rows, or
// at the mean of h (stacked, neutral); the per-policy path also embeds its
// K fractions (cosines not counted).
double NativeDsfFlops(int h, int k, bool stacked, bool neutral) {
  const double torso = 2.0 * kObs * h;
  const double per_row = h + 2.0 * h * h;
  const double head = 2.0 * h * kA * kD;
  if (!stacked) return torso + k * (per_row + 2.0 * kCos * h + head);
  return torso + k * per_row + (neutral ? head : k * head);
}

void BM_DgpiNative(benchmark::State& state) {
  const int p = state.range(0), h = state.range(1);
  const bool cvar = state.range(2) != 0;
  NativeDsfSetup s(p, h, cvar);
  GpiEvaluator gpi(kA, kD);
  gpi.Choose(s.policies, s.obs, s.w, *s.risk);  // stacks
  for (auto _ : state) {
    const GpiChoice c = gpi.Choose(s.policies, s.obs, s.w, *s.risk);
    benchmark::DoNotOptimize(c.action);
  }
  if (gpi.native_restacks() != 1) state.SkipWithError("not stacked once");
  bench::ReportFlops(state, p * NativeDsfFlops(h, s.k, true, !cvar));
}

void BM_DgpiNativePerPolicyPath(benchmark::State& state) {
  const int p = state.range(0), h = state.range(1);
  const bool cvar = state.range(2) != 0;
  NativeDsfSetup s(p, h, cvar);
  GpiEvaluator gpi(kA, kD);
  std::vector<double> values(static_cast<size_t>(p) * kA);
  for (auto _ : state) {
    for (int i = 0; i < p; ++i) {
      gpi.ActionValues(*s.policies[i], s.obs, s.w, *s.risk,
                       std::span<double>(values).subspan(i * kA, kA));
    }
    const GpiChoice c = GpiArgmax(values, p, kA);
    benchmark::DoNotOptimize(c.action);
  }
  bench::ReportFlops(state, p * NativeDsfFlops(h, s.k, false, !cvar));
}

void BM_DgpiNativeHidden(benchmark::State& state) {
  const int h = state.range(0);
  NativeDsfSetup s(1, h, false);
  const auto& policy = static_cast<const NativeDsfPolicy&>(*s.policies[0]);
  const std::vector<std::span<const float>> params = {policy.params()};
  const Fractions mid = FixedFractions(s.k);
  const std::vector<float> tau(mid.tau_hat.begin(), mid.tau_hat.end());
  native::DsfStack stack;
  stack.Assign(s.shape, params, tau, 1);
  stack.Torso(s.obs.x.data(), 1);
  for (auto _ : state) {
    const float* f = stack.Features(0, 1);
    benchmark::DoNotOptimize(f);
    benchmark::ClobberMemory();
  }
  bench::ReportFlops(state, s.k * (h + 2.0 * h * h));
}

void BM_DgpiNativeTarget(benchmark::State& state) {
  const int p = state.range(0);
  const bool cvar = state.range(1) != 0, stacked = state.range(2) != 0;
  constexpr int kB = 64, kHid = 64, kQ = 8;
  NativeDsfSetup s(p, kHid, cvar);
  const Fractions mid = FixedFractions(kQ);
  const BinWeightCache weights(*s.risk, mid.tau, mid.tau_hat);
  std::vector<std::span<const float>> library;
  for (const Policy* policy : s.policies) {
    library.push_back(static_cast<const NativeDsfPolicy&>(*policy).params());
  }
  Rng rng(3);
  std::vector<float> next_obs(kB * kObs), tau;
  for (float& x : next_obs) x = static_cast<float>(rng.Uniform(-1, 1));
  for (int r = 0; r < kB; ++r) {
    tau.insert(tau.end(), mid.tau_hat.begin(), mid.tau_hat.end());
  }
  const std::vector<float> w = {0.1f, 0.2f, 0.3f, 0.4f};
  native::DsfRiskValues risk_values(s.shape, weights, kB);
  native::DsfActivations acts(s.shape, kB * kQ);
  native::DsfStack stack;
  const std::span<const float> k_tau(tau.data(), kQ);
  stack.Assign(s.shape, library, k_tau, kB);
  std::vector<float> e(kB * kHid), v(kB * kA), best(kB * kA);
  for (auto _ : state) {
    std::fill(best.begin(), best.end(), -INFINITY);
    if (stacked) {
      if (!stack.Holds(library, k_tau))
        stack.Assign(s.shape, library, k_tau, kB);
      stack.Torso(next_obs.data(), kB);
    }
    for (int i = 0; i < p; ++i) {
      if (stacked) {
        risk_values.Compute(stack.params(i), stack.Features(i, kB), kB, w,
                            v.data());
      } else {
        native::DsfTorso(s.shape, library[i], next_obs.data(), kB, e.data());
        native::DsfFeatures(s.shape, library[i], e.data(), tau.data(), kB, kQ,
                            acts);
        risk_values.Compute(library[i], acts.features(), kB, w, v.data());
      }
      for (size_t j = 0; j < v.size(); ++j) best[j] = std::max(best[j], v[j]);
    }
    benchmark::DoNotOptimize(best.data());
  }
  // per network and row: the hidden layer, plus the τ-embedding unstacked
  const double row = 2.0 * kHid * kHid + (stacked ? 0.0 : 2.0 * kCos * kHid);
  bench::ReportFlops(state, p * (kB * kQ * row + 2.0 * kB * kObs * kHid));
}

void NativeDsfArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"P", "H", "cvar"});
  for (int cvar : {0, 1}) {
    for (int h : {64, 256}) {
      for (int p : {1, 2, 4, 8, 16}) b->Args({p, h, cvar});
    }
  }
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

void LibraryArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"P", "B"});
  for (int batch : {1, 256}) {
    for (int p : {1, 4, 16}) b->Args({p, batch});
  }
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

void PerPolicyArgs(benchmark::internal::Benchmark* b) {
  b->ArgName("P")->Arg(1)->Arg(4)->Arg(16);
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_DgpiBatched)->Apply(LibraryArgs);
BENCHMARK(BM_DgpiSeparate)->Apply(LibraryArgs);
BENCHMARK(BM_DgpiPerPolicyPath)->Apply(PerPolicyArgs);
BENCHMARK(BM_DgpiFqfBatched)->Apply(LibraryArgs);
BENCHMARK(BM_DgpiFqfSeparate)->Apply(LibraryArgs);
BENCHMARK(BM_GpiBatched)->Apply(LibraryArgs);
BENCHMARK(BM_GpiSeparate)->Apply(LibraryArgs);
BENCHMARK(BM_GpiPerPolicyPath)->Apply(PerPolicyArgs);
BENCHMARK(BM_GpiNative)->Apply(PerPolicyArgs);
BENCHMARK(BM_GpiNativePerPolicyPath)->Apply(PerPolicyArgs);
BENCHMARK(BM_DgpiNative)->Apply(NativeDsfArgs);
BENCHMARK(BM_DgpiNativePerPolicyPath)->Apply(NativeDsfArgs);
BENCHMARK(BM_DgpiNativeTarget)
    ->ArgNames({"P", "cvar", "stacked"})
    ->ArgsProduct({{1, 4, 16}, {0, 1}, {0, 1}})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DgpiNativeHidden)
    ->ArgName("H")
    ->Arg(64)
    ->Arg(256)
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace dsf
