#include "dsf/risk/risk_operator.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

#include "dsf/core/check.h"
#include "dsf/core/spec.h"
#include "dsf/risk/normal.h"
#include "dsf/risk/scratch.h"

namespace dsf {
namespace {

using internal::RiskScratch;

constexpr double kInf = std::numeric_limits<double>::infinity();

void CheckShapes(size_t n, std::span<const double> tau,
                 std::span<const double> tau_hat) {
  DSF_CHECK_GT(n, 0u);
  DSF_CHECK_EQ(tau.size(), n + 1);
  DSF_CHECK_EQ(tau_hat.size(), n);
}

// Shortest text that reads back as the same double: 0.25, -0.75, 0.1.
std::string FormatBeta(double beta) {
  std::array<char, 32> buf;
  const auto result = std::to_chars(buf.data(), buf.data() + buf.size(), beta);
  return std::string(buf.data(), result.ptr);
}

std::string WithBeta(std::string_view name, double beta) {
  return std::string(name) + "(" + FormatBeta(beta) + ")";
}

// A distorted expectation Σ_k [g(τ_{k+1}) − g(τ_k)] z_k (Appendix F.3).
class Distortion : public RiskOperator {
 public:
  void BinWeights(std::span<const double> tau, std::span<const double> tau_hat,
                  std::span<double> c) const override {
    CheckShapes(c.size(), tau, tau_hat);
    // exact bin masses of the distorted measure: one g per edge
    double g_lo = G(tau[0]);
    for (size_t k = 0; k < c.size(); ++k) {
      const double g_hi = G(tau[k + 1]);
      c[k] = g_hi - g_lo;
      g_lo = g_hi;
    }
  }

  double Evaluate(std::span<const double> z, std::span<const double> tau,
                  std::span<const double> tau_hat) const override {
    CheckShapes(z.size(), tau, tau_hat);
    double value = 0.0;
    double g_lo = G(tau[0]);
    for (size_t k = 0; k < z.size(); ++k) {
      const double g_hi = G(tau[k + 1]);
      value += (g_hi - g_lo) * z[k];
      g_lo = g_hi;
    }
    return value;
  }

 protected:
  // The distortion g: [0, 1] → [0, 1], non-decreasing, g(0) = 0, g(1) = 1.
  virtual double G(double u) const = 0;
};

class Neutral final : public Distortion {
 public:
  std::string Name() const override { return "neutral"; }

 protected:
  double G(double u) const override { return u; }
};

// g(u) = Φ(Φ⁻¹(u) + β); for Z ~ N(μ, σ²) the value is μ − βσ.
class Wang final : public Distortion {
 public:
  explicit Wang(double beta) : beta_(beta) {}
  std::string Name() const override { return WithBeta("wang", beta_); }

 protected:
  double G(double u) const override {
    return NormalCdf(NormalQuantile(u) + beta_);
  }

 private:
  double beta_;
};

// Tversky–Kahneman weighting g(u) = u^β / (u^β + (1 − u)^β)^{1/β}.
class Cpw final : public Distortion {
 public:
  explicit Cpw(double beta) : beta_(beta) {}
  std::string Name() const override { return WithBeta("cpw", beta_); }

 protected:
  double G(double u) const override {
    const double a = std::pow(u, beta_);
    return a / std::pow(a + std::pow(1.0 - u, beta_), 1.0 / beta_);
  }

 private:
  double beta_;
};

// g(u) = min(u/β, 1): the mean of the lowest β fraction of outcomes.
class Cvar final : public Distortion {
 public:
  explicit Cvar(double beta) : beta_(beta) {}
  std::string Name() const override { return WithBeta("cvar", beta_); }

  double Evaluate(std::span<const double> z, std::span<const double> tau,
                  std::span<const double> tau_hat) const override {
    CheckShapes(z.size(), tau, tau_hat);
    // only bins below β carry mass
    double value = 0.0;
    for (size_t k = 0; k < z.size() && tau[k] < beta_; ++k) {
      value += (std::min(tau[k + 1], beta_) - tau[k]) * z[k];
    }
    return value / beta_;
  }

 protected:
  double G(double u) const override { return std::min(u / beta_, 1.0); }

 private:
  double beta_;
};

// F⁻¹(β), interpolated linearly between the points τ̂ and clamped at the ends.
class Var final : public RiskOperator {
 public:
  explicit Var(double beta) : beta_(beta) {}
  std::string Name() const override { return WithBeta("var", beta_); }

  void BinWeights(std::span<const double> tau, std::span<const double> tau_hat,
                  std::span<double> c) const override {
    CheckShapes(c.size(), tau, tau_hat);
    std::fill(c.begin(), c.end(), 0.0);
    const auto [lo, t] = Bracket(tau_hat);
    c[lo] += 1.0 - t;
    if (t > 0.0) c[lo + 1] += t;
  }

  double Evaluate(std::span<const double> z, std::span<const double> tau,
                  std::span<const double> tau_hat) const override {
    CheckShapes(z.size(), tau, tau_hat);
    const auto [lo, t] = Bracket(tau_hat);
    return t > 0.0 ? (1.0 - t) * z[lo] + t * z[lo + 1] : z[lo];
  }

 private:
  // The point index lo and weight t with β = (1 − t) τ̂_lo + t τ̂_{lo+1};
  // t = 0 when β is outside [τ̂_0, τ̂_{N−1}].
  std::pair<size_t, double> Bracket(std::span<const double> tau_hat) const {
    const size_t hi = std::upper_bound(tau_hat.begin(), tau_hat.end(), beta_) -
                      tau_hat.begin();
    if (hi == 0) return {0, 0.0};
    if (hi == tau_hat.size()) return {hi - 1, 0.0};
    // τ̂_{hi−1} <= β < τ̂_hi, so the gap is positive
    const double t =
        (beta_ - tau_hat[hi - 1]) / (tau_hat[hi] - tau_hat[hi - 1]);
    return {hi - 1, t};
  }

  double beta_;
};

// E[Z] − β·std[Z] with the exact bin masses τ_{k+1} − τ_k.
class MeanVariance final : public RiskOperator {
 public:
  explicit MeanVariance(double beta) : beta_(beta) {}
  std::string Name() const override { return WithBeta("mean_variance", beta_); }
  bool IsLinear() const override { return false; }

  void BinWeights(std::span<const double> tau, std::span<const double> tau_hat,
                  std::span<double> c) const override {
    DSF_CHECK_MSG(false, Name() << " is not linear: it has no bin weights; "
                                   "call Evaluate or RiskValue");
  }

  double Evaluate(std::span<const double> z, std::span<const double> tau,
                  std::span<const double> tau_hat) const override {
    CheckShapes(z.size(), tau, tau_hat);
    double mean = 0.0;
    for (size_t k = 0; k < z.size(); ++k) mean += (tau[k + 1] - tau[k]) * z[k];
    double var = 0.0;
    for (size_t k = 0; k < z.size(); ++k) {
      const double e = z[k] - mean;
      var += (tau[k + 1] - tau[k]) * e * e;
    }
    return mean - beta_ * std::sqrt(std::max(var, 0.0));
  }

 private:
  double beta_;
};

// One row of the registry: the single list every lookup, error and help
// line is made from.
struct RiskOperatorEntry {
  std::string_view name;
  std::string_view help;          // one line: what the value means
  bool has_parameter;             // false: the spec takes no "(beta)"
  double default_beta;            // the paper's risk-averse value
  std::string_view paper_values;  // Appendix F.3
  double lo, hi;                  // admissible β, ends excluded when open
  bool lo_open, hi_open;
  std::unique_ptr<RiskOperator> (*make)(double beta);
};

template <typename Op>
std::unique_ptr<RiskOperator> Make(double beta) {
  return std::make_unique<Op>(beta);
}

std::unique_ptr<RiskOperator> MakeNeutral(double) {
  return std::make_unique<Neutral>();
}

// CPW's g stops being monotone for β below about 0.279 (Ingersoll 2008), so
// its distorted expectation is no longer a risk measure there; above 1 the
// weighting turns risk-seeking, which the paper does not use.
const std::array<RiskOperatorEntry, 6> kRiskOperators = {{
    {"neutral", "mean E[Z]", false, 0.0, "-", 0, 0, false, false, &MakeNeutral},
    {"mean_variance", "E[Z] - beta * std[Z] (not linear in w)", true, 0.1,
     "0.1 averse, -0.1 seeking", -kInf, kInf, true, true, &Make<MeanVariance>},
    {"var", "value at risk F^-1(beta), interpolated between quantiles", true,
     0.25, "0.25 averse, 0.75 seeking", 0.0, 1.0, true, true, &Make<Var>},
    {"wang", "Wang distortion g(u) = Phi(Phi^-1(u) + beta)", true, 0.75,
     "0.75 averse, -0.75 seeking", -kInf, kInf, true, true, &Make<Wang>},
    {"cpw", "CPW weighting g(u) = u^b / (u^b + (1-u)^b)^(1/b)", true, 0.71,
     "0.71", 0.28, 1.0, false, false, &Make<Cpw>},
    {"cvar", "conditional value at risk: mean of the lowest beta fraction",
     true, 0.25, "0.25", 0.0, 1.0, true, false, &Make<Cvar>},
}};

std::string RangeText(const RiskOperatorEntry& e) {
  if (e.lo == -kInf && e.hi == kInf) return "any finite value";
  return std::string(e.lo_open ? "(" : "[") + FormatBeta(e.lo) + ", " +
         FormatBeta(e.hi) + (e.hi_open ? ")" : "]");
}

bool InRange(const RiskOperatorEntry& e, double beta) {
  if (!std::isfinite(beta)) return false;
  const bool above = e.lo_open ? beta > e.lo : beta >= e.lo;
  const bool below = e.hi_open ? beta < e.hi : beta <= e.hi;
  return above && below;
}

std::string NameList() {
  std::string out;
  for (const auto& e : kRiskOperators) {
    if (!out.empty()) out += ", ";
    out += e.name;
  }
  return out;
}

}  // namespace

double RiskOperator::Evaluate(std::span<const double> z,
                              std::span<const double> tau,
                              std::span<const double> tau_hat) const {
  RiskScratch c(z.size());
  BinWeights(tau, tau_hat, c.span());
  double value = 0.0;
  for (size_t k = 0; k < z.size(); ++k) value += c.span()[k] * z[k];
  return value;
}

StatusOr<std::unique_ptr<RiskOperator>> MakeRiskOperator(
    std::string_view spec) {
  DSF_ASSIGN_OR_RETURN(const ParsedSpec parsed, ParseSpec(spec));
  const auto entry =
      std::find_if(kRiskOperators.begin(), kRiskOperators.end(),
                   [&](const auto& e) { return e.name == parsed.name; });
  if (entry == kRiskOperators.end()) {
    return Status::NotFound("unknown risk operator '" + parsed.name +
                            "'; choose one of: " + NameList());
  }
  const std::string name(entry->name);

  // no parameter: the paper's risk-averse default
  if (parsed.args.empty()) return entry->make(entry->default_beta);
  if (!entry->has_parameter) {
    return Status::InvalidArgument("risk operator '" + name +
                                   "' takes no parameter; write '" + name +
                                   "'");
  }
  if (parsed.args.size() > 1) {
    return Status::InvalidArgument("risk operator '" + name +
                                   "' takes one parameter beta, e.g. '" +
                                   WithBeta(name, entry->default_beta) + "'");
  }
  const auto& [key, value] = parsed.args[0];
  if (!key.empty() && key != "beta") {
    return Status::InvalidArgument("risk operator '" + name +
                                   "' has no parameter '" + key +
                                   "'; its one parameter is beta");
  }
  DSF_ASSIGN_OR_RETURN(const double beta, SpecDouble("beta", value));
  if (!InRange(*entry, beta)) {
    return Status::InvalidArgument(
        "risk operator '" + name + "': beta = " + value + " is outside " +
        RangeText(*entry) + " (paper: " + std::string(entry->paper_values) +
        ")");
  }
  return entry->make(beta);
}

std::string RiskOperatorHelp() {
  std::ostringstream out;
  for (const auto& e : kRiskOperators) {
    std::string head(e.name);
    if (e.has_parameter) {
      head += "(beta)";
    }
    out << head << std::string(head.size() < 22 ? 22 - head.size() : 1, ' ')
        << e.help;
    if (e.has_parameter) {
      out << "; beta in " << RangeText(e) << ", default "
          << FormatBeta(e.default_beta) << " (paper: " << e.paper_values << ")";
    }
    out << "\n";
  }
  return out.str();
}

std::vector<std::string> RiskOperatorNames() {
  std::vector<std::string> names;
  for (const auto& e : kRiskOperators) names.emplace_back(e.name);
  return names;
}

void SortQuantiles(std::span<double> q, int d) {
  DSF_CHECK_GT(d, 0);
  DSF_CHECK_EQ(q.size() % d, 0u);
  const size_t n = q.size() / d;
  RiskScratch column(n);
  std::span<double> col = column.span();
  for (int i = 0; i < d; ++i) {
    // most columns come out of a learner already sorted: check first
    bool sorted = true;
    for (size_t k = 1; k < n && sorted; ++k) {
      sorted = q[(k - 1) * d + i] <= q[k * d + i];
    }
    if (sorted) continue;
    for (size_t k = 0; k < n; ++k) col[k] = q[k * d + i];
    std::sort(col.begin(), col.end());
    for (size_t k = 0; k < n; ++k) q[k * d + i] = col[k];
  }
}

void RiskAdjustedVector(const RiskOperator& op, std::span<const double> q,
                        int d, std::span<const double> tau,
                        std::span<const double> tau_hat,
                        std::span<double> out) {
  const size_t n = tau_hat.size();
  CheckShapes(n, tau, tau_hat);
  DSF_CHECK_EQ(q.size(), n * d);
  DSF_CHECK_EQ(out.size(), static_cast<size_t>(d));

  // c [N]: the operator's bin weights, or the bin masses (mean vector)
  RiskScratch scratch(n);
  std::span<double> c = scratch.span();
  if (op.IsLinear()) {
    op.BinWeights(tau, tau_hat, c);
  } else {
    for (size_t k = 0; k < n; ++k) c[k] = tau[k + 1] - tau[k];
  }

  // ρ [D] = Σ_k c_k q_k
  std::fill(out.begin(), out.end(), 0.0);
  for (size_t k = 0; k < n; ++k) {
    for (int i = 0; i < d; ++i) out[i] += c[k] * q[k * d + i];
  }
}

std::vector<double> RiskAdjustedVector(const RiskOperator& op,
                                       std::span<const double> q, int d,
                                       std::span<const double> tau,
                                       std::span<const double> tau_hat) {
  std::vector<double> out(d);
  RiskAdjustedVector(op, q, d, tau, tau_hat, out);
  return out;
}

double RiskValue(const RiskOperator& op, std::span<const double> q,
                 std::span<const double> w, std::span<const double> tau,
                 std::span<const double> tau_hat) {
  const size_t n = tau_hat.size();
  const size_t d = w.size();
  CheckShapes(n, tau, tau_hat);
  DSF_CHECK_EQ(q.size(), n * d);

  // z [N] = q [N, D] · w [D]
  RiskScratch scratch(n);
  std::span<double> z = scratch.span();
  for (size_t k = 0; k < n; ++k) {
    double s = 0.0;
    for (size_t i = 0; i < d; ++i) s += q[k * d + i] * w[i];
    z[k] = s;
  }
  // sorted already for w >= 0; a weight a solver left at -1e-17 may swap ties
  if (!std::is_sorted(z.begin(), z.end())) std::sort(z.begin(), z.end());
  return op.Evaluate(z, tau, tau_hat);
}

}  // namespace dsf
