#include "dsf/envs/tabular/oracles.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// Ties in a greedy argmax: within 1e-12, relative to the best value when it
// exceeds 1 in magnitude.
bool WithinTie(double q, double best) {
  return q >= best - 1e-12 * std::max(1.0, std::abs(best));
}

void CheckSolverArguments(const TabularModel& model, double gamma, double tol) {
  DSF_CHECK_GT(model.num_states, 0);
  DSF_CHECK_GE(gamma, 0.0);
  DSF_CHECK_LT(gamma, 1.0);
  DSF_CHECK_GT(tol, 0.0);
}

void CheckPolicy(const TabularModel& model, const TabularPolicy& policy) {
  DSF_CHECK_EQ(policy.probs.size(),
               static_cast<size_t>(model.num_states) * model.num_actions);
}

// ψ^π(s, a) for every (s, a) from the state SF v(s) = Σ_a π(a|s) ψ(s, a):
// one backup ψ(s, a) = Σ_o p_o [φ_o + γ (1 − term_o) v(next_o)].
std::vector<double> PsiFromStateSf(const TabularModel& model,
                                   std::span<const double> v, double gamma) {
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;
  std::vector<double> psi(static_cast<size_t>(S) * A * D, 0.0);  // [S*A*D]
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      double* out = &psi[(static_cast<size_t>(s) * A + a) * D];
      for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
        const double p = model.prob[o];
        const double* phi = &model.phi[static_cast<size_t>(o) * D];
        const double g = model.terminal[o] ? 0.0 : gamma;
        const double* vn = &v[static_cast<size_t>(model.next[o]) * D];
        for (int d = 0; d < D; ++d) out[d] += p * (phi[d] + g * vn[d]);
      }
    }
  }
  return psi;
}

}  // namespace

TabularPolicy TabularPolicy::Deterministic(std::span<const int> actions,
                                           int num_actions) {
  DSF_CHECK_GT(num_actions, 0);
  TabularPolicy policy;
  policy.probs.assign(actions.size() * num_actions, 0.0);
  for (size_t s = 0; s < actions.size(); ++s) {
    DSF_CHECK_GE(actions[s], 0);
    DSF_CHECK_LT(actions[s], num_actions);
    policy.probs[s * num_actions + actions[s]] = 1.0;
  }
  return policy;
}

TabularPolicy TabularPolicy::Uniform(int num_states, int num_actions) {
  DSF_CHECK_GT(num_states, 0);
  DSF_CHECK_GT(num_actions, 0);
  TabularPolicy policy;
  policy.probs.assign(static_cast<size_t>(num_states) * num_actions,
                      1.0 / num_actions);
  return policy;
}

std::vector<double> PolicyPsi(const TabularModel& model,
                              const TabularPolicy& policy, double gamma,
                              double tol) {
  CheckSolverArguments(model, gamma, tol);
  CheckPolicy(model, policy);
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;

  // Gauss-Seidel sweeps on the state SF v(s) = Σ_a π(a|s) ψ(s, a), in
  // reverse state order (builders number states outward from the start, so
  // values flow back toward it within a sweep); stop on max-norm change < tol
  std::vector<double> v(static_cast<size_t>(S) * D, 0.0);  // [S*D]
  std::vector<double> acc(D);
  double change = std::numeric_limits<double>::infinity();
  while (change >= tol) {
    change = 0.0;
    for (int s = S - 1; s >= 0; --s) {
      std::fill(acc.begin(), acc.end(), 0.0);
      for (int a = 0; a < A; ++a) {
        const double pa = policy.probs[static_cast<size_t>(s) * A + a];
        if (pa == 0.0) continue;
        for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
          const double p = pa * model.prob[o];
          const double* phi = &model.phi[static_cast<size_t>(o) * D];
          const double g = model.terminal[o] ? 0.0 : gamma;
          const double* vn = &v[static_cast<size_t>(model.next[o]) * D];
          for (int d = 0; d < D; ++d) acc[d] += p * (phi[d] + g * vn[d]);
        }
      }
      double* vs = &v[static_cast<size_t>(s) * D];
      for (int d = 0; d < D; ++d) {
        change = std::max(change, std::abs(acc[d] - vs[d]));
        vs[d] = acc[d];
      }
    }
  }
  return PsiFromStateSf(model, v, gamma);
}

std::vector<double> PolicyQ(const TabularModel& model,
                            const TabularPolicy& policy,
                            std::span<const double> w, double gamma,
                            double tol) {
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(model.feature_dim));
  const std::vector<double> psi = PolicyPsi(model, policy, gamma, tol);
  const size_t pairs =
      static_cast<size_t>(model.num_states) * model.num_actions;
  const int D = model.feature_dim;
  std::vector<double> q(pairs, 0.0);  // [S*A]
  for (size_t i = 0; i < pairs; ++i) {
    for (int d = 0; d < D; ++d) q[i] += psi[i * D + d] * w[d];
  }
  return q;
}

OptimalSolution SolveOptimal(const TabularModel& model,
                             std::span<const double> w, double gamma,
                             double tol) {
  CheckSolverArguments(model, gamma, tol);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(model.feature_dim));
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;
  const int O = model.NumOutcomes();

  // scalar rewards r_o = φ_oᵀw
  std::vector<double> reward(O, 0.0);  // [O]
  for (int o = 0; o < O; ++o) {
    const double* phi = &model.phi[static_cast<size_t>(o) * D];
    for (int d = 0; d < D; ++d) reward[o] += phi[d] * w[d];
  }
  const auto backup = [&](std::span<const double> value, int s, int a) {
    double q = 0.0;
    for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
      const double g = model.terminal[o] ? 0.0 : gamma;
      q += model.prob[o] * (reward[o] + g * value[model.next[o]]);
    }
    return q;
  };

  // value iteration, Gauss-Seidel in reverse state order, until the max-norm
  // change of V is below tol
  std::vector<double> value(S, 0.0);  // [S]
  double change = std::numeric_limits<double>::infinity();
  while (change >= tol) {
    change = 0.0;
    for (int s = S - 1; s >= 0; --s) {
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) best = std::max(best, backup(value, s, a));
      change = std::max(change, std::abs(best - value[s]));
      value[s] = best;
    }
  }

  // Q* by one backup of V*, the greedy policy (lowest index among ties), and
  // its exact SFs
  OptimalSolution solution;
  solution.q.resize(static_cast<size_t>(S) * A);
  solution.policy.resize(S);
  for (int s = 0; s < S; ++s) {
    double* q = &solution.q[static_cast<size_t>(s) * A];
    double best = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < A; ++a) {
      q[a] = backup(value, s, a);
      best = std::max(best, q[a]);
    }
    int chosen = 0;
    while (!WithinTie(q[chosen], best)) ++chosen;
    solution.policy[s] = chosen;
  }
  solution.psi = PolicyPsi(
      model, TabularPolicy::Deterministic(solution.policy, A), gamma, tol);
  return solution;
}

std::vector<double> InitialPsi(const TabularModel& model,
                               const TabularPolicy& policy,
                               std::span<const double> psi) {
  CheckPolicy(model, policy);
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;
  DSF_CHECK_EQ(psi.size(), static_cast<size_t>(S) * A * D);
  std::vector<double> out(D, 0.0);  // [D]
  for (int s = 0; s < S; ++s) {
    const double mu = model.initial[s];
    if (mu == 0.0) continue;
    for (int a = 0; a < A; ++a) {
      const double pa = policy.probs[static_cast<size_t>(s) * A + a];
      const double* row = &psi[(static_cast<size_t>(s) * A + a) * D];
      for (int d = 0; d < D; ++d) out[d] += mu * pa * row[d];
    }
  }
  return out;
}

std::vector<int> GreedyPolicy(const TabularModel& model,
                              std::span<const double> psi,
                              std::span<const double> w) {
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;
  DSF_CHECK_EQ(psi.size(), static_cast<size_t>(S) * A * D);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(D));
  std::vector<int> policy(S, 0);  // [S]
  std::vector<double> q(A);
  for (int s = 0; s < S; ++s) {
    double best = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < A; ++a) {
      const double* row = &psi[(static_cast<size_t>(s) * A + a) * D];
      q[a] = 0.0;
      for (int d = 0; d < D; ++d) q[a] += row[d] * w[d];
      best = std::max(best, q[a]);
    }
    int chosen = 0;
    while (!WithinTie(q[chosen], best)) ++chosen;
    policy[s] = chosen;
  }
  return policy;
}

std::vector<double> MonteCarloReturns(const TabularModel& model,
                                      const TabularPolicy& policy, int s, int a,
                                      double gamma, int episodes, int horizon,
                                      Rng& rng) {
  CheckPolicy(model, policy);
  const int A = model.num_actions;
  const int D = model.feature_dim;
  DSF_CHECK(s >= 0 && s < model.num_states);
  DSF_CHECK(a >= 0 && a < A);
  DSF_CHECK_GE(episodes, 0);
  DSF_CHECK_GT(horizon, 0);
  std::vector<double> returns(static_cast<size_t>(episodes) * D, 0.0);
  for (int e = 0; e < episodes; ++e) {
    // one episode from (s, a), then π, accumulating γ^t φ_t
    double* ret = &returns[static_cast<size_t>(e) * D];
    int state = s;
    int action = a;
    double discount = 1.0;
    for (int t = 0; t < horizon; ++t) {
      const int o = SampleOutcome(model, state, action, rng);
      const double* phi = &model.phi[static_cast<size_t>(o) * D];
      for (int d = 0; d < D; ++d) ret[d] += discount * phi[d];
      if (model.terminal[o]) break;
      state = model.next[o];
      discount *= gamma;
      action = rng.Categorical(std::span<const double>(
          &policy.probs[static_cast<size_t>(state) * A], A));
    }
  }
  return returns;
}

}  // namespace dsf
