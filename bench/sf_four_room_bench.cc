// SFDQN + GPI on FourRoom, native engine (docs/design.md §10): the first
// three OLS iterations (w = e₁, e₂, e₃, libraries of 0, 1 and 2 finished
// policies) at the Reacher hyper-parameters: MLP 256 × 256, batch 256,
// Adam lr 1e-3, one update per step, hard target copies every 500 updates,
// GPI target action over the library, ε = 0.05, acting GPI over the
// library and the current policy. The Python SFOLS reference does about
// 300 steps/s on this work.
//
// Printed per task: environment steps per second once updates run (from
// step kFrom of each task to its end), the best over kRounds rounds of the
// three tasks from a fresh learner. Next to them the bound that the
// update's FLOPs (bench/flops.h's count, as sfdqn_bench's UpdateFlops) put
// on steps/s at the sgemm peak of the same run (a 1024³ cblas_sgemm
// through native::Gemm, the engine's own call, best of three before and
// after every task), and which target holds for each task: ≥ 750 steps/s,
// or, where that bound is below 750 / 0.8, ≥ 80% of it.
//
//   build/bench/sf_four_room_bench [steps per task, default 3000]
//
// Threads: DSF_OPENBLAS (environment variable) overrides the default 2
// OpenBLAS threads.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/nn/native/kernels.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr int kRounds = 3;
constexpr int64_t kFrom = 500;  // past learning_starts (256)
constexpr double kTarget = 750.0;
constexpr double kShareOfBound = 0.8;

SfdqnConfig ReacherHyperParameters() {
  SfdqnConfig config;
  config.engine = "native";
  config.network.hidden = 256;
  config.network.hidden_layers = 2;
  config.train.lr = 1e-3;
  config.train.batch_size = 256;
  config.train.updates_per_step = 1;
  config.train.target_update = "hard";
  config.train.target_every = 500;
  config.train.target_action = "gpi";
  config.train.replay.capacity = 1000000;
  return config;
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
      .count();
}

// The best of three 1024³ sgemms, in GFLOP/s.
double SgemmGflops() {
  constexpr int n = 1024;
  static std::vector<float> a(size_t{n} * n, 0.5f), b(size_t{n} * n, 0.25f),
      c(size_t{n} * n);
  double best = 0.0;
  for (int k = 0; k < 3; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    native::Gemm(false, false, n, n, n, 1.0f, a.data(), b.data(), 0.0f,
                 c.data());
    best = std::max(best, 2.0 * n * n * n / SecondsSince(t0) / 1e9);
  }
  return best;
}

struct Round {
  double rate[3] = {0, 0, 0};  // steps/s of each task from kFrom on
  double peak = 0.0;           // best sgemm GFLOP/s around the tasks
};

Round RunRound(int64_t steps) {
  std::unique_ptr<Environment> env = MakeFourRoom();
  std::unique_ptr<RiskOperator> risk =
      std::move(MakeRiskOperator("neutral").value());
  SfdqnLearner learner(ReacherHyperParameters(), env->Spec());
  Library library;
  TrainTaskConfig train;
  train.steps = steps;
  train.epsilon = 0.05;
  train.log_every = kFrom;
  Rng rng(1);
  Round out;
  out.peak = SgemmGflops();
  for (int task = 0; task < 3; ++task) {
    std::vector<double> w(3, 0.0);
    w[task] = 1.0;
    std::chrono::steady_clock::time_point t_from;
    TrainTask(*env, learner, library, w, *risk, train, rng,
              [&](const TrainProgress& p) {
                if (p.step == kFrom) t_from = std::chrono::steady_clock::now();
              });
    out.rate[task] = (steps - kFrom) / SecondsSince(t_from);
    library.Add(learner.FinishTask());
    out.peak = std::max(out.peak, SgemmGflops());
  }
  return out;
}

}  // namespace
}  // namespace dsf

int main(int argc, char** argv) {
  const int64_t steps = argc > 1 ? std::atoll(argv[1]) : 3000;
  if (steps <= dsf::kFrom) {
    std::fprintf(stderr, "steps per task must exceed %lld\n",
                 static_cast<long long>(dsf::kFrom));
    return 1;
  }
  const dsf::TorchThreadsConfig& threads = dsf::bench::SetBenchThreads();
  dsf::Round best;
  for (int r = 0; r < dsf::kRounds; ++r) {
    const dsf::Round round = dsf::RunRound(steps);
    for (int t = 0; t < 3; ++t) {
      best.rate[t] = std::max(best.rate[t], round.rate[t]);
    }
    best.peak = std::max(best.peak, round.peak);
    std::printf("round %d: %.0f / %.0f / %.0f steps/s, sgemm %.1f GFLOP/s\n",
                r + 1, round.rate[0], round.rate[1], round.rate[2],
                round.peak);
  }
  // FourRoom: obs 14, A 4, D 3; H 256 × 2, B 256.
  const double flops = dsf::bench::SfUpdateFlops(256, 14, 4, 3, 256, 2);
  const double bound = best.peak * 1e9 / flops;
  const bool bound_lower = bound * dsf::kShareOfBound < dsf::kTarget;
  std::printf(
      "\nSFDQN + GPI on FourRoom, native engine, the first 3 OLS iterations "
      "(%lld steps each, rate from step %lld; best of %d rounds; openblas "
      "%d threads)\n"
      "  update %.1f MFLOP; sgemm peak %.1f GFLOP/s -> bound %.0f steps/s, "
      "80%% of it %.0f\n",
      static_cast<long long>(steps), static_cast<long long>(dsf::kFrom),
      dsf::kRounds, threads.openblas, flops / 1e6, best.peak, bound,
      dsf::kShareOfBound * bound);
  std::printf("  %-6s %8s %10s %12s  %s\n", "task", "library", "steps/s",
              "of bound", "target");
  for (int t = 0; t < 3; ++t) {
    const double rate = best.rate[t];
    const char* met;
    if (rate >= dsf::kTarget) {
      met = ">= 750 steps/s: met";
    } else if (bound_lower && rate >= dsf::kShareOfBound * bound) {
      met = ">= 80% of the FLOP bound (bound below 750/0.8): met";
    } else if (bound_lower) {
      met = ">= 80% of the FLOP bound (bound below 750/0.8): NOT met";
    } else {
      met = ">= 750 steps/s: NOT met";
    }
    std::printf("  %-6d %8d %10.0f %11.1f%%  %s\n", t + 1, t, rate,
                100.0 * rate / bound, met);
  }
  return 0;
}
