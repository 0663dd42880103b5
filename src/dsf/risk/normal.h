// The standard normal distribution: density, CDF Φ and quantile Φ⁻¹, used by
// Wang's distortion g(u) = Φ(Φ⁻¹(u) + β) (Appendix F.3 of the paper) and by
// the closed-form tests of every risk operator (docs/design.md §6).
#ifndef DSF_RISK_NORMAL_H_
#define DSF_RISK_NORMAL_H_

namespace dsf {

// The density 1/√(2π) · exp(−x²/2).
double NormalPdf(double x);

// Φ(x) through erfc, accurate to a few ulps in both tails; Φ(−∞) = 0 and
// Φ(+∞) = 1.
double NormalCdf(double x);

// Φ⁻¹(p) by Wichura's AS241 (PPND16), relative error about 1e-16 on (0, 1).
// Returns −∞ at p = 0, +∞ at p = 1. REQUIRES: 0 <= p <= 1.
double NormalQuantile(double p);

}  // namespace dsf

#endif  // DSF_RISK_NORMAL_H_
