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
// each with fixed and with sampled fractions. The program prints native /
// torch speed and each engine's GFLOP/s and share of the sgemm peak, from
// rounds of both updates and a 1024³ sgemm interleaved, the fastest of each
// over the rounds, so that the load of a shared machine falls on all three
// alike. GFLOP/s counts the same FLOPs for both engines, the matrix
// products of the torch update (dsf_update_bench.cc's count, at these
// sizes).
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
constexpr int kObs = 6, kA = 9, kD = 4, kCos = 64;
constexpr int kTransitions = 20000;

// dsf_update_bench.cc's UpdateFlops for fixed and sampled fractions: 2 per
// multiply-add of the matrix products, R = B·N rows through the
// post-embedding layers (forward 1×, backward 2×, 1× where no input
// gradient is needed), the torsos, the target action's R rows at K
// midpoints with the head scalarized, the target's R rows.
double UpdateFlops(const Size& s) {
  const double b = s.batch, n = s.quantiles, h = s.hidden, c = kCos, d = kD,
               a = kA, o = kObs;
  const double r = b * n;
  const double row_fwd = 2.0 * (c * h + h * h);
  double f = 0.0;
  f += 2.0 * 2.0 * r * c * h + 3.0 * 2.0 * r * h * h + 3.0 * 2.0 * r * h * d;
  f += 2.0 * 2.0 * b * o * h + 2.0 * 2.0 * b * o * h;
  f += r * row_fwd + 2.0 * b * h * a;
  f += r * row_fwd + 2.0 * r * h * d;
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
  const int64_t n = 1024;
  const torch::Tensor a = torch::randn({n, n});
  const torch::Tensor b = torch::randn({n, n});
  torch::Tensor c = torch::empty({n, n});
  torch::mm_out(c, a, b);
  Comparison out;
  for (int r = 0; r < rounds; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < chunk; ++k) torch_side.Update();
    out.torch_seconds = std::min(out.torch_seconds, SecondsSince(t0) / chunk);
    t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < chunk; ++k) native_side.Update();
    out.native_seconds = std::min(out.native_seconds, SecondsSince(t0) / chunk);
    t0 = std::chrono::steady_clock::now();
    torch::mm_out(c, a, b);
    out.peak_gflops =
        std::max(out.peak_gflops, 2.0 * n * n * n / SecondsSince(t0) / 1e9);
  }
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
    for (const char* fractions : {"fixed", "sampled"}) {
      rows.push_back({&size, fractions, dsf::Compare(size, fractions, rounds)});
      peak = std::max(peak, rows.back().c.peak_gflops);
    }
  }
  for (const Row& row : rows) {
    const double flops = dsf::UpdateFlops(*row.size);
    const double tg = flops / row.c.torch_seconds / 1e9;
    const double ng = flops / row.c.native_seconds / 1e9;
    std::printf(
        "  %-6s %-8s %4d %4d %3d %9.1f %9.1f %7.2fx %8.1f %8.1f %8.1f %7.1f%% "
        "%7.1f%%\n",
        row.size->name, row.fractions, row.size->batch, row.size->hidden,
        row.size->quantiles, row.c.torch_seconds * 1e6,
        row.c.native_seconds * 1e6, row.c.torch_seconds / row.c.native_seconds,
        tg, ng, peak, 100.0 * tg / peak, 100.0 * ng / peak);
  }
  return 0;
}
