// One DSFDQN update (Algorithm 1, lines 13-16) at the Reacher defaults of
// docs/design.md §5.2 — obs 6, A 9, D 4, H 256, batch 256, N = M = K = 32 — for
// each fraction kind, with achieved GFLOP/s next to the sgemm peak
// (bench/flops.h). The replay buffer is filled with random transitions
// first; each iteration samples a minibatch and runs the whole update
// (target action, target, loss, backward, Adam, target update, and for
// "proposed" the fraction loss and the proposal net's step).
//
// Threads: TorchThreadsConfig defaults, or DSF_INTRA_OP / DSF_OPENBLAS from
// the environment (as dgpi_bench). Times and rates are wall-clock.
//
// Memory: glibc gives freed blocks above its mmap threshold (adaptive, 128
// KiB up to 32 MiB) back to the kernel, and libtorch frees every
// intermediate tensor of an update ([B, N, H] is 8 MiB), so each update
// page-faults them in again. The learner keeps freed memory in the heap
// (KeepTensorBuffersInHeap, nn/threads.h). Measured on the loaded 2-core
// dev machine (fixed, one intra-op thread, CPU time per update, alternating
// runs): 108-138 ms with glibc's defaults, 98-103 ms with the heap kept.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr int kObs = 6, kA = 9, kD = 4, kH = 256, kB = 256, kN = 32;
constexpr int kCos = 64, kProposalHidden = 128;

// FLOPs of one update (a multiply-add is 2), counting the matrix products
// only — the elementwise work (cos, ReLU, Hadamard, the B·M·N·D quantile
// loss) is memory-bound and not counted. R = B·N rows go through the
// post-embedding layers, which dominate; backward of a layer costs 2× its
// forward (input and weight gradients), 1× where no input gradient is
// needed (the τ-embedding reads cos(π i τ), the torso reads observations).
//   online, R rows:   τ-emb 2·2RCH, hidden 3·2RHH, gathered head 3·2RHD
//   torso:            online 2·2BOH, s' online + target 2·2BOH
//   target action:    R rows at K midpoints, τ-emb 2RCH + hidden 2RHH,
//                     head scalarized with w: 2BHA
//   target, R rows:   τ-emb 2RCH + hidden 2RHH + gathered head 2RHD
//   proposed only:    interior edges, B(N−1) rows, forward as the target;
//                     proposal net (H → P → P → N) forward + backward on s
//                     (3×, 2× for its first layer) and forward on s' for
//                     the target fractions; the target action is taken at
//                     the proposal for s' (the same proposal forward), so
//                     its head is the full one, 2RHAD, not scalarized
double UpdateFlops(bool proposed) {
  const double b = kB, n = kN, h = kH, c = kCos, d = kD, a = kA, o = kObs;
  const double r = b * n;
  const double row_fwd = 2.0 * (c * h + h * h);  // τ-emb + hidden per row
  double f = 0.0;
  f += 2.0 * 2.0 * r * c * h + 3.0 * 2.0 * r * h * h + 3.0 * 2.0 * r * h * d;
  f += 2.0 * 2.0 * b * o * h + 2.0 * 2.0 * b * o * h;
  f += r * row_fwd + 2.0 * b * h * a;
  f += r * row_fwd + 2.0 * r * h * d;
  if (proposed) {
    const double edges = b * (n - 1);
    const double p = kProposalHidden;
    f += edges * (row_fwd + 2.0 * h * d);
    const double layer1 = 2.0 * b * h * p, rest = 2.0 * b * (p * p + p * n);
    f += 2.0 * layer1 + 3.0 * rest;  // online s, forward + backward
    f += layer1 + rest;              // s', forward
    // target action at the proposal for s': the full head
    f += 2.0 * r * h * a * d - 2.0 * b * h * a;
  }
  return f;
}

void BM_DsfUpdate(benchmark::State& state, const std::string& fractions) {
  const TorchThreadsConfig& threads = bench::SetBenchThreads();
  state.counters["intra_op"] = threads.intra_op;
  state.counters["openblas"] = threads.openblas;
  const auto risk = std::move(MakeRiskOperator("neutral").value());
  EnvSpec spec;
  spec.name = "reacher";
  spec.obs_dim = kObs;
  spec.num_actions = kA;
  spec.feature_dim = kD;
  spec.gamma = 0.9;
  DsfdqnConfig config;
  config.network.hidden = kH;
  config.network.num_cosines = kCos;
  config.train.batch_size = kB;
  config.train.replay.capacity = 20000;
  config.train.learning_starts = 1 << 30;  // the loop below runs updates
  config.fractions = fractions;
  config.num_quantiles = kN;
  config.target_quantiles = kN;
  config.eval_quantiles = kN;
  config.proposal.num_fractions = kN;
  // the libtorch update (the README's numbers); dsf_engine_bench sets the
  // native engine, the default, beside it
  config.engine = "torch";
  DsfdqnLearner learner(config, spec, *risk);
  const std::vector<double> w = {0.25, 0.25, 0.25, 0.25};
  learner.BeginTask(w);

  // random transitions
  Rng rng(1);
  Observation obs, next;
  obs.x.resize(kObs);
  next.x.resize(kObs);
  std::vector<double> phi(kD);
  for (int i = 0; i < 10000; ++i) {
    for (float& x : obs.x) x = static_cast<float>(rng.Uniform(-1.0, 1.0));
    for (float& x : next.x) x = static_cast<float>(rng.Uniform(-1.0, 1.0));
    for (double& x : phi) x = rng.Uniform(-1.0, 1.0);
    learner.Observe({obs, rng.UniformInt(kA), phi, next, rng.Bernoulli(0.02)},
                    rng);
  }
  for (int i = 0; i < 3; ++i) learner.Update(rng);  // warm-up

  for (auto _ : state) learner.Update(rng);
  bench::ReportFlops(state, UpdateFlops(fractions == "proposed"));
  state.counters["GFLOP/update"] = UpdateFlops(fractions == "proposed") / 1e9;
}

BENCHMARK_CAPTURE(BM_DsfUpdate, fixed, std::string("fixed"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3.0);
BENCHMARK_CAPTURE(BM_DsfUpdate, sampled, std::string("sampled"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3.0);
BENCHMARK_CAPTURE(BM_DsfUpdate, proposed, std::string("proposed"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3.0);

}  // namespace
}  // namespace dsf
