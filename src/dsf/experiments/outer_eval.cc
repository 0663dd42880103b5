#include "dsf/experiments/outer_eval.h"

#include <algorithm>
#include <cmath>

#include "dsf/algorithms/evaluate.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/check.h"
#include "dsf/core/weights.h"

namespace dsf {
namespace {

// SplitMix64's finalizer: a bijection that scatters nearby inputs.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace

std::vector<std::vector<double>> TestTasks(int d, int n, uint64_t test_seed) {
  Rng rng(test_seed);
  std::vector<std::vector<double>> tasks;
  tasks.reserve(n);
  for (int j = 0; j < n; ++j) tasks.push_back(SampleDirichlet1(d, rng));
  return tasks;
}

Rng StreamRng(uint64_t seed, Stream stream, uint64_t index) {
  return Rng(Mix(Mix(Mix(seed) ^ static_cast<uint64_t>(stream)) ^ index));
}

std::vector<double> PredictedValueVector(Environment& env, const Policy& policy,
                                         std::span<const double> w,
                                         const RiskOperator& risk, int episodes,
                                         Rng& rng) {
  DSF_CHECK_GT(episodes, 0);
  const int a_count = policy.NumActions(), d = policy.FeatureDim();
  const int n = policy.NumQuantiles();
  GpiEvaluator gpi(a_count, d);
  const Policy* self[] = {&policy};
  std::vector<double> table(static_cast<size_t>(a_count) * std::max(n, 1) * d);
  std::vector<double> sum(d, 0.0), rho(d);
  Fractions f;  // at s0 (an FQF policy's depend on the state)
  TimeStep ts;
  for (int e = 0; e < episodes; ++e) {
    // a* = argmax_a φ[D(s0, a)ᵀw] (ψᵀw for SF policies)
    env.Reset(rng, &ts);
    const int a = gpi.Choose(self, ts.obs, w, risk).action;
    if (n == 0) {
      policy.Psi(ts.obs, table);  // [A*D]
      for (int i = 0; i < d; ++i) sum[i] += table[a * d + i];
    } else {
      policy.QuantilesAt(ts.obs, table, &f);  // [A*N*D], sorted per feature
      const std::span<const double> q = std::span<const double>(table).subspan(
          static_cast<size_t>(a) * n * d, static_cast<size_t>(n) * d);
      RiskAdjustedVector(risk, q, d, f.tau, f.tau_hat, rho);  // [D]
      for (int i = 0; i < d; ++i) sum[i] += rho[i];
    }
  }
  for (double& x : sum) x /= episodes;
  return sum;
}

MonteCarloValue MonteCarloValueVector(Environment& env,
                                      std::span<const Policy* const> library,
                                      const Policy& policy,
                                      std::span<const double> w,
                                      const RiskOperator& risk, int episodes,
                                      bool best_of_own, const Rng& rng) {
  std::vector<const Policy*> members(library.begin(), library.end());
  members.push_back(&policy);
  Rng gpi_rng = rng;
  const TaskEvaluation gpi =
      EvaluateTask(env, members, w, risk, episodes, gpi_rng);
  MonteCarloValue out{gpi.discounted_return, false};
  if (!best_of_own) return out;
  // the same draws, so on a deterministic environment the two differ only
  // by the policies that act
  Rng own_rng = rng;
  const Policy* self[] = {&policy};
  const TaskEvaluation own = EvaluateTask(env, self, w, risk, episodes, own_rng);
  if (own.scalar_return > gpi.scalar_return) {
    out.vector = own.discounted_return;
    out.own = true;
  }
  return out;
}

FeatureBox FeatureBoxFromRange(std::span<const double> phi_min,
                               std::span<const double> phi_max, double gamma) {
  DSF_CHECK_EQ(phi_min.size(), phi_max.size());
  FeatureBox box;
  for (size_t i = 0; i < phi_min.size(); ++i) {
    box.lo.push_back(std::min(0.0, phi_min[i]) / (1.0 - gamma));
    box.hi.push_back(std::max(0.0, phi_max[i]) / (1.0 - gamma));
  }
  return box;
}

FeatureBox FeatureBoxFromModel(const TabularModel& model, double gamma) {
  const int d = model.feature_dim;
  std::vector<double> lo(d, 0.0), hi(d, 0.0);
  for (int o = 0; o < model.NumOutcomes(); ++o) {
    const std::span<const double> phi = model.Phi(o);
    for (int i = 0; i < d; ++i) {
      lo[i] = std::min(lo[i], phi[i]);
      hi[i] = std::max(hi[i], phi[i]);
    }
  }
  return FeatureBoxFromRange(lo, hi, gamma);
}

FeatureRangeEnv::FeatureRangeEnv(Environment& inner)
    : inner_(inner),
      phi_min_(inner.Spec().feature_dim, 0.0),
      phi_max_(inner.Spec().feature_dim, 0.0) {}

void FeatureRangeEnv::Step(int action, TimeStep* out) {
  inner_.Step(action, out);
  Include(out->phi, out->phi);
}

void FeatureRangeEnv::Include(std::span<const double> phi_min,
                              std::span<const double> phi_max) {
  DSF_CHECK_EQ(phi_min.size(), phi_min_.size());
  for (size_t i = 0; i < phi_min_.size(); ++i) {
    phi_min_[i] = seen_ ? std::min(phi_min_[i], phi_min[i]) : phi_min[i];
    phi_max_[i] = seen_ ? std::max(phi_max_[i], phi_max[i]) : phi_max[i];
  }
  seen_ = true;
}

SampleSummary Summarize(std::vector<double> xs) {
  DSF_CHECK_MSG(!xs.empty(), "summary of an empty sample");
  std::sort(xs.begin(), xs.end());
  const auto quantile = [&xs](double p) {
    const double pos = p * (xs.size() - 1);
    const size_t i = static_cast<size_t>(std::floor(pos));
    const size_t j = std::min(i + 1, xs.size() - 1);
    return xs[i] + (pos - i) * (xs[j] - xs[i]);
  };
  SampleSummary s;
  for (double x : xs) s.mean += x;
  s.mean /= xs.size();
  s.median = quantile(0.5);
  s.p10 = quantile(0.1);
  s.p90 = quantile(0.9);
  s.max = xs.back();
  return s;
}

}  // namespace dsf
