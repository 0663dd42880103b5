// The 1-Wasserstein distance between one-dimensional distributions given by
// quantile representations or samples, W1 = ∫_0^1 |F1⁻¹(u) − F2⁻¹(u)| du.
//
// A quantile representation is sorted values z [N] with bin edges τ [N+1]:
// the discrete distribution with an atom z_k of mass τ_{k+1} − τ_k, whose
// quantile function is z_k on [τ_k, τ_{k+1}). A sample set of S values is
// the representation with edges j/S. Both quantile functions are step
// functions, so the integral is computed exactly over the merged edges.
// Used to test learned DSF quantiles against Monte Carlo returns.
#ifndef DSF_DISTRIBUTIONAL_DISTANCE_H_
#define DSF_DISTRIBUTIONAL_DISTANCE_H_

#include <span>

namespace dsf {

// W1 between the representations (z1 [N], tau1 [N+1]) and (z2 [M], tau2 [M+1]).
// REQUIRES: each z sorted; each tau non-decreasing from 0 to 1.
double Wasserstein1(std::span<const double> z1, std::span<const double> tau1,
                    std::span<const double> z2, std::span<const double> tau2);

// W1 between the representation (z [N], tau [N+1]) and the empirical
// distribution of samples [S] (any order; S >= 1).
double Wasserstein1ToSamples(std::span<const double> z,
                             std::span<const double> tau,
                             std::span<const double> samples);

}  // namespace dsf

#endif  // DSF_DISTRIBUTIONAL_DISTANCE_H_
