// One DSFDQN update, the native engine (nn/native/dsf_engine.h) against the
// libtorch one, side by side in one run (docs/design.md §10): both are
// DsfdqnLearner::Update (engine = "native" | "torch") on a learner whose
// replay buffer holds the same 20,000 random transitions, so each iteration
// is what an update costs a learner: a uniform minibatch, the fractions,
// the target action (own, neutral: the scalarized-head shortcut), the
// target, the quantile loss ("both"), backward, Adam and the hard target
// schedule.
//
//   main    the main job's sizes (configs/main_reacher.toml): Reacher (obs
//           6, A 9, D 4), H 64, 64 cosines, B 64, N = M = K = 8
//   paper   the paper's: H 256, B 256, N = M = K = 32
//
// each with fixed, sampled and proposed fractions. The program prints
// native / torch speed and each engine's GFLOP/s and share of the sgemm
// peak, from rounds of both updates and a 1024³ sgemm interleaved, the
// fastest of each over the rounds, so that the load of a shared machine
// falls on all three alike. GFLOP/s counts each engine's own matrix
// products (dsf_update_bench.cc's count of the torch update, at these
// sizes; the native engine computes the τ-embedding of the K midpoints of
// the target action once per update instead of once per state, so its
// count is that much smaller for fixed and sampled fractions).
//
// Then end to end, at the main job's sizes (configs/main_reacher.toml's
// DSFDQN: IQN fractions, own target action, replay 20,000, the paper's
// Reacher settings otherwise): TrainTask on the MuJoCo Reacher, acting by
// DGPI over a library of 2 finished policies and the current one (the main
// job's third OLS iteration), one update per step, each engine's
// environment steps per second, the best task of interleaved rounds; and
// the bound the arithmetic puts on the ratio: torch's seconds per step
// over the native update's FLOPs at the sgemm peak of the same run (what
// native/torch would be if the native update ran at the peak and the
// environment step and acting cost nothing).
//
// Threads: DSF_INTRA_OP and DSF_OPENBLAS (environment variables) override
// the TorchThreadsConfig defaults (bench/flops.h).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/registry.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

struct Size {
  const char* name;
  int batch;
  int hidden;
  int quantiles;  // N = M = K
};
constexpr Size kSizes[] = {{"main", 64, 64, 8}, {"paper", 256, 256, 32}};
constexpr int kObs = 6, kA = 9, kD = 4, kCos = 64, kProposalHidden = 128;
constexpr int kTransitions = 20000;

// dsf_update_bench.cc's UpdateFlops for fixed and sampled fractions: 2 per
// multiply-add of the matrix products, R = B·N rows through the
// post-embedding layers (forward 1×, backward 2×, 1× where no input
// gradient is needed), the torsos, the target action's R rows at K
// midpoints with the head scalarized, the target's R rows.
// For proposed fractions (dsf_update_bench.cc): the interior edges' B(N−1)
// rows, the proposal net (H → 128 → 128 → N) forward and backward on s and
// forward on s', and the target action at the proposal for s' with the
// full head.
double UpdateFlops(const Size& s, const std::string& fractions) {
  const double b = s.batch, n = s.quantiles, h = s.hidden, c = kCos, d = kD,
               a = kA, o = kObs;
  const double r = b * n;
  const double row_fwd = 2.0 * (c * h + h * h);
  double f = 0.0;
  f += 2.0 * 2.0 * r * c * h + 3.0 * 2.0 * r * h * h + 3.0 * 2.0 * r * h * d;
  f += 2.0 * 2.0 * b * o * h + 2.0 * 2.0 * b * o * h;
  f += r * row_fwd + 2.0 * b * h * a;
  f += r * row_fwd + 2.0 * r * h * d;
  if (fractions == "proposed") {
    const double edges = b * (n - 1);
    const double p = kProposalHidden;
    f += edges * (row_fwd + 2.0 * h * d);
    const double layer1 = 2.0 * b * h * p, rest = 2.0 * b * (p * p + p * n);
    f += 2.0 * layer1 + 3.0 * rest;
    f += layer1 + rest;
    f += 2.0 * r * h * a * d - 2.0 * b * h * a;
  }
  return f;
}

// The native engine's count: the target action's τ-embedding at the K
// midpoints every state shares is K rows, not B·K (fixed and sampled;
// proposed fractions are each state's own).
double NativeUpdateFlops(const Size& s, const std::string& fractions) {
  double f = UpdateFlops(s, fractions);
  if (fractions != "proposed") {
    f -= (double(s.batch) - 1.0) * s.quantiles * 2.0 * kCos * s.hidden;
  }
  return f;
}

class Side {
 public:
  Side(const Size& size, const std::string& fractions,
       const std::string& engine, const RiskOperator& risk)
      : learner_(Config(size, fractions, engine), Spec(), risk), rng_(2) {
    learner_.BeginTask(std::vector<double>{0.25, 0.25, 0.25, 0.25});
    Rng fill(1);
    Observation s, s2;
    s.x.resize(kObs);
    s2.x.resize(kObs);
    std::vector<double> phi(kD);
    for (int k = 0; k < kTransitions; ++k) {
      for (float& x : s.x) x = static_cast<float>(fill.Uniform(-1, 1));
      for (float& x : s2.x) x = static_cast<float>(fill.Uniform(-1, 1));
      for (double& x : phi) x = fill.Uniform(-1, 1);
      learner_.Observe({s, fill.UniformInt(kA), phi, s2, fill.Bernoulli(0.02)},
                       fill);
    }
    for (int k = 0; k < 5; ++k) Update();  // warm-up
  }
  void Update() { learner_.Update(rng_); }

 private:
  static DsfdqnConfig Config(const Size& size, const std::string& fractions,
                             const std::string& engine) {
    DsfdqnConfig config;
    config.engine = engine;
    config.fractions = fractions;
    config.network.hidden = size.hidden;
    config.network.num_cosines = kCos;
    config.train.batch_size = size.batch;
    config.train.replay.capacity = kTransitions;
    config.train.learning_starts = 1 << 30;  // fill only; updates below
    config.num_quantiles = config.target_quantiles = config.eval_quantiles =
        size.quantiles;
    config.proposal.num_fractions = size.quantiles;
    return config;
  }
  static EnvSpec Spec() {
    EnvSpec spec;
    spec.name = "reacher";
    spec.obs_dim = kObs;
    spec.num_actions = kA;
    spec.feature_dim = kD;
    spec.gamma = 0.9;
    return spec;
  }
  DsfdqnLearner learner_;
  Rng rng_;
};

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
      .count();
}

struct Comparison {
  double torch_seconds = 1e30;   // per update
  double native_seconds = 1e30;  // per update
  double peak_gflops = 0.0;      // 1024³ sgemm
};

// Rounds of a chunk of torch updates, a chunk of native ones and one 1024³
// sgemm, interleaved; the fastest of each over the rounds.
Comparison Compare(const Size& size, const std::string& fractions, int rounds) {
  bench::SetBenchThreads();
  const auto risk = MakeRiskOperator("neutral").value();
  Side torch_side(size, fractions, "torch", *risk);
  Side native_side(size, fractions, "native", *risk);
  const int chunk = size.batch >= 256 ? 2 : 16;
  bench::InterleavedSgemmPeak peak;
  Comparison out;
  for (int r = 0; r < rounds; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < chunk; ++k) torch_side.Update();
    out.torch_seconds = std::min(out.torch_seconds, SecondsSince(t0) / chunk);
    t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < chunk; ++k) native_side.Update();
    out.native_seconds = std::min(out.native_seconds, SecondsSince(t0) / chunk);
    peak.Sample();
  }
  out.peak_gflops = peak.gflops();
  return out;
}

// ---------------------------------------------------------------------------
// End to end on Reacher.

// configs/main_reacher.toml's DSFDQN: paper/base.toml's Reacher settings
// with H 64, N = M = K = 8, batch 64 and a 20,000-transition buffer.
DsfdqnConfig MainJobConfig(const char* engine) {
  DsfdqnConfig config;
  config.engine = engine;
  config.fractions = "sampled";
  config.network.hidden = 64;
  config.network.num_cosines = kCos;
  config.train.batch_size = 64;
  config.train.replay.capacity = 20000;
  config.num_quantiles = config.target_quantiles = config.eval_quantiles = 8;
  return config;
}

// A Reacher run at the main job's sizes with 2 finished policies in its
// library, so that acting is DGPI over 3 (the main job's third OLS
// iteration).
class ReacherRun {
 public:
  ReacherRun(const char* engine, const RiskOperator& risk)
      : env_(std::move(MakeEnvironment("reacher").value())),
        risk_(risk),
        learner_(MainJobConfig(engine), env_->Spec(), risk),
        rng_(1) {
    train_.epsilon = 0.05;
    train_.log_every = 1 << 30;
    train_.steps = 1000;
    for (const std::vector<double>& w :
         {std::vector<double>{1, 0, 0, 0}, std::vector<double>{0, 1, 0, 0}}) {
      TrainTask(*env_, learner_, library_, w, risk_, train_, rng_);
      library_.Add(learner_.FinishTask());
    }
  }
  // One task of `steps` environment steps (its BeginTask included).
  void Train(int64_t steps) {
    train_.steps = steps;
    const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
    TrainTask(*env_, learner_, library_, w, risk_, train_, rng_);
    learner_.FinishTask();
  }

 private:
  std::unique_ptr<Environment> env_;
  const RiskOperator& risk_;
  DsfdqnLearner learner_;
  Library library_;
  TrainTaskConfig train_;
  Rng rng_;
};

struct ReacherComparison {
  double torch_rate = 0.0, native_rate = 0.0;  // env steps/s
  double peak_gflops = 0.0;                     // 1024³ sgemm
};

// Steps per second of each engine, the best task of `rounds` interleaved
// rounds: one task of torch, then two of native, and a 1024³ sgemm.
ReacherComparison CompareReacher(int rounds, int64_t torch_steps,
                                 int64_t native_steps) {
  bench::SetBenchThreads();
  const auto risk = MakeRiskOperator("neutral").value();
  ReacherRun torch_run("torch", *risk), native_run("native", *risk);
  bench::InterleavedSgemmPeak peak;
  ReacherComparison out;
  for (int r = 0; r < rounds; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    torch_run.Train(torch_steps);
    out.torch_rate = std::max(out.torch_rate, torch_steps / SecondsSince(t0));
    for (int k = 0; k < 2; ++k) {
      t0 = std::chrono::steady_clock::now();
      native_run.Train(native_steps);
      out.native_rate =
          std::max(out.native_rate, native_steps / SecondsSince(t0));
    }
    peak.Sample();
  }
  out.peak_gflops = peak.gflops();
  return out;
}

}  // namespace
}  // namespace dsf

int main(int argc, char** argv) {
  int rounds = 30;
  if (argc > 1) rounds = std::max(1, std::atoi(argv[1]));
  const dsf::TorchThreadsConfig& threads = dsf::bench::SetBenchThreads();
  std::printf(
      "DSF update, native against torch: fastest of %d interleaved rounds "
      "(intra_op %d, openblas %d)\n",
      rounds, threads.intra_op, threads.openblas);
  std::printf("  %-6s %-8s %4s %4s %3s %9s %9s %8s %8s %8s %8s %8s %8s\n",
              "size", "fracs", "B", "H", "N", "torch", "native", "native/",
              "torch", "native", "sgemm", "torch", "native");
  std::printf("  %-6s %-8s %4s %4s %3s %9s %9s %8s %8s %8s %8s %8s %8s\n", "",
              "", "", "", "", "us", "us", "torch", "GFLOP/s", "GFLOP/s", "peak",
              "of peak", "of peak");
  struct Row {
    const dsf::Size* size;
    const char* fractions;
    dsf::Comparison c;
  };
  std::vector<Row> rows;
  double peak = 0.0;
  for (const dsf::Size& size : dsf::kSizes) {
    for (const char* fractions : {"fixed", "sampled", "proposed"}) {
      rows.push_back({&size, fractions, dsf::Compare(size, fractions, rounds)});
      peak = std::max(peak, rows.back().c.peak_gflops);
    }
  }
  for (const Row& row : rows) {
    const double tg = dsf::UpdateFlops(*row.size, row.fractions) /
                      row.c.torch_seconds / 1e9;
    const double ng = dsf::NativeUpdateFlops(*row.size, row.fractions) /
                      row.c.native_seconds / 1e9;
    std::printf(
        "  %-6s %-8s %4d %4d %3d %9.1f %9.1f %7.2fx %8.1f %8.1f %8.1f %7.1f%% "
        "%7.1f%%\n",
        row.size->name, row.fractions, row.size->batch, row.size->hidden,
        row.size->quantiles, row.c.torch_seconds * 1e6,
        row.c.native_seconds * 1e6, row.c.torch_seconds / row.c.native_seconds,
        tg, ng, peak, 100.0 * tg / peak, 100.0 * ng / peak);
  }

  constexpr int kReacherRounds = 3;
  constexpr int64_t kTorchSteps = 1000, kNativeSteps = 2000;
  const dsf::ReacherComparison e2e =
      dsf::CompareReacher(kReacherRounds, kTorchSteps, kNativeSteps);
  const dsf::Size& main_size = dsf::kSizes[0];
  const double native_flops = dsf::NativeUpdateFlops(main_size, "sampled");
  // torch's seconds per step over the native update at the sgemm peak
  const double bound =
      (1.0 / e2e.torch_rate) / (native_flops / (e2e.peak_gflops * 1e9));
  std::printf(
      "\nDSFDQN on Reacher at the main job's sizes (H 64, B 64, N = M = K = "
      "8, IQN), DGPI over 3, end to end: best task of %d interleaved rounds "
      "(torch %lld steps, native 2 x %lld)\n"
      "  torch %.0f steps/s, native %.0f steps/s, native/torch %.2fx\n"
      "  bound: torch's %.2f ms per step over the native update's %.1f "
      "MFLOP at the sgemm peak of %.1f GFLOP/s: native/torch <= %.2fx\n",
      kReacherRounds, static_cast<long long>(kTorchSteps),
      static_cast<long long>(kNativeSteps), e2e.torch_rate, e2e.native_rate,
      e2e.native_rate / e2e.torch_rate, 1e3 / e2e.torch_rate,
      native_flops / 1e6, e2e.peak_gflops, bound);
  return 0;
}
