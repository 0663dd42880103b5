// Rng: the one explicit, seeded source of randomness.
//
// No component owns a hidden global generator: every random draw comes from
// an Rng passed in, seeded from the config. Split() derives an independent
// stream deterministically, so sub-components can own their own generator.
#ifndef DSF_CORE_RNG_H_
#define DSF_CORE_RNG_H_

#include <cstdint>
#include <random>
#include <span>
#include <string>

namespace dsf {

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  uint64_t NextU64() { return engine_(); }
  // A new generator seeded from this one's stream.
  Rng Split() { return Rng(engine_() ^ 0x9E3779B97F4A7C15ull); }

  // Uniform in [0, 1).
  double Uniform() {
    return std::uniform_real_distribution<double>(0.0, 1.0)(engine_);
  }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n). REQUIRES: n > 0.
  int UniformInt(int n);
  double Normal(double mean = 0.0, double stddev = 1.0) {
    return std::normal_distribution<double>(mean, stddev)(engine_);
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  double Gamma(double shape) {
    return std::gamma_distribution<double>(shape, 1.0)(engine_);
  }
  // Index drawn with probability proportional to weights (non-negative, not
  // all zero).
  int Categorical(std::span<const double> weights);

  // The full engine state as text, and back (for checkpoints).
  std::string SaveState() const;
  bool LoadState(const std::string& state);

  std::mt19937_64& engine() { return engine_; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace dsf

#endif  // DSF_CORE_RNG_H_
