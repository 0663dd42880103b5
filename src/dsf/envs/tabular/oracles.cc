#include "dsf/envs/tabular/oracles.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <utility>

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

// The successors of each state, next[o] of the non-terminal outcomes of
// the actions `uses(s, a)` keeps, as offsets `begin` [S + 1] into `next`.
struct Successors {
  std::vector<int> begin;
  std::vector<int> next;
};

template <typename Uses>
Successors GraphOf(const TabularModel& model, Uses uses) {
  const int S = model.num_states;
  const int A = model.num_actions;
  Successors g;
  g.begin.assign(static_cast<size_t>(S) + 1, 0);
  g.next.reserve(model.NumOutcomes());
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      if (!uses(s, a)) continue;
      for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
        if (!model.terminal[o]) g.next.push_back(model.next[o]);
      }
    }
    g.begin[s + 1] = static_cast<int>(g.next.size());
  }
  return g;
}

// Tarjan's algorithm without recursion. It completes a component after
// every component reachable from it, which is the order SolveOrder lists.
SolveOrder ComponentOrder(const Successors& g) {
  const int S = static_cast<int>(g.begin.size()) - 1;
  std::vector<int> index(S, -1), low(S, 0), stack;
  std::vector<uint8_t> on_stack(S, 0);
  std::vector<std::pair<int, int>> call;  // (state, its next edge)
  SolveOrder order;
  order.states.reserve(S);
  order.begin.push_back(0);
  int counter = 0;
  const auto open = [&](int s) {
    index[s] = low[s] = counter++;
    stack.push_back(s);
    on_stack[s] = 1;
    call.emplace_back(s, g.begin[s]);
  };
  for (int root = 0; root < S; ++root) {
    if (index[root] >= 0) continue;
    open(root);
    while (!call.empty()) {
      const int s = call.back().first;
      const int e = call.back().second;
      if (e < g.begin[s + 1]) {
        ++call.back().second;
        const int t = g.next[e];
        if (index[t] < 0) {
          open(t);
        } else if (on_stack[t]) {
          low[s] = std::min(low[s], index[t]);
        }
        continue;
      }
      call.pop_back();
      if (!call.empty()) {
        const int parent = call.back().first;
        low[parent] = std::min(low[parent], low[s]);
      }
      if (low[s] != index[s]) continue;
      const size_t first = order.states.size();
      int t;
      do {
        t = stack.back();
        stack.pop_back();
        on_stack[t] = 0;
        order.states.push_back(t);
      } while (t != s);
      std::sort(order.states.begin() + first, order.states.end(),
                std::greater<int>());
      order.begin.push_back(static_cast<int>(order.states.size()));
    }
  }
  return order;
}

// Whether s is its own successor through an action `uses(s, a)` keeps.
template <typename Uses>
bool HasSelfEdge(const TabularModel& model, int s, Uses uses) {
  for (int a = 0; a < model.num_actions; ++a) {
    if (!uses(s, a)) continue;
    for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
      if (!model.terminal[o] && model.next[o] == s) return true;
    }
  }
  return false;
}

// Gauss-Seidel sweeps `backup(i)` (which stores the new value of item i
// and returns its max-norm change) over each component of `order` in turn
// until a sweep of it changes no value by tol or more. An item that is a
// component of its own and not its own successor (`self_edge(i)` false)
// has its converged value after one backup from its converged successors.
template <typename SelfEdge, typename Backup>
void SweepComponents(const SolveOrder& order, SelfEdge self_edge, double tol,
                     Backup backup) {
  for (size_t c = 0; c + 1 < order.begin.size(); ++c) {
    const int first = order.begin[c];
    const int last = order.begin[c + 1];
    if (last - first == 1 && !self_edge(order.states[first])) {
      backup(order.states[first]);
      continue;
    }
    double change = std::numeric_limits<double>::infinity();
    while (change >= tol) {
      change = 0.0;
      for (int i = first; i < last; ++i) {
        change = std::max(change, backup(order.states[i]));
      }
    }
  }
}

// Scalar rewards r_o = φ_oᵀw and the backups of value iteration for w.
class ScalarBackup {
 public:
  ScalarBackup(const TabularModel& model, std::span<const double> w,
               double gamma)
      : model_(model), gamma_(gamma), reward_(model.NumOutcomes(), 0.0) {
    const int D = model.feature_dim;
    for (int o = 0; o < model.NumOutcomes(); ++o) {
      const double* phi = &model.phi[static_cast<size_t>(o) * D];
      for (int d = 0; d < D; ++d) reward_[o] += phi[d] * w[d];
    }
  }

  // Q(s, a) = Σ_o p_o [r_o + γ (1 − term_o) V(next_o)]
  double Q(std::span<const double> value, int s, int a) const {
    double q = 0.0;
    for (int o = model_.Begin(s, a); o < model_.End(s, a); ++o) {
      const double g = model_.terminal[o] ? 0.0 : gamma_;
      q += model_.prob[o] * (reward_[o] + g * value[model_.next[o]]);
    }
    return q;
  }

  // The greedy action of s (lowest index among ties); its Q values into q
  // ([A]).
  int Greedy(std::span<const double> value, int s, double* q) const {
    double best = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < model_.num_actions; ++a) {
      q[a] = Q(value, s, a);
      best = std::max(best, q[a]);
    }
    int chosen = 0;
    while (!WithinTie(q[chosen], best)) ++chosen;
    return chosen;
  }

 private:
  const TabularModel& model_;
  double gamma_;
  std::vector<double> reward_;  // [O]
};

// V*_w by value iteration, Gauss-Seidel one component of `order` at a time
// (SolveOrder; the model's own when null), until the max-norm change of V
// over a sweep of the component is below tol. Returns [S].
std::vector<double> OptimalValues(const TabularModel& model,
                                  const ScalarBackup& backup, double tol,
                                  const SolveOrder* order) {
  const int S = model.num_states;
  const int A = model.num_actions;
  SolveOrder own;
  if (order == nullptr) {
    own = ModelSolveOrder(model);
    order = &own;
  }
  DSF_CHECK_EQ(order->states.size(), static_cast<size_t>(S));
  std::vector<double> value(S, 0.0);  // [S]
  SweepComponents(
      *order,
      [&](int s) {
        return HasSelfEdge(model, s, [](int, int) { return true; });
      },
      tol,
      [&](int s) {
        double best = -std::numeric_limits<double>::infinity();
        for (int a = 0; a < A; ++a)
          best = std::max(best, backup.Q(value, s, a));
        const double change = std::abs(best - value[s]);
        value[s] = best;
        return change;
      });
  return value;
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

  // Gauss-Seidel sweeps on the state SF v(s) = Σ_a π(a|s) ψ(s, a), one
  // component of the policy's graph at a time (SolveOrder)
  const auto uses = [&](int s, int a) {
    return policy.probs[static_cast<size_t>(s) * A + a] != 0.0;
  };
  const SolveOrder order = ComponentOrder(GraphOf(model, uses));
  std::vector<double> v(static_cast<size_t>(S) * D, 0.0);  // [S*D]
  std::vector<double> acc(D);
  SweepComponents(
      order, [&](int s) { return HasSelfEdge(model, s, uses); }, tol,
      [&](int s) {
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
        double change = 0.0;
        for (int d = 0; d < D; ++d) {
          change = std::max(change, std::abs(acc[d] - vs[d]));
          vs[d] = acc[d];
        }
        return change;
      });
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

SolveOrder ModelSolveOrder(const TabularModel& model) {
  DSF_CHECK_GT(model.num_states, 0);
  return ComponentOrder(GraphOf(model, [](int, int) { return true; }));
}

OptimalSolution SolveOptimal(const TabularModel& model,
                             std::span<const double> w, double gamma,
                             double tol, const SolveOrder* order) {
  CheckSolverArguments(model, gamma, tol);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(model.feature_dim));
  const int S = model.num_states;
  const int A = model.num_actions;
  const ScalarBackup backup(model, w, gamma);
  const std::vector<double> value = OptimalValues(model, backup, tol, order);

  // Q* by one backup of V*, the greedy policy (lowest index among ties), and
  // its exact SFs
  OptimalSolution solution;
  solution.q.resize(static_cast<size_t>(S) * A);
  solution.policy.resize(S);
  for (int s = 0; s < S; ++s) {
    solution.policy[s] =
        backup.Greedy(value, s, &solution.q[static_cast<size_t>(s) * A]);
  }
  solution.psi = PolicyPsi(
      model, TabularPolicy::Deterministic(solution.policy, A), gamma, tol);
  return solution;
}

std::vector<double> OptimalInitialPsi(const TabularModel& model,
                                      std::span<const double> w, double gamma,
                                      double tol, const SolveOrder* order) {
  CheckSolverArguments(model, gamma, tol);
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(model.feature_dim));
  const int S = model.num_states;
  const int A = model.num_actions;
  const int D = model.feature_dim;
  const ScalarBackup backup(model, w, gamma);
  const std::vector<double> value = OptimalValues(model, backup, tol, order);

  // The states the greedy policy reaches from the start, numbered in the
  // order they are found, with their greedy actions and their successors
  // (local numbers) under those actions.
  std::vector<int> local(S, -1);
  std::vector<int> reached, action;
  const auto reach = [&](int s) {
    if (local[s] >= 0) return;
    local[s] = static_cast<int>(reached.size());
    reached.push_back(s);
  };
  for (int s = 0; s < S; ++s) {
    if (model.initial[s] != 0.0) reach(s);
  }
  std::vector<double> q(A);
  Successors g;
  g.begin.push_back(0);
  for (size_t i = 0; i < reached.size(); ++i) {
    const int s = reached[i];
    const int a = backup.Greedy(value, s, q.data());
    action.push_back(a);
    for (int o = model.Begin(s, a); o < model.End(s, a); ++o) {
      if (model.terminal[o]) continue;
      reach(model.next[o]);
      g.next.push_back(local[model.next[o]]);
    }
    g.begin.push_back(static_cast<int>(g.next.size()));
  }

  // The state SF v of those states, one component of their graph at a
  // time, as PolicyPsi does for every state; then Σ_s μ(s) v(s).
  const int R = static_cast<int>(reached.size());
  std::vector<double> v(static_cast<size_t>(R) * D, 0.0);  // [R*D]
  std::vector<double> acc(D);
  SweepComponents(
      ComponentOrder(g),
      [&](int i) {
        for (int e = g.begin[i]; e < g.begin[i + 1]; ++e) {
          if (g.next[e] == i) return true;
        }
        return false;
      },
      tol,
      [&](int i) {
        const int s = reached[i];
        std::fill(acc.begin(), acc.end(), 0.0);
        int e = g.begin[i];
        for (int o = model.Begin(s, action[i]); o < model.End(s, action[i]);
             ++o) {
          const double p = model.prob[o];
          const double* phi = &model.phi[static_cast<size_t>(o) * D];
          const double gamma_o = model.terminal[o] ? 0.0 : gamma;
          const double* vn = model.terminal[o]
                                 ? phi
                                 : &v[static_cast<size_t>(g.next[e++]) * D];
          for (int d = 0; d < D; ++d) {
            acc[d] += p * (phi[d] + gamma_o * vn[d]);
          }
        }
        double* vs = &v[static_cast<size_t>(i) * D];
        double change = 0.0;
        for (int d = 0; d < D; ++d) {
          change = std::max(change, std::abs(acc[d] - vs[d]));
          vs[d] = acc[d];
        }
        return change;
      });
  std::vector<double> out(D, 0.0);  // [D]
  for (int i = 0; i < R; ++i) {
    const double mu = model.initial[reached[i]];
    if (mu == 0.0) continue;
    for (int d = 0; d < D; ++d)
      out[d] += mu * v[static_cast<size_t>(i) * D + d];
  }
  return out;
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
