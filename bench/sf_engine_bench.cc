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
// engine skips the untaken actions' head rows, so it does slightly less
// work than it is credited with: 1–12% of the count at these sizes). After
// the table the program prints native / torch speed and each engine's
// share of the sgemm peak measured in the same run.
//
// Threads: DSF_INTRA_OP and DSF_OPENBLAS (environment variables) override
// the TorchThreadsConfig defaults (bench/flops.h).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/nn/native/sf_engine.h"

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

void TorchUpdate(benchmark::State& state, const Size& size) {
  bench::SetBenchThreads();
  SfdqnLearner learner(ConfigFor(size), ReacherSpec());
  learner.BeginTask(std::vector<double>{0.25, 0.25, 0.25, 0.25});
  Observation s, s2;
  FillRandom([&](const std::vector<float>& x, int a,
                 const std::vector<double>& phi, const std::vector<float>& x2,
                 bool done, Rng& rng) {
    s.x = x;
    s2.x = x2;
    learner.Observe({s, a, phi, s2, done}, rng);
  });
  Rng rng(2);
  for (int k = 0; k < 5; ++k) learner.Update(rng);  // warm-up
  for (auto _ : state) learner.Update(rng);
  bench::ReportFlops(state, FlopsOf(size));
}

void NativeUpdate(benchmark::State& state, const Size& size) {
  bench::SetBenchThreads();
  const SfdqnConfig config = ConfigFor(size);
  ReplayBuffer replay(config.train.replay, kObs, kFeatures);
  FillRandom([&](const std::vector<float>& x, int a,
                 const std::vector<double>& phi, const std::vector<float>& x2,
                 bool done, Rng&) { replay.Add(x, a, phi, x2, done); });
  native::SfEngineSettings settings;
  settings.obs_dim = kObs;
  settings.num_actions = kActions;
  settings.feature_dim = kFeatures;
  settings.hidden = size.hidden;
  settings.hidden_layers = size.hidden_layers;
  settings.batch_size = size.batch;
  settings.gamma = 0.9;
  settings.huber = config.huber;
  settings.lr = config.train.lr;
  settings.target_every = config.train.target_every;
  native::SfEngine engine(settings);
  Rng init(3);
  engine.Reset(init);
  const std::vector<float> w = {0.25f, 0.25f, 0.25f, 0.25f};
  std::vector<float> td_abs(size.batch);
  ReplayBuffer::Batch batch;
  Rng rng(2);
  auto update = [&] {
    replay.Sample(size.batch, rng, &batch);
    const native::SfBatch view{batch.obs,      batch.action,     batch.phi,
                               batch.next_obs, batch.terminated, batch.weights};
    engine.Update(view, w, {}, td_abs);
  };
  for (int k = 0; k < 5; ++k) update();  // warm-up
  for (auto _ : state) update();
  bench::ReportFlops(state, FlopsOf(size));
}

// The console table, and each run's time per iteration and GFLOP/s kept
// for the comparison printed after it.
class ComparingReporter : public benchmark::ConsoleReporter {
 public:
  struct Result {
    double seconds = 0.0;
    double gflops = 0.0;
  };
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration || run.error_occurred) continue;
      Result& r = results[run.run_name.function_name];
      r.seconds = run.GetAdjustedRealTime() /
                  benchmark::GetTimeUnitMultiplier(run.time_unit);
      const auto it = run.counters.find("GFLOP/s");
      if (it != run.counters.end()) r.gflops = it->second.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, Result> results;
};

}  // namespace
}  // namespace dsf

int main(int argc, char** argv) {
  using dsf::kSizes;
  for (const dsf::Size& size : kSizes) {
    for (const char* engine : {"torch", "native"}) {
      const std::string name =
          std::string("SfUpdate/") + size.name + "/" + engine;
      auto* b = benchmark::RegisterBenchmark(
          name.c_str(), [size, engine](benchmark::State& state) {
            if (std::string(engine) == "torch") {
              dsf::TorchUpdate(state, size);
            } else {
              dsf::NativeUpdate(state, size);
            }
          });
      b->Unit(benchmark::kMicrosecond)->MinTime(2.0);
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  dsf::ComparingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  // native / torch, and the share of the sgemm peak
  const double peak = dsf::bench::SgemmPeakGflops();
  const dsf::TorchThreadsConfig& threads = dsf::bench::SetBenchThreads();
  std::printf(
      "\nSF update, native against torch (intra_op %d, openblas %d; sgemm "
      "1024^3 peak %.1f GFLOP/s)\n",
      threads.intra_op, threads.openblas, peak);
  std::printf("  %-6s %6s %5s %14s %14s %8s %11s %11s\n", "size", "B", "H",
              "torch us", "native us", "ratio", "torch peak", "native peak");
  for (const dsf::Size& size : kSizes) {
    const std::string base = std::string("SfUpdate/") + size.name + "/";
    const auto t = reporter.results.find(base + "torch");
    const auto n = reporter.results.find(base + "native");
    if (t == reporter.results.end() || n == reporter.results.end()) continue;
    std::printf("  %-6s %6d %5d %14.1f %14.1f %7.2fx %10.1f%% %10.1f%%\n",
                size.name, size.batch, size.hidden, t->second.seconds * 1e6,
                n->second.seconds * 1e6, t->second.seconds / n->second.seconds,
                100.0 * t->second.gflops / peak,
                100.0 * n->second.gflops / peak);
  }
  return 0;
}
