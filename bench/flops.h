// What every deep-learner benchmark shares: its thread setting, and the
// achieved GFLOP/s next to the machine's measured sgemm peak
// (docs/design.md §10).
//
//   const TorchThreadsConfig& threads = SetBenchThreads();
//   ReportFlops(state, flops_per_iteration);
//
// SetBenchThreads: TorchThreadsConfig's defaults, or DSF_INTRA_OP /
// DSF_OPENBLAS from the environment, applied once per process (so that
// every variant of a comparison runs under one setting).
//
// adds counters "GFLOP/s" (flops_per_iteration per iteration, as a rate)
// and "sgemm_peak_GFLOP/s" (a 1024×1024×1024 libtorch matmul, measured once
// per process with the current thread settings). Call SetTorchThreads first.
#ifndef DSF_BENCH_FLOPS_H_
#define DSF_BENCH_FLOPS_H_

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "dsf/nn/threads.h"

namespace dsf::bench {

inline const TorchThreadsConfig& SetBenchThreads() {
  static const TorchThreadsConfig threads = [] {
    TorchThreadsConfig config;
    if (const char* v = std::getenv("DSF_INTRA_OP"))
      config.intra_op = std::atoi(v);
    if (const char* v = std::getenv("DSF_OPENBLAS"))
      config.openblas = std::atoi(v);
    SetTorchThreads(config);
    return config;
  }();
  return threads;
}

// The best of 5 timed 1024³ sgemms after a warm-up, in GFLOP/s.
inline double SgemmPeakGflops() {
  static const double peak = [] {
    torch::NoGradGuard no_grad;
    const int64_t n = 1024;
    torch::Tensor a = torch::randn({n, n});
    torch::Tensor b = torch::randn({n, n});
    torch::Tensor c = torch::empty({n, n});
    torch::mm_out(c, a, b);
    double best = 1e30;
    for (int i = 0; i < 5; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      torch::mm_out(c, a, b);
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
              .count();
      if (s < best) best = s;
    }
    return 2.0 * n * n * n / best / 1e9;
  }();
  return peak;
}

// A 1024³ sgemm timed between the rounds of an interleaved comparison, so
// that a shared machine's load falls on it and on the code compared alike:
// Sample() times one and keeps the best, gflops() is the best so far.
class InterleavedSgemmPeak {
 public:
  InterleavedSgemmPeak()
      : a_(torch::randn({kN, kN})),
        b_(torch::randn({kN, kN})),
        c_(torch::empty({kN, kN})) {
    torch::mm_out(c_, a_, b_);  // warm-up
  }
  void Sample() {
    const auto t0 = std::chrono::steady_clock::now();
    torch::mm_out(c_, a_, b_);
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    best_ = std::max(best_, 2.0 * kN * kN * kN / s / 1e9);
  }
  double gflops() const { return best_; }

 private:
  static constexpr int64_t kN = 1024;
  torch::Tensor a_, b_, c_;
  double best_ = 0.0;
};

// FLOPs of one SF update as the libtorch update counts them (2 per
// multiply-add of its matmuls; sfdqn_bench.cc's UpdateFlops): the online
// forward on s and its backward, the online forward on s' scalarized by w,
// the target forward on s'.
inline double SfUpdateFlops(int b, int o, int a, int d, int h, int layers) {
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

inline void ReportFlops(benchmark::State& state, double flops_per_iteration) {
  const double peak = SgemmPeakGflops();
  state.counters["GFLOP/s"] = benchmark::Counter(
      flops_per_iteration / 1e9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["sgemm_peak_GFLOP/s"] = peak;
}

}  // namespace dsf::bench

#endif  // DSF_BENCH_FLOPS_H_
