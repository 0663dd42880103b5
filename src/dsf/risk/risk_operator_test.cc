#include "dsf/risk/risk_operator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/risk/normal.h"

namespace dsf {
namespace {

// QR-DQN fractions (built here: risk/ does not depend on distributional/).
struct Bins {
  std::vector<double> tau;      // [N+1]
  std::vector<double> tau_hat;  // [N]
};

Bins FixedBins(int n) {
  Bins b;
  for (int k = 0; k <= n; ++k) b.tau.push_back(static_cast<double>(k) / n);
  for (int k = 0; k < n; ++k) b.tau_hat.push_back((2.0 * k + 1) / (2.0 * n));
  return b;
}

// z_k = μ + σ Φ⁻¹(τ̂_k): N(μ, σ²) as 1000 fixed quantiles.
constexpr double kMu = 2.0;
constexpr double kSigma = 3.0;
constexpr int kNormalQuantiles = 1000;
constexpr double kTol = 1e-2 * kSigma;

std::vector<double> NormalQuantiles(const Bins& b) {
  std::vector<double> z;
  for (double t : b.tau_hat) z.push_back(kMu + kSigma * NormalQuantile(t));
  return z;
}

std::unique_ptr<RiskOperator> Op(std::string_view spec) {
  auto op = MakeRiskOperator(spec);
  EXPECT_TRUE(op.ok()) << op.status().message();
  return std::move(op).value();
}

double OnNormal(std::string_view spec) {
  const Bins b = FixedBins(kNormalQuantiles);
  return Op(spec)->Evaluate(NormalQuantiles(b), b.tau, b.tau_hat);
}

TEST(RiskOperatorOnNormal, NeutralIsTheMean) {
  EXPECT_NEAR(OnNormal("neutral"), kMu, kTol);  // 2
}

TEST(RiskOperatorOnNormal, MeanVarianceIsMeanMinusBetaStd) {
  EXPECT_NEAR(OnNormal("mean_variance(0.1)"), kMu - 0.1 * kSigma, kTol);
  EXPECT_NEAR(OnNormal("mean_variance(-0.1)"), kMu + 0.1 * kSigma, kTol);
  EXPECT_NEAR(OnNormal("mean_variance(0.1)"), 1.7, kTol);
}

TEST(RiskOperatorOnNormal, VarIsTheQuantileAtBeta) {
  // μ + σΦ⁻¹(0.25) = -0.0234692505882452, μ + σΦ⁻¹(0.75) = 4.0234692505882462
  EXPECT_NEAR(OnNormal("var(0.25)"), kMu + kSigma * NormalQuantile(0.25), kTol);
  EXPECT_NEAR(OnNormal("var(0.25)"), -0.0234692505882452, kTol);
  EXPECT_NEAR(OnNormal("var(0.75)"), 4.0234692505882462, kTol);
}

TEST(RiskOperatorOnNormal, WangIsMeanMinusBetaSigma) {
  EXPECT_NEAR(OnNormal("wang(0.75)"), -0.25, kTol);  // 2 − 0.75·3
  EXPECT_NEAR(OnNormal("wang(-0.75)"), 4.25, kTol);  // 2 + 0.75·3
}

TEST(RiskOperatorOnNormal, CvarMatchesClosedForm) {
  // μ − σ·pdf(Φ⁻¹(0.25))/0.25 = -1.8133188722092837
  const double beta = 0.25;
  const double expected = kMu - kSigma * NormalPdf(NormalQuantile(beta)) / beta;
  EXPECT_NEAR(expected, -1.8133188722092837, 1e-12);
  EXPECT_NEAR(OnNormal("cvar(0.25)"), expected, kTol);
}

// g'(u) of CPW, differentiated by hand.
double CpwDensity(double u, double b) {
  const double s = std::pow(u, b) + std::pow(1.0 - u, b);
  return b * std::pow(u, b - 1.0) * std::pow(s, -1.0 / b) -
         std::pow(u, b) * std::pow(s, -1.0 / b - 1.0) *
             (std::pow(u, b - 1.0) - std::pow(1.0 - u, b - 1.0));
}

TEST(RiskOperatorOnNormal, CpwMatchesNumericalIntegration) {
  // ∫ F⁻¹(u) g'(u) du by a 10⁶-point midpoint rule: about 2.362 (μ + 0.1207σ)
  const double beta = 0.71;
  const int m = 1000000;
  double integral = 0.0;
  for (int i = 0; i < m; ++i) {
    const double u = (i + 0.5) / m;
    integral += (kMu + kSigma * NormalQuantile(u)) * CpwDensity(u, beta) / m;
  }
  EXPECT_NEAR(integral, 2.3620, 1e-3);
  EXPECT_NEAR(OnNormal("cpw(0.71)"), integral, kTol);
}

// Four quantiles 1, 2, 3, 4 at τ̂ = 1/8, 3/8, 5/8, 7/8, each of mass 1/4.
double OnFour(std::string_view spec) {
  const Bins b = FixedBins(4);
  const std::vector<double> z = {1, 2, 3, 4};
  return Op(spec)->Evaluate(z, b.tau, b.tau_hat);
}

TEST(RiskOperatorByHand, CvarAveragesTheLowestFraction) {
  EXPECT_DOUBLE_EQ(OnFour("cvar(0.5)"), 1.5);         // (1 + 2)/2
  EXPECT_DOUBLE_EQ(OnFour("cvar(0.3)"), 0.35 / 0.3);  // (.25·1 + .05·2)/.3
  EXPECT_DOUBLE_EQ(OnFour("cvar(1)"), 2.5);
}

TEST(RiskOperatorByHand, VarInterpolatesAndClamps) {
  EXPECT_DOUBLE_EQ(OnFour("var(0.5)"), 2.5);   // halfway from 3/8 to 5/8
  EXPECT_DOUBLE_EQ(OnFour("var(0.25)"), 1.5);  // halfway from 1/8 to 3/8
  EXPECT_DOUBLE_EQ(OnFour("var(0.1)"), 1.0);   // below τ̂_0
  EXPECT_DOUBLE_EQ(OnFour("var(0.9)"), 4.0);   // above τ̂_3
}

TEST(RiskOperatorByHand, MeanVarianceUsesBinMasses) {
  // mean 2.5, variance (2.25 + 0.25 + 0.25 + 2.25)/4 = 1.25
  EXPECT_DOUBLE_EQ(OnFour("mean_variance(1)"), 2.5 - std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(OnFour("neutral"), 2.5);
}

TEST(RiskOperatorByHand, IdentityDistortionsAreNeutral) {
  EXPECT_NEAR(OnFour("wang(0)"), 2.5, 1e-15);
  EXPECT_NEAR(OnFour("cpw(1)"), 2.5, 1e-15);
}

TEST(RiskOperatorByHand, WeightsAreTheDistortedBinMasses) {
  const Bins b = FixedBins(4);
  std::vector<double> c(4);
  Op("var(0.25)")->BinWeights(b.tau, b.tau_hat, c);
  EXPECT_EQ(c, (std::vector<double>{0.5, 0.5, 0.0, 0.0}));
  Op("cvar(0.5)")->BinWeights(b.tau, b.tau_hat, c);
  EXPECT_EQ(c, (std::vector<double>{0.5, 0.5, 0.0, 0.0}));

  // wang(0.75): c_k = Φ(Φ⁻¹(τ_{k+1}) + 0.75) − Φ(Φ⁻¹(τ_k) + 0.75), which
  // is positive, decreasing (g is concave) and sums to one
  Op("wang(0.75)")->BinWeights(b.tau, b.tau_hat, c);
  EXPECT_NEAR(c[0], NormalCdf(NormalQuantile(0.25) + 0.75), 1e-15);
  EXPECT_NEAR(std::accumulate(c.begin(), c.end(), 0.0), 1.0, 1e-15);
  for (int k = 0; k + 1 < 4; ++k) EXPECT_GT(c[k], c[k + 1]);
  EXPECT_GT(c[3], 0.0);
}

TEST(RiskOperatorByHand, EvaluateIsTheWeightedSumOfBinWeights) {
  const Bins b = FixedBins(8);
  const std::vector<double> z = {-3, -1, 0, 0.5, 1, 2, 4, 9};
  std::vector<double> c(8);
  for (const char* spec : {"neutral", "var(0.3)", "wang(0.75)", "wang(-0.75)",
                           "cpw(0.71)", "cvar(0.25)"}) {
    const auto op = Op(spec);
    op->BinWeights(b.tau, b.tau_hat, c);
    EXPECT_NEAR(op->Evaluate(z, b.tau, b.tau_hat),
                std::inner_product(c.begin(), c.end(), z.begin(), 0.0), 1e-12)
        << spec;
  }
}

// An operator that only supplies weights, to exercise the default Evaluate.
class LowestQuantile : public RiskOperator {
 public:
  std::string Name() const override { return "lowest"; }
  void BinWeights(std::span<const double>, std::span<const double>,
                  std::span<double> c) const override {
    std::fill(c.begin(), c.end(), 0.0);
    c[0] = 1.0;
  }
};

TEST(RiskOperatorByHand, DefaultEvaluateUsesBinWeights) {
  const Bins b = FixedBins(300);  // past the stack buffer
  std::vector<double> z(300);
  std::iota(z.begin(), z.end(), 7.0);
  EXPECT_EQ(LowestQuantile().Evaluate(z, b.tau, b.tau_hat), 7.0);
}

TEST(SortQuantiles, SortsEachFeatureAlongTau) {
  // [N=3, D=2] row-major
  std::vector<double> q = {3, 10, 1, 30, 2, 20};
  SortQuantiles(q, 2);
  EXPECT_EQ(q, (std::vector<double>{1, 10, 2, 20, 3, 30}));
}

// Random sorted quantiles [N=16, D=3] and simplex weights.
struct LinearCase {
  Bins bins = FixedBins(16);
  std::vector<double> q;
  std::vector<double> w;
};

LinearCase MakeLinearCase(uint64_t seed) {
  Rng rng(seed);
  LinearCase c;
  for (int i = 0; i < 16 * 3; ++i) c.q.push_back(rng.Normal(0.0, 2.0));
  SortQuantiles(c.q, 3);
  double total = 0.0;
  for (int i = 0; i < 3; ++i) total += c.w.emplace_back(rng.Uniform());
  for (double& x : c.w) x /= total;
  return c;
}

TEST(RiskValue, EqualsRiskAdjustedVectorDotWForLinearOperators) {
  for (uint64_t seed : {1, 2, 3}) {
    const LinearCase c = MakeLinearCase(seed);
    for (const char* spec : {"neutral", "var(0.25)", "var(0.75)", "wang(0.75)",
                             "wang(-0.75)", "cpw(0.71)", "cvar(0.25)"}) {
      const auto op = Op(spec);
      ASSERT_TRUE(op->IsLinear());
      const std::vector<double> rho =
          RiskAdjustedVector(*op, c.q, 3, c.bins.tau, c.bins.tau_hat);
      ASSERT_EQ(rho.size(), 3u);
      const double dot =
          std::inner_product(rho.begin(), rho.end(), c.w.begin(), 0.0);
      EXPECT_NEAR(RiskValue(*op, c.q, c.w, c.bins.tau, c.bins.tau_hat), dot,
                  1e-12)
          << spec << " seed " << seed;
    }
  }
}

TEST(RiskValue, MeanVarianceIsExactOnScalarizedQuantiles) {
  // q [4, 2], w = (½, ½) → z = 0.5, 1, 2.5, 4: mean 2,
  // variance (2.25 + 1 + 0.25 + 4)/4 = 1.875
  const Bins b = FixedBins(4);
  const std::vector<double> q = {0, 1, 1, 1, 2, 3, 5, 3};
  const std::vector<double> w = {0.5, 0.5};
  const auto op = Op("mean_variance(0.1)");
  EXPECT_FALSE(op->IsLinear());
  EXPECT_DOUBLE_EQ(RiskValue(*op, q, w, b.tau, b.tau_hat),
                   2.0 - 0.1 * std::sqrt(1.875));
  // its vector is the mean vector
  EXPECT_EQ(RiskAdjustedVector(*op, q, 2, b.tau, b.tau_hat),
            (std::vector<double>{2.0, 2.0}));
}

TEST(RiskAdjustedVector, WritesIntoTheGivenSpan) {
  const LinearCase c = MakeLinearCase(4);
  const auto op = Op("cvar(0.25)");
  std::vector<double> out(3, 123.0);
  RiskAdjustedVector(*op, c.q, 3, c.bins.tau, c.bins.tau_hat, out);
  EXPECT_EQ(out, RiskAdjustedVector(*op, c.q, 3, c.bins.tau, c.bins.tau_hat));
  // cvar(0.25) of 16 sorted quantiles: mean of the lowest four rows
  for (int i = 0; i < 3; ++i) {
    const double lowest4 =
        (c.q[0 * 3 + i] + c.q[1 * 3 + i] + c.q[2 * 3 + i] + c.q[3 * 3 + i]) / 4;
    EXPECT_NEAR(out[i], lowest4, 1e-12);
  }
}

TEST(MakeRiskOperator, ParsesSpecsIntoCanonicalNames) {
  EXPECT_EQ(Op("cvar(0.25)")->Name(), "cvar(0.25)");
  EXPECT_EQ(Op("wang(-0.75)")->Name(), "wang(-0.75)");
  EXPECT_EQ(Op("neutral")->Name(), "neutral");
  EXPECT_EQ(Op(" cvar( beta = 0.5 ) ")->Name(), "cvar(0.5)");
  EXPECT_EQ(Op("mean_variance(-0.1)")->Name(), "mean_variance(-0.1)");
}

TEST(MakeRiskOperator, BareNamesTakeThePapersRiskAverseValue) {
  EXPECT_EQ(Op("mean_variance")->Name(), "mean_variance(0.1)");
  EXPECT_EQ(Op("var")->Name(), "var(0.25)");
  EXPECT_EQ(Op("wang")->Name(), "wang(0.75)");
  EXPECT_EQ(Op("cpw")->Name(), "cpw(0.71)");
  EXPECT_EQ(Op("cvar")->Name(), "cvar(0.25)");
}

TEST(MakeRiskOperator, NamesRoundTrip) {
  for (const std::string& name : RiskOperatorNames()) {
    const auto op = Op(name);
    EXPECT_EQ(Op(op->Name())->Name(), op->Name());
  }
}

TEST(MakeRiskOperator, UnknownNameListsEveryOperator) {
  const auto op = MakeRiskOperator("cvarr(0.25)");
  ASSERT_FALSE(op.ok());
  EXPECT_EQ(op.status().code(), StatusCode::kNotFound);
  EXPECT_NE(op.status().message().find("cvarr"), std::string::npos);
  const std::vector<std::string> names = RiskOperatorNames();
  EXPECT_EQ(names.size(), 6u);
  for (const std::string& name : names) {
    EXPECT_NE(op.status().message().find(name), std::string::npos) << name;
  }
}

void ExpectInvalid(std::string_view spec, std::string_view fragment) {
  const auto op = MakeRiskOperator(spec);
  ASSERT_FALSE(op.ok()) << spec;
  EXPECT_EQ(op.status().code(), StatusCode::kInvalidArgument) << spec;
  EXPECT_NE(op.status().message().find(fragment), std::string::npos)
      << spec << ": " << op.status().message();
}

TEST(MakeRiskOperator, OutOfRangeParameterNamesTheRange) {
  ExpectInvalid("cvar(1.5)", "(0, 1]");
  ExpectInvalid("cvar(0)", "(0, 1]");
  ExpectInvalid("var(1)", "(0, 1)");
  ExpectInvalid("var(0)", "(0, 1)");
  ExpectInvalid("cpw(0.1)", "[0.28, 1]");
  ExpectInvalid("wang(inf)", "any finite value");
  ExpectInvalid("mean_variance(nan)", "any finite value");
}

TEST(MakeRiskOperator, RejectsMalformedParameters) {
  ExpectInvalid("neutral(0.5)", "takes no parameter");
  ExpectInvalid("cvar(abc)", "not a number");
  ExpectInvalid("cvar(0.1, 0.2)", "one parameter");
  ExpectInvalid("cvar(alpha=0.1)", "no parameter 'alpha'");
  EXPECT_FALSE(MakeRiskOperator("cvar(0.25").ok());
}

TEST(RiskOperatorHelp, HasOneLinePerOperator) {
  const std::string help = RiskOperatorHelp();
  EXPECT_EQ(std::count(help.begin(), help.end(), '\n'), 6);
  for (const std::string& name : RiskOperatorNames()) {
    EXPECT_NE(help.find(name), std::string::npos) << name;
  }
  EXPECT_NE(help.find("0.71"), std::string::npos);
}

}  // namespace
}  // namespace dsf
