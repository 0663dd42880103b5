#include "dsf/core/rng.h"

#include <sstream>

#include "dsf/core/check.h"

namespace dsf {

int Rng::UniformInt(int n) {
  DSF_CHECK_GT(n, 0);
  return std::uniform_int_distribution<int>(0, n - 1)(engine_);
}

int Rng::Categorical(std::span<const double> weights) {
  DSF_CHECK(!weights.empty());
  double total = 0.0;
  for (double x : weights) {
    DSF_CHECK_GE(x, 0.0);
    total += x;
  }
  DSF_CHECK_GT(total, 0.0);
  // walk the cumulative sum; the last positive entry absorbs rounding
  const double u = Uniform() * total;
  double acc = 0.0;
  int last_positive = 0;
  for (int i = 0; i < static_cast<int>(weights.size()); ++i) {
    if (weights[i] <= 0.0) continue;
    acc += weights[i];
    last_positive = i;
    if (u < acc) return i;
  }
  return last_positive;
}

std::string Rng::SaveState() const {
  std::ostringstream out;
  out << engine_;
  return out.str();
}

bool Rng::LoadState(const std::string& state) {
  std::istringstream in(state);
  std::mt19937_64 engine;
  in >> engine;
  if (in.fail()) return false;
  engine_ = engine;
  return true;
}

}  // namespace dsf
