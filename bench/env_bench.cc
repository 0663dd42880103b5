// MuJoCo environment throughput next to the raw simulator: how
// much the Environment wrapper (action lookup, observation, φ, warning
// checks, resets) costs on top of MuJoCo's own mj_step.
//
//   BM_MjStep/<env>   raw: LoadModel of the same xml, MakeData, frame_skip
//                     mj_step calls per env step with a fixed all-zero
//                     control; no observation or φ; mj_resetData every
//                     max_steps env steps
//   BM_EnvStep/<env>  MakeEnvironment(<env>), uniformly random actions,
//                     Reset whenever an episode ends
//
// items_per_second is environment steps per second of CPU time in both.
// A fixed control is not the environment's workload (a hopper that falls
// and lies on the floor has more contacts than one that is reset when it
// falls), so for its env/raw ratio BM_EnvStep runs a matched raw loop:
// chunks of kChunk environment steps alternate with kChunk raw steps that
// replay the chunk's controls (copied into ctrl, no observation or φ) and
// its episode ends (mj_resetData, no noise). Both are timed by thread CPU
// time; raw_per_second is the matched raw rate and env/raw the ratio of
// the rates. The target is env/raw >= 0.9.
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <memory>
#include <span>
#include <string>
#include <utility>

#include "dsf/core/check.h"
#include "dsf/core/rng.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/hopper.h"
#include "dsf/envs/mujoco/mujoco_model.h"
#include "dsf/envs/mujoco/reacher.h"
#include "dsf/envs/mujoco/swimmer.h"
#include "dsf/envs/registry.h"

namespace dsf {
namespace {

// Environment steps per timed chunk of BM_EnvStep.
constexpr int kChunk = 500;

// Seconds of CPU time this thread has used.
double ThreadSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The raw simulator of one environment: its model and one data.
class RawSim {
 public:
  RawSim(const std::string& xml, int frame_skip) : frame_skip_(frame_skip) {
    auto model = LoadModel(xml);
    DSF_CHECK_MSG(model.ok(), model.status().message());
    model_ = *model;
    data_ = MakeData(*model_);
  }
  // One environment step's worth of simulation under `control` (nu
  // entries), or under the control already in ctrl when it is empty.
  void Step(std::span<const double> control) {
    std::copy(control.begin(), control.end(), data_->ctrl);
    for (int k = 0; k < frame_skip_; ++k) mj_step(model_.get(), data_.get());
  }
  void Reset() { mj_resetData(model_.get(), data_.get()); }
  double time() const { return data_->time; }

 private:
  std::shared_ptr<const mjModel> model_;
  MjDataPtr data_;
  int frame_skip_;
};

// An environment run with random actions, reset when an episode ends.
class RandomRun {
 public:
  explicit RandomRun(const std::string& spec) {
    auto env = MakeEnvironment(spec);
    DSF_CHECK_MSG(env.ok(), env.status().message());
    env_ = std::move(env).value();
    env_->Reset(rng_, &ts_);
  }
  // One step; true when it ended the episode (and Reset started the next).
  bool Step(int* action) {
    *action = rng_.UniformInt(env_->Spec().num_actions);
    env_->Step(*action, &ts_);
    if (!ts_.terminated && !ts_.truncated) return false;
    env_->Reset(rng_, &ts_);
    return true;
  }
  const Environment& env() const { return *env_; }
  const TimeStep& last() const { return ts_; }

 private:
  std::unique_ptr<Environment> env_;
  Rng rng_{1};
  TimeStep ts_;
};

struct Target {
  const char* env;  // registry name
  const char* xml;  // its model file
  int frame_skip;
};

void BM_MjStep(benchmark::State& state, Target target) {
  const int max_steps = RandomRun(target.env).env().Spec().max_steps;
  RawSim raw(target.xml, target.frame_skip);
  int t = 0;
  for (auto _ : state) {
    if (t == max_steps) {
      raw.Reset();
      t = 0;
    }
    raw.Step({});
    ++t;
  }
  benchmark::DoNotOptimize(raw.time());
  state.SetItemsProcessed(state.iterations());
}

void BM_EnvStep(benchmark::State& state, Target target) {
  RandomRun run(target.env);
  RawSim raw(target.xml, target.frame_skip);
  std::array<int, kChunk> actions;
  std::array<bool, kChunk> ends;
  double env_seconds = 0, raw_seconds = 0;
  for (auto _ : state) {
    // the environment's chunk (the benchmark's timed work)
    const double start = ThreadSeconds();
    for (int i = 0; i < kChunk; ++i) ends[i] = run.Step(&actions[i]);
    env_seconds += ThreadSeconds() - start;
    benchmark::DoNotOptimize(run.last().phi.data());

    // the matched raw chunk, untimed by the framework
    state.PauseTiming();
    const double raw_start = ThreadSeconds();
    for (int i = 0; i < kChunk; ++i) {
      raw.Step(run.env().ControlOf(actions[i]));
      if (ends[i]) raw.Reset();
    }
    raw_seconds += ThreadSeconds() - raw_start;
    benchmark::DoNotOptimize(raw.time());
    state.ResumeTiming();
  }
  const double steps = static_cast<double>(state.iterations()) * kChunk;
  state.SetItemsProcessed(static_cast<int64_t>(steps));
  state.counters["raw_per_second"] = steps / raw_seconds;
  state.counters["env/raw"] = raw_seconds / env_seconds;
}

const Target kReacher = {"reacher", "reacher.xml", kReacherFrameSkip};
const Target kHopper = {"hopper", "hopper.xml", kHopperFrameSkip};
const Target kSwimmer = {"swimmer", "swimmer.xml", kSwimmerFrameSkip};

BENCHMARK_CAPTURE(BM_MjStep, reacher, kReacher);
BENCHMARK_CAPTURE(BM_EnvStep, reacher, kReacher);
BENCHMARK_CAPTURE(BM_MjStep, hopper, kHopper);
BENCHMARK_CAPTURE(BM_EnvStep, hopper, kHopper);
BENCHMARK_CAPTURE(BM_MjStep, swimmer, kSwimmer);
BENCHMARK_CAPTURE(BM_EnvStep, swimmer, kSwimmer);

}  // namespace
}  // namespace dsf
