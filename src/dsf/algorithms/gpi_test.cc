#include "dsf/algorithms/gpi.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/agents/test_util.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

using testing::Risk;

using testing::State;

TEST(GpiArgmax, PicksTheLargestValueOverPoliciesAndActions) {
  // [P=2, A=3]: the maximum 5 is policy 1, action 0.
  const std::vector<double> values = {1, 4, 2, 5, 0, 3};
  const GpiChoice c = GpiArgmax(values, 2, 3);
  EXPECT_EQ(c.action, 0);
  EXPECT_EQ(c.policy, 1);
  EXPECT_EQ(c.value, 5.0);
}

TEST(GpiArgmax, TiesGoToTheLowestActionThenTheLowestPolicy) {
  // 7 at (policy 0, action 2), (policy 1, action 1), (policy 2, action 1):
  // the lowest action is 1, then the lowest policy with it is 1.
  const std::vector<double> values = {0, 3, 7, 1, 7, 2, 0, 7, 7};
  const GpiChoice c = GpiArgmax(values, 3, 3);
  EXPECT_EQ(c.action, 1);
  EXPECT_EQ(c.policy, 1);
  EXPECT_EQ(c.value, 7.0);
}

TEST(Library, KeepsMembersInOrder) {
  Library library;
  EXPECT_TRUE(library.empty());
  library.Add(std::make_unique<TabularSfPolicy>(
      1, 1, 1, std::vector<double>{1.0}, std::vector<double>{2.0}));
  library.Add(std::make_unique<TabularSfPolicy>(
      1, 1, 1, std::vector<double>{1.0}, std::vector<double>{3.0}));
  const std::vector<const Policy*> members = library.Members();
  ASSERT_EQ(members.size(), 2u);
  EXPECT_EQ(members[0], &library.at(0));
  EXPECT_EQ(members[1], &library.at(1));
}

// Eq. 3 (Barreto et al. 2017, Theorem 1): with exact SFs, the GPI policy over
// a library is at least as good as every member in every state:
// Q^{π_GPI}(s, π_GPI(s)) ≥ max_i V^{π_i}(s).
TEST(GpiEvaluator, GpiPolicyIsAtLeastAsGoodAsEveryMember) {
  const auto neutral = Risk("neutral");
  for (int seed = 0; seed < 4; ++seed) {
    RandomMdpConfig mdp;
    mdp.states = 25;
    mdp.actions = 4;
    mdp.features = 3;
    mdp.seed = 100 + seed;
    const auto model = MakeRandomMdpModel(mdp);
    const int S = model->num_states, A = model->num_actions;
    const int D = model->feature_dim;
    const double gamma = kRandomMdpGamma;
    Rng rng(seed);

    // A library of 5 random deterministic policies with their exact ψ.
    std::vector<std::unique_ptr<TabularSfPolicy>> owned;
    std::vector<const Policy*> library;
    std::vector<TabularPolicy> tabular;
    for (int p = 0; p < 5; ++p) {
      std::vector<int> actions(S);
      for (int& a : actions) a = rng.UniformInt(A);
      tabular.push_back(TabularPolicy::Deterministic(actions, A));
      owned.push_back(std::make_unique<TabularSfPolicy>(
          S, A, D, SampleDirichlet1(D, rng),
          PolicyPsi(*model, tabular.back(), gamma)));
      library.push_back(owned.back().get());
    }

    for (int task = 0; task < 3; ++task) {
      const std::vector<double> w = SampleDirichlet1(D, rng);
      GpiEvaluator gpi(A, D);
      std::vector<int> gpi_actions(S);
      for (int s = 0; s < S; ++s) {
        gpi_actions[s] = gpi.Choose(library, State(s), w, *neutral).action;
      }
      const std::vector<double> q_gpi = PolicyQ(
          *model, TabularPolicy::Deterministic(gpi_actions, A), w, gamma);
      for (const TabularPolicy& member : tabular) {
        const std::vector<double> q = PolicyQ(*model, member, w, gamma);
        for (int s = 0; s < S; ++s) {
          double v_member = 0.0;
          for (int a = 0; a < A; ++a) {
            v_member += member.probs[s * A + a] * q[s * A + a];
          }
          EXPECT_GE(q_gpi[s * A + gpi_actions[s]], v_member - 1e-9)
              << "seed " << seed << " task " << task << " state " << s;
        }
      }
    }
  }
}

// Two actions at one state, N = 4 quantiles, D = 1: action 0 is safe (every
// quantile 1, mean 1), action 1 risky (−4, 2, 3, 5: mean 1.5,
// CVaR(0.25) = −4). Neutral DGPI picks the risky action, CVaR the safe one.
TEST(GpiEvaluator, DgpiUnderCvarPrefersTheSafeAction) {
  const std::vector<double> table = {1, 1, 1, 1, -4, 2, 3, 5};
  std::vector<std::unique_ptr<Policy>> owned;
  owned.push_back(std::make_unique<TabularDsfPolicy>(
      1, 2, 1, 4, std::vector<double>{1.0}, table));
  const std::vector<const Policy*> library = {owned[0].get()};
  const std::vector<double> w = {1.0};
  GpiEvaluator gpi(2, 1);

  const auto neutral = Risk("neutral");
  const GpiChoice mean_choice = gpi.Choose(library, State(0), w, *neutral);
  EXPECT_EQ(mean_choice.action, 1);
  EXPECT_DOUBLE_EQ(mean_choice.value, 1.5);

  const auto cvar = Risk("cvar(0.25)");
  const GpiChoice cvar_choice = gpi.Choose(library, State(0), w, *cvar);
  EXPECT_EQ(cvar_choice.action, 0);
  EXPECT_DOUBLE_EQ(cvar_choice.value, 1.0);

  std::vector<double> values(2);
  gpi.ActionValues(*owned[0], State(0), w, *cvar, values);
  EXPECT_DOUBLE_EQ(values[1], -4.0);
}

TEST(GpiEvaluator, MixesSfAndDsfPoliciesByTheirValues) {
  // An SF policy with ψ(s,·) = (2, 0) and a DSF policy with means (1, 3):
  // GPI takes action 1 from the DSF policy, value 3.
  std::vector<std::unique_ptr<Policy>> owned;
  owned.push_back(std::make_unique<TabularSfPolicy>(
      1, 2, 1, std::vector<double>{1.0}, std::vector<double>{2, 0}));
  owned.push_back(std::make_unique<TabularDsfPolicy>(
      1, 2, 1, 2, std::vector<double>{1.0}, std::vector<double>{0, 2, 3, 3}));
  const std::vector<const Policy*> library = {owned[0].get(), owned[1].get()};
  const auto neutral = Risk("neutral");
  GpiEvaluator gpi(2, 1);
  const std::vector<double> w = {1.0};
  const GpiChoice c = gpi.Choose(library, State(0), w, *neutral);
  EXPECT_EQ(c.action, 1);
  EXPECT_EQ(c.policy, 1);
  EXPECT_DOUBLE_EQ(c.value, 3.0);
}

}  // namespace
}  // namespace dsf
