// Tabular SF + GPI training throughput on FourRoom (docs/design.md §10): the
// Algorithm 1 loop with α = 0.3, γ = 0.95, ε-greedy ε = 0.1 on the GPI
// action over 3 policies (2 previously learned + the current one).
// items_per_second is environment steps per second; the Python SFOLS
// reference runs about 3,200, the target is ≥ 320,000.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/agents/tabular_replay.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

struct Fixture {
  std::unique_ptr<Environment> env;
  std::unique_ptr<RiskOperator> risk;
  std::unique_ptr<Learner> learner;
  Library library;
};

// FourRoom, a tabular SF learner and a library of two policies learned for
// the first two shape types.
Fixture& Shared() {
  static Fixture* fixture = [] {
    auto* f = new Fixture;
    f->env = MakeFourRoom();
    f->risk = std::move(MakeRiskOperator("neutral").value());
    LearnerConfig config;
    config.kind = "tabular_sf";
    config.tabular_sf.lr = 0.3;
    f->learner = std::move(
        MakeLearner(config, f->env->Spec(), f->env->Model(), *f->risk)
            .value());
    TrainTaskConfig train;
    train.steps = 100000;
    train.epsilon = 0.1;
    Rng rng(1);
    for (const std::vector<double>& w :
         {std::vector<double>{1, 0, 0}, std::vector<double>{0, 1, 0}}) {
      TrainTask(*f->env, *f->learner, f->library, w, *f->risk, train, rng);
      f->library.Add(f->learner->FinishTask());
    }
    return f;
  }();
  return *fixture;
}

// One TrainTask of state.range(0) steps per iteration (BeginTask's table
// reset included, amortized over the steps).
void BM_TabularSfGpiTraining(benchmark::State& state) {
  Fixture& f = Shared();
  TrainTaskConfig train;
  train.steps = state.range(0);
  train.epsilon = 0.1;
  train.log_every = train.steps;
  const std::vector<double> w = {0.2, 0.3, 0.5};
  Rng rng(7);
  for (auto _ : state) {
    const TrainTaskResult r =
        TrainTask(*f.env, *f.learner, f.library, w, *f.risk, train, rng);
    benchmark::DoNotOptimize(r.mean_episode_return);
  }
  f.learner->FinishTask();
  state.SetItemsProcessed(state.iterations() * train.steps);
}
BENCHMARK(BM_TabularSfGpiTraining)->Arg(1000000)->Unit(benchmark::kMillisecond);

// GPI action selection alone over the 3 policies, at the states of a
// random walk.
void BM_GpiChoose3Policies(benchmark::State& state) {
  Fixture& f = Shared();
  const EnvSpec& spec = f.env->Spec();
  std::vector<const Policy*> policies = f.library.Members();
  policies.push_back(&f.library.at(0));
  GpiEvaluator gpi(spec.num_actions, spec.feature_dim);
  const std::vector<double> w = {0.2, 0.3, 0.5};
  Rng rng(3);
  std::vector<Observation> states;
  TimeStep ts;
  f.env->Reset(rng, &ts);
  for (int k = 0; k < 4096; ++k) {
    states.push_back(ts.obs);
    f.env->Step(rng.UniformInt(spec.num_actions), &ts);
    if (ts.terminated || ts.truncated) f.env->Reset(rng, &ts);
  }
  size_t k = 0;
  for (auto _ : state) {
    const GpiChoice c = gpi.Choose(policies, states[k++ & 4095], w, *f.risk);
    benchmark::DoNotOptimize(c.action);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GpiChoose3Policies);

// One prioritized replay draw and the new priority of the drawn slot, as
// the tabular learners do per replay, on a full buffer of the FourRoom
// configs' capacity (1,000,000 slots: a sum tree far larger than L2).
void BM_PrioritizedReplayDraw(benchmark::State& state) {
  TabularReplayConfig config;
  config.capacity = state.range(0);
  config.per_step = 1;
  TabularReplay replay(config, 3);
  Rng rng(5);
  const std::vector<double> phi = {0.0, 1.0, 0.0};
  for (int64_t i = 0; i < config.capacity; ++i) {
    replay.Add(0, 0, phi, 1, false, rng.Uniform());
  }
  for (auto _ : state) {
    const int64_t i = replay.Sample(rng);
    replay.SetPriority(i, rng.Uniform());
    benchmark::DoNotOptimize(i);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PrioritizedReplayDraw)->Arg(1000000);

}  // namespace
}  // namespace dsf
