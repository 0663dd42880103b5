// Quantile fractions (docs/design.md §5.2, Appendix F.2 of the paper).
//
// A set of N fractions is given by bin edges 0 = τ_0 < τ_1 < ... < τ_N = 1
// and the points τ̂_k inside each bin at which the quantile function is
// evaluated. Bin k has probability mass τ_{k+1} − τ_k.
#ifndef DSF_DISTRIBUTIONAL_FRACTIONS_H_
#define DSF_DISTRIBUTIONAL_FRACTIONS_H_

#include <span>
#include <string>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

struct Fractions {
  std::vector<double> tau;  // [N+1] bin edges, τ_0 = 0, τ_N = 1
  // [N] evaluation points, non-decreasing; τ_k <= τ̂_k <= τ_{k+1} for the
  // fixed and proposed kinds (sampled points need not lie in their bins)
  std::vector<double> tau_hat;

  int size() const { return static_cast<int>(tau_hat.size()); }
  double Mass(int k) const { return tau[k + 1] - tau[k]; }
};

// QR-DQN: τ_k = k/N, τ̂_k = (2k+1)/(2N).
Fractions FixedFractions(int n);

// IQN: τ̂ are N i.i.d. U(0,1) draws, sorted; each stands for mass 1/N, so the
// edges are τ_k = k/N (a Monte Carlo estimate of any distorted expectation).
Fractions SampledFractions(int n, Rng& rng);

// τ̂_k = (τ_k + τ_{k+1}) / 2 of edges tau [N+1] into tau_hat [N].
void BinMidpoints(std::span<const double> tau, std::span<double> tau_hat);

// FQF-style: edges given by the caller (e.g. cumulative softmax of a
// proposal net), τ̂_k the bin midpoints. Ends within 1e-6 of 0 and 1 are
// set to exactly 0 and 1. REQUIRES: ValidateFractionEdges(tau).ok().
Fractions FractionsFromEdges(std::span<const double> tau);

// Valid edges: N+1 >= 2 finite values, non-decreasing (a bin of a softmax
// may underflow to zero width), the first within 1e-6 of 0 and the last
// within 1e-6 of 1 (float cumulative sums). The error says which rule broke.
Status ValidateFractionEdges(std::span<const double> tau);

// The three kinds, named as in configs: "fixed", "sampled", "proposed"
// (DSFDQN's FractionStrategy, agents/dsfdqn.h, is the one of each).
enum class FractionKind { kFixed, kSampled, kProposed };
StatusOr<FractionKind> ParseFractionKind(std::string_view name);
std::string FractionKindName(FractionKind kind);

}  // namespace dsf

#endif  // DSF_DISTRIBUTIONAL_FRACTIONS_H_
