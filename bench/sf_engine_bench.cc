// One SFDQN update, the native engine (nn/native/sf_engine.h) against the
// libtorch one (SfdqnLearner::Update), side by side in one run
// (docs/design.md §10, issue 14):
//
//   SfUpdate/main/{torch,native}   the main job's sizes: Reacher (obs 6,
//                                  A 9, D 4), H 64, 2 hidden layers, B 64
//   SfUpdate/paper/{torch,native}  the paper's: H 256, 2 hidden layers,
//                                  B 256
//
// Each iteration is what an update costs a learner: a uniform minibatch
// sampled from a 20,000-transition replay buffer, the target action (own
// greedy), the TD target, loss, backward, Adam and the hard target
// schedule. GFLOP/s counts the same FLOPs for both engines, those of
// sfdqn_bench's BM_SfdqnUpdate (the libtorch update's matmuls; the native
// engine skips the untaken actions' head rows, so it does less work than
// it is credited with: 26% less at the main job's sizes, 9% at the
// paper's). After the table the program prints native / torch speed and
// each engine's GFLOP/s and share of the sgemm peak, from rounds of both
// updates and a 1024³ sgemm interleaved (Compare), so that the load of a
// shared machine falls on all three alike.
//
// End to end, at the main job's sizes (configs/main_reacher.toml: H 64,
// B 64, replay 20,000, the paper's Reacher settings otherwise: lr 1e-3,
// hard target copies every 500 updates, ε = 0.05):
//
//   SfdqnReacher/{torch,native}    TrainTask on Reacher (MuJoCo step, GPI
//                                  acting over a library of 2 finished
//                                  policies and the current one, one
//                                  update per step); items_per_second is
//                                  environment steps per second
//
// and the interleaved comparison of the two after the table.
//
// Threads: DSF_INTRA_OP and DSF_OPENBLAS (environment variables) override
// the TorchThreadsConfig defaults (bench/flops.h).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/core/check.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/registry.h"
#include "dsf/nn/native/sf_engine.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

struct Size {
  const char* name;
  int batch;
  int hidden;
  int hidden_layers;
};
constexpr Size kSizes[] = {{"main", 64, 64, 2}, {"paper", 256, 256, 2}};
constexpr int kObs = 6, kActions = 9, kFeatures = 4;
constexpr int64_t kTransitions = 20000;

SfdqnConfig ConfigFor(const Size& size) {
  SfdqnConfig config;
  config.network.hidden = size.hidden;
  config.network.hidden_layers = size.hidden_layers;
  config.train.batch_size = size.batch;
  config.train.replay.capacity = kTransitions;
  config.train.learning_starts = 1 << 30;  // fill only; updates below
  return config;
}

EnvSpec ReacherSpec() {
  EnvSpec spec;
  spec.name = "reacher";
  spec.obs_dim = kObs;
  spec.num_actions = kActions;
  spec.feature_dim = kFeatures;
  spec.gamma = 0.9;
  return spec;
}

// The same random transitions for both engines.
template <typename AddFn>
void FillRandom(AddFn add) {
  Rng rng(1);
  std::vector<float> s(kObs), s2(kObs);
  std::vector<double> phi(kFeatures);
  for (int64_t k = 0; k < kTransitions; ++k) {
    for (float& x : s) x = static_cast<float>(rng.Uniform(-1, 1));
    for (float& x : s2) x = static_cast<float>(rng.Uniform(-1, 1));
    for (double& x : phi) x = rng.Uniform(-1, 1);
    add(s, rng.UniformInt(kActions), phi, s2, rng.Bernoulli(0.02), rng);
  }
}

// sfdqn_bench.cc's UpdateFlops: 2 per multiply-add of the libtorch
// update's matmuls (online forward and backward on s, the scalarized
// online forward on s', the target forward on s').
double UpdateFlops(int b, int o, int a, int d, int h, int layers) {
  const double body = double(o) * h + double(layers - 1) * h * h;
  const double full = body + double(h) * a * d;
  const double forward = 2.0 * b * full;
  const double backward =
      2.0 * b * full +
      2.0 * b * (double(layers - 1) * h * h + double(h) * a * d);
  const double scalarized =
      2.0 * b * (body + double(h) * a) + 2.0 * double(a) * d * h;
  return forward + backward + scalarized + forward;
}

double FlopsOf(const Size& size) {
  return UpdateFlops(size.batch, kObs, kActions, kFeatures, size.hidden,
                     size.hidden_layers);
}

// The libtorch engine: SfdqnLearner::Update on its own replay buffer,
// engine = "torch" named (native has been the default since 9451f00; this
// side silently measured the native engine until it was named here).
SfdqnConfig TorchConfigFor(const Size& size) {
  SfdqnConfig config = ConfigFor(size);
  config.engine = "torch";
  return config;
}

class TorchSide {
 public:
  explicit TorchSide(const Size& size)
      : learner_(TorchConfigFor(size), ReacherSpec()), rng_(2) {
    DSF_CHECK(!learner_.native());
    learner_.BeginTask(std::vector<double>{0.25, 0.25, 0.25, 0.25});
    Observation s, s2;
    FillRandom([&](const std::vector<float>& x, int a,
                   const std::vector<double>& phi, const std::vector<float>& x2,
                   bool done, Rng& rng) {
      s.x = x;
      s2.x = x2;
      learner_.Observe({s, a, phi, s2, done}, rng);
    });
    for (int k = 0; k < 5; ++k) Update();  // warm-up
  }
  void Update() { learner_.Update(rng_); }

 private:
  SfdqnLearner learner_;
  Rng rng_;
};

// The native engine, fed as SfdqnLearner feeds its own: a minibatch
// sampled from a replay buffer of the same transitions, then one update.
class NativeSide {
 public:
  explicit NativeSide(const Size& size)
      : config_(ConfigFor(size)),
        replay_(config_.train.replay, kObs, kFeatures),
        engine_(Settings(size, config_)),
        td_abs_(size.batch),
        rng_(2) {
    FillRandom([&](const std::vector<float>& x, int a,
                   const std::vector<double>& phi, const std::vector<float>& x2,
                   bool done, Rng&) { replay_.Add(x, a, phi, x2, done); });
    Rng init(3);
    engine_.Reset(init);
    for (int k = 0; k < 5; ++k) Update();  // warm-up
  }
  void Update() {
    replay_.Sample(config_.train.batch_size, rng_, &batch_);
    const native::SfBatch view{batch_.obs,        batch_.action,
                               batch_.phi,        batch_.next_obs,
                               batch_.terminated, batch_.weights};
    engine_.Update(view, w_, {}, td_abs_);
  }

 private:
  static native::SfEngineSettings Settings(const Size& size,
                                           const SfdqnConfig& config) {
    native::SfEngineSettings s;
    s.obs_dim = kObs;
    s.num_actions = kActions;
    s.feature_dim = kFeatures;
    s.hidden = size.hidden;
    s.hidden_layers = size.hidden_layers;
    s.batch_size = size.batch;
    s.gamma = 0.9;
    s.huber = config.huber;
    s.lr = config.train.lr;
    s.target_every = config.train.target_every;
    return s;
  }

  SfdqnConfig config_;
  ReplayBuffer replay_;
  native::SfEngine engine_;
  ReplayBuffer::Batch batch_;
  std::vector<float> w_ = {0.25f, 0.25f, 0.25f, 0.25f};
  std::vector<float> td_abs_;
  Rng rng_;
};

template <typename Side>
void BM_SfUpdate(benchmark::State& state, const Size& size) {
  bench::SetBenchThreads();
  Side side(size);
  for (auto _ : state) side.Update();
  bench::ReportFlops(state, FlopsOf(size));
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
      .count();
}

// What the comparison after the table reports for one size.
struct Comparison {
  double torch_seconds = 1e30;   // per update
  double native_seconds = 1e30;  // per update
  double peak_gflops = 0.0;      // 1024³ sgemm
};

// Rounds of a chunk of torch updates, a chunk of native ones and one
// 1024³ sgemm (as bench/flops.h's), interleaved, and the fastest of each
// over the rounds: on a shared machine the load then falls on all three
// alike, and the fastest is the closest to what the machine does alone.
// The table's sgemm peak is the best over every size's rounds.
Comparison Compare(const Size& size, int rounds) {
  bench::SetBenchThreads();
  TorchSide torch_side(size);
  NativeSide native_side(size);
  const int chunk = size.batch >= 256 ? 4 : 16;  // ~20 ms of torch updates
  // (no NoGradGuard here: the torch update's backward needs autograd)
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

// configs/main_reacher.toml's SFDQN: paper/base.toml's Reacher settings
// with H 64, batch 64 and a 20,000-transition buffer.
SfdqnConfig MainJobConfig(const char* engine) {
  SfdqnConfig config;
  config.engine = engine;
  config.network.hidden = 64;
  config.network.hidden_layers = 2;
  config.train.batch_size = 64;
  config.train.replay.capacity = 20000;
  return config;
}

// A Reacher run at the main job's sizes with 2 finished policies in its
// library, so that acting is GPI over 3 (the main job's third OLS
// iteration).
class ReacherRun {
 public:
  explicit ReacherRun(const char* engine)
      : env_(std::move(MakeEnvironment("reacher").value())),
        risk_(std::move(MakeRiskOperator("neutral").value())),
        learner_(MainJobConfig(engine), env_->Spec()),
        rng_(1) {
    train_.epsilon = 0.05;
    train_.log_every = 1 << 30;
    train_.steps = 1000;
    for (const std::vector<double>& w :
         {std::vector<double>{1, 0, 0, 0}, std::vector<double>{0, 1, 0, 0}}) {
      TrainTask(*env_, learner_, library_, w, *risk_, train_, rng_);
      library_.Add(learner_.FinishTask());
    }
  }
  // One task of `steps` environment steps (its BeginTask included).
  void Train(int64_t steps) {
    train_.steps = steps;
    const std::vector<double> w = {0.1, 0.2, 0.3, 0.4};
    TrainTask(*env_, learner_, library_, w, *risk_, train_, rng_);
    learner_.FinishTask();
  }

 private:
  std::unique_ptr<Environment> env_;
  std::unique_ptr<RiskOperator> risk_;
  SfdqnLearner learner_;
  Library library_;
  TrainTaskConfig train_;
  Rng rng_;
};

void BM_SfdqnReacher(benchmark::State& state, const char* engine) {
  bench::SetBenchThreads();
  ReacherRun run(engine);
  constexpr int64_t kSteps = 2000;
  for (auto _ : state) run.Train(kSteps);
  state.SetItemsProcessed(state.iterations() * kSteps);
}

// Steps per second of each engine, the best task of `rounds` interleaved
// rounds of `steps`-step tasks: one of torch, then three of native (about
// a tenth as long each), so that both see the machine's load alike.
std::pair<double, double> CompareReacher(int rounds, int64_t steps) {
  bench::SetBenchThreads();
  ReacherRun torch_run("torch"), native_run("native");
  double torch_rate = 0.0, native_rate = 0.0;
  for (int r = 0; r < rounds; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    torch_run.Train(steps);
    torch_rate = std::max(torch_rate, steps / SecondsSince(t0));
    for (int k = 0; k < 3; ++k) {
      t0 = std::chrono::steady_clock::now();
      native_run.Train(steps);
      native_rate = std::max(native_rate, steps / SecondsSince(t0));
    }
  }
  return {torch_rate, native_rate};
}

}  // namespace
}  // namespace dsf

int main(int argc, char** argv) {
  using dsf::kSizes;
  for (const dsf::Size& size : kSizes) {
    const std::string base = std::string("SfUpdate/") + size.name;
    benchmark::RegisterBenchmark((base + "/torch").c_str(),
                                 dsf::BM_SfUpdate<dsf::TorchSide>, size)
        ->Unit(benchmark::kMicrosecond)
        ->MinTime(1.0);
    benchmark::RegisterBenchmark((base + "/native").c_str(),
                                 dsf::BM_SfUpdate<dsf::NativeSide>, size)
        ->Unit(benchmark::kMicrosecond)
        ->MinTime(1.0);
  }
  for (const char* engine : {"torch", "native"}) {
    benchmark::RegisterBenchmark(
        (std::string("SfdqnReacher/") + engine).c_str(), dsf::BM_SfdqnReacher,
        engine)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(2);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  constexpr int kRounds = 40;
  const dsf::TorchThreadsConfig& threads = dsf::bench::SetBenchThreads();
  std::printf(
      "\nSF update, native against torch: fastest of %d interleaved rounds "
      "(intra_op %d, openblas %d)\n",
      kRounds, threads.intra_op, threads.openblas);
  std::printf("  %-6s %5s %5s %9s %9s %8s %8s %8s %8s %8s %8s\n", "size", "B",
              "H", "torch", "native", "native/", "torch", "native", "sgemm",
              "torch", "native");
  std::printf("  %-6s %5s %5s %9s %9s %8s %8s %8s %8s %8s %8s\n", "", "", "",
              "us", "us", "torch", "GFLOP/s", "GFLOP/s", "peak", "of peak",
              "of peak");
  // Both sizes first: the peak is the best 1024³ sgemm of all their rounds.
  std::vector<dsf::Comparison> comparisons;
  double peak = 0.0;
  for (const dsf::Size& size : kSizes) {
    comparisons.push_back(dsf::Compare(size, kRounds));
    peak = std::max(peak, comparisons.back().peak_gflops);
  }
  for (size_t i = 0; i < comparisons.size(); ++i) {
    const dsf::Size& size = kSizes[i];
    const dsf::Comparison& c = comparisons[i];
    const double flops = dsf::FlopsOf(size);
    const double torch_gflops = flops / c.torch_seconds / 1e9;
    const double native_gflops = flops / c.native_seconds / 1e9;
    std::printf(
        "  %-6s %5d %5d %9.1f %9.1f %7.2fx %8.1f %8.1f %8.1f %7.1f%% "
        "%7.1f%%\n",
        size.name, size.batch, size.hidden, c.torch_seconds * 1e6,
        c.native_seconds * 1e6, c.torch_seconds / c.native_seconds,
        torch_gflops, native_gflops, peak, 100.0 * torch_gflops / peak,
        100.0 * native_gflops / peak);
  }

  // End to end: environment step, GPI acting and one update per step.
  constexpr int kReacherRounds = 5;
  constexpr int64_t kReacherSteps = 2000;
  const auto [torch_rate, native_rate] =
      dsf::CompareReacher(kReacherRounds, kReacherSteps);
  std::printf(
      "\nSFDQN on Reacher at the main job's sizes (H 64, B 64, GPI over 3), "
      "end to end: best task of %d interleaved rounds, %lld steps each\n"
      "  torch %.0f steps/s, native %.0f steps/s, native/torch %.2fx\n",
      kReacherRounds, static_cast<long long>(kReacherSteps), torch_rate,
      native_rate, native_rate / torch_rate);
  return 0;
}
