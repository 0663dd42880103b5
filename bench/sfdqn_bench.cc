// SFDQN benchmarks (docs/design.md §10).
//
//   BM_SfdqnUpdate     one gradient update at the Reacher defaults: obs 6,
//                      A 9, D 4, two hidden layers of H 256, batch 256
//                      (sample, target action, target, loss, backward, Adam,
//                      target update), with achieved GFLOP/s next to the
//                      measured sgemm peak.
//   BM_SfdqnGpiFourRoom SFDQN + GPI on FourRoom with the Reacher defaults
//                      (MLP 256×256, batch 256, Adam lr 1e-3, one update per
//                      step, hard target copy every 500, ε = 0.05), acting
//                      with GPI over 3 finished SFDQN policies plus the
//                      current one; items_per_second is environment steps
//                      per second (Python SFOLS reference: about 300).
//
// Threads: DSF_INTRA_OP and DSF_OPENBLAS (environment variables) override
// the TorchThreadsConfig defaults, so that every variant runs from one
// binary.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <vector>

#include "bench/flops.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// The Reacher defaults of docs/design.md §5 (all SfdqnConfig defaults), on
// the libtorch engine (the README's numbers; sf_engine_bench sets the
// native engine, the default, beside it).
SfdqnConfig ReacherDefaults(int64_t capacity) {
  SfdqnConfig config;
  config.engine = "torch";
  config.network.hidden = 256;
  config.network.hidden_layers = 2;
  config.train.lr = 1e-3;
  config.train.batch_size = 256;
  config.train.updates_per_step = 1;
  config.train.target_update = "hard";
  config.train.target_every = 500;
  config.train.replay.capacity = capacity;
  return config;
}

// FLOPs of one update, counting 2 per multiply-add of every matmul (the
// elementwise work: ReLU, Huber, Adam, is left out, so this is a lower
// bound on the work done):
//   online forward on s:      2B (O·H + (L−1)·H² + H·AD)
//   its backward:             weight gradients, the same again; input
//                             gradients of every layer but the first,
//                             2B ((L−1)·H² + H·AD)
//   online forward on s' for a', output layer scalarized with w:
//                             2B (O·H + (L−1)·H² + H·A) + 2·A·D·H
//   target forward on s':     2B (O·H + (L−1)·H² + H·AD)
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

void BM_SfdqnUpdate(benchmark::State& state) {
  bench::SetBenchThreads();
  EnvSpec spec;
  spec.name = "reacher";
  spec.obs_dim = 6;
  spec.num_actions = 9;
  spec.feature_dim = 4;
  spec.gamma = 0.9;
  SfdqnConfig config = ReacherDefaults(20000);
  config.train.learning_starts = 1 << 30;  // fill only; updates below
  SfdqnLearner learner(config, spec);
  learner.BeginTask(std::vector<double>{0.25, 0.25, 0.25, 0.25});

  // 20000 random transitions in the replay buffer.
  Rng rng(1);
  Observation s, s2;
  s.x.resize(6);
  s2.x.resize(6);
  std::vector<double> phi(4);
  for (int k = 0; k < 20000; ++k) {
    for (float& x : s.x) x = static_cast<float>(rng.Uniform(-1, 1));
    for (float& x : s2.x) x = static_cast<float>(rng.Uniform(-1, 1));
    for (double& x : phi) x = rng.Uniform(-1, 1);
    learner.Observe({s, rng.UniformInt(9), phi, s2, rng.Bernoulli(0.02)}, rng);
  }
  for (int k = 0; k < 5; ++k) learner.Update(rng);  // warm-up

  for (auto _ : state) learner.Update(rng);
  bench::ReportFlops(state, UpdateFlops(256, 6, 9, 4, 256, 2));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SfdqnUpdate)->Unit(benchmark::kMillisecond)->MinTime(3.0);

struct GpiFixture {
  std::unique_ptr<Environment> env;
  std::unique_ptr<RiskOperator> risk;
  std::unique_ptr<SfdqnLearner> learner;
  Library library;
};

// FourRoom, SFDQN at the Reacher defaults, a library of 3 finished
// policies (trained 1000 steps each, so the replay buffer is past
// learning_starts when the timed task begins).
GpiFixture& FourRoomFixture() {
  static GpiFixture* fixture = [] {
    auto* f = new GpiFixture;
    f->env = MakeFourRoom();
    f->risk = std::move(MakeRiskOperator("neutral").value());
    f->learner = std::make_unique<SfdqnLearner>(ReacherDefaults(1000000),
                                                f->env->Spec());
    TrainTaskConfig train;
    train.steps = 1000;
    train.epsilon = 0.05;
    Rng rng(1);
    for (const std::vector<double>& w :
         {std::vector<double>{1, 0, 0}, std::vector<double>{0, 1, 0},
          std::vector<double>{0, 0, 1}}) {
      TrainTask(*f->env, *f->learner, f->library, w, *f->risk, train, rng);
      f->library.Add(f->learner->FinishTask());
    }
    return f;
  }();
  return *fixture;
}

// One TrainTask of state.range(0) steps per iteration (BeginTask's fresh
// network and Adam included, amortized over the steps).
void BM_SfdqnGpiFourRoom(benchmark::State& state) {
  bench::SetBenchThreads();
  GpiFixture& f = FourRoomFixture();
  TrainTaskConfig train;
  train.steps = state.range(0);
  train.epsilon = 0.05;
  Rng rng(2);
  const std::vector<double> w = {0.2, 0.3, 0.5};
  for (auto _ : state) {
    TrainTask(*f.env, *f.learner, f.library, w, *f.risk, train, rng);
    f.learner->FinishTask();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.counters["library"] = f.library.size();
}
BENCHMARK(BM_SfdqnGpiFourRoom)
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

}  // namespace
}  // namespace dsf
