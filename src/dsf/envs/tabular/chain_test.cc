#include "dsf/envs/tabular/chain.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "dsf/envs/tabular/oracles.h"

namespace dsf {
namespace {

std::unique_ptr<Environment> MakeTestChain(int states) {
  auto env = MakeChain({.states = states});
  DSF_CHECK_MSG(env.ok(), env.status().message());
  return std::move(env).value();
}

TEST(Chain, SpecFollowsTheHeader) {
  // chain.h: S = 3 by default, 2 actions, d = 2, one-hot obs, 10·S steps
  auto env = MakeTestChain(ChainConfig{}.states);
  const EnvSpec& spec = env->Spec();
  EXPECT_EQ(spec.name, "chain");
  EXPECT_EQ(spec.obs_dim, 3);
  EXPECT_EQ(spec.num_actions, 2);
  EXPECT_EQ(spec.feature_dim, 2);
  EXPECT_EQ(spec.num_states, 3);
  EXPECT_EQ(spec.max_steps, 30);
  EXPECT_DOUBLE_EQ(spec.gamma, 0.9);
  EXPECT_EQ(MakeTestChain(5)->Spec().max_steps, 50);
}

TEST(Chain, RightMovesAlongAndTheRightExitPaysZeroOne) {
  auto env = MakeTestChain(3);
  Rng rng(1);
  TimeStep ts;
  env->Reset(rng, &ts);
  EXPECT_EQ(ts.obs.state, 0);
  EXPECT_EQ(ts.obs.x, (std::vector<float>{1.0f, 0.0f, 0.0f}));
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 0.0}));
  // 0 → 1 → 2: no feature, no end
  for (int s = 1; s <= 2; ++s) {
    env->Step(kChainRight, &ts);
    EXPECT_EQ(ts.obs.state, s);
    EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 0.0}));
    EXPECT_FALSE(ts.terminated);
    EXPECT_FALSE(ts.truncated);
  }
  EXPECT_EQ(ts.obs.x, (std::vector<float>{0.0f, 0.0f, 1.0f}));
  // right from the right end: the right exit, shown at state 2
  env->Step(kChainRight, &ts);
  EXPECT_EQ(ts.obs.state, 2);
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 1.0}));
  EXPECT_TRUE(ts.terminated);
  EXPECT_FALSE(ts.truncated);
}

TEST(Chain, LeftFromTheStartIsTheLeftExitPayingOneZero) {
  auto env = MakeTestChain(3);
  Rng rng(1);
  TimeStep ts;
  env->Reset(rng, &ts);
  env->Step(kChainLeft, &ts);
  EXPECT_EQ(ts.obs.state, 0);
  EXPECT_EQ(ts.phi, (std::vector<double>{1.0, 0.0}));
  EXPECT_TRUE(ts.terminated);
  // a left move inside the chain goes back one state with no feature
  env->Reset(rng, &ts);
  env->Step(kChainRight, &ts);
  env->Step(kChainLeft, &ts);
  EXPECT_EQ(ts.obs.state, 0);
  EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 0.0}));
  EXPECT_FALSE(ts.terminated);
}

TEST(Chain, APolicyThatNeverExitsIsTruncatedAtTenStepsPerState) {
  // right, left, right, ... between states 0 and 1: 30 steps, then the limit
  auto env = MakeTestChain(3);
  Rng rng(1);
  TimeStep ts;
  env->Reset(rng, &ts);
  for (int t = 1; t <= 30; ++t) {
    env->Step(t % 2 == 1 ? kChainRight : kChainLeft, &ts);
    EXPECT_EQ(ts.obs.state, t % 2) << t;
    EXPECT_EQ(ts.phi, (std::vector<double>{0.0, 0.0})) << t;
    EXPECT_FALSE(ts.terminated) << t;
    EXPECT_EQ(ts.truncated, t == 30) << t;
  }
}

TEST(Chain, AlwaysRightHasTheHandComputedSuccessorFeatures) {
  // γ = 0.9, S = 3, π = always right. ψ(s, right) = (0, γ^(2−s)); ψ(0, left)
  // = (1, 0), the left exit; ψ(s, left) = γ·ψ(s−1, right) for s >= 1.
  const auto model = MakeChainModel({.states = 3});
  const std::vector<int> right(3, kChainRight);
  const std::vector<double> psi = PolicyPsi(
      *model, TabularPolicy::Deterministic(right, 2), kChainGamma);
  const std::vector<double> expected = {
      1.0, 0.0, /**/ 0.0, 0.81,   // state 0: left, right
      0.0, 0.729, /**/ 0.0, 0.9,  // state 1
      0.0, 0.81, /**/ 0.0, 1.0};  // state 2
  ASSERT_EQ(psi.size(), expected.size());
  for (size_t i = 0; i < psi.size(); ++i) {
    EXPECT_NEAR(psi[i], expected[i], 1e-12) << i;
  }
}

TEST(Chain, OptimalValuesAreTheBetterExitOfEachState) {
  // Q*(s, left) = w0 at s = 0, else γ·V*(s−1); Q*(s, right) = w1 at
  // s = S−1, else γ·V*(s+1); V*(s) = max(γ^s·w0, γ^(S−1−s)·w1) (chain.h).
  const auto model = MakeChainModel({.states = 3});
  struct Case {
    std::vector<double> w;
    std::vector<int> policy;
    std::vector<double> q;  // [S*A]: Q*(s, left), Q*(s, right)
  };
  const std::vector<Case> cases = {
      // w = (0.3, 0.7): V* = (0.567, 0.63, 0.7), right everywhere
      {{0.3, 0.7},
       {kChainRight, kChainRight, kChainRight},
       {0.3, 0.567, 0.5103, 0.63, 0.567, 0.7}},
      // w = (0.7, 0.3), the mirror image: V* = (0.7, 0.63, 0.567), left
      {{0.7, 0.3},
       {kChainLeft, kChainLeft, kChainLeft},
       {0.7, 0.567, 0.63, 0.5103, 0.567, 0.3}},
  };
  for (const Case& c : cases) {
    const OptimalSolution opt = SolveOptimal(*model, c.w, kChainGamma);
    EXPECT_EQ(opt.policy, c.policy) << c.w[0];
    ASSERT_EQ(opt.q.size(), c.q.size());
    for (size_t i = 0; i < c.q.size(); ++i) {
      EXPECT_NEAR(opt.q[i], c.q[i], 1e-12) << c.w[0] << " " << i;
    }
  }
}

TEST(Chain, FiveStatesStartLeftButTurnRightFromStateOne) {
  // S = 5, w = (0.4, 0.6): V*(s) = max(0.9^s·0.4, 0.9^(4−s)·0.6)
  //   s = 0: max(0.4, 0.39366) = 0.4 (left)
  //   s = 1: max(0.36, 0.4374) = 0.4374 (right)
  //   s = 2: max(0.324, 0.486) = 0.486; s = 3: 0.54; s = 4: 0.6 (right)
  const auto model = MakeChainModel({.states = 5});
  const std::vector<double> w = {0.4, 0.6};
  const OptimalSolution opt = SolveOptimal(*model, w, kChainGamma);
  EXPECT_EQ(opt.policy, (std::vector<int>{kChainLeft, kChainRight, kChainRight,
                                          kChainRight, kChainRight}));
  const std::vector<double> v = {0.4, 0.4374, 0.486, 0.54, 0.6};
  for (int s = 0; s < 5; ++s) {
    EXPECT_NEAR(std::max(opt.q[2 * s], opt.q[2 * s + 1]), v[s], 1e-12) << s;
  }
}

TEST(Chain, TheStartsConvexCoverageSetIsTheTwoExits) {
  // from state 0, "always left" has ψ = (1, 0) and "always right" (0, γ^2)
  // = (0, 0.81) with S = 3; each is optimal on its side of w0/w1 = 0.81
  const auto model = MakeChainModel({.states = 3});
  for (const std::vector<double>& w :
       {std::vector<double>{1.0, 0.0}, std::vector<double>{0.0, 1.0}}) {
    const OptimalSolution opt = SolveOptimal(*model, w, kChainGamma);
    const std::vector<double> start = InitialPsi(
        *model, TabularPolicy::Deterministic(opt.policy, 2), opt.psi);
    const std::vector<double> expected =
        w[0] == 1.0 ? std::vector<double>{1.0, 0.0}
                    : std::vector<double>{0.0, 0.81};
    EXPECT_NEAR(start[0], expected[0], 1e-12) << w[0];
    EXPECT_NEAR(start[1], expected[1], 1e-12) << w[0];
  }
}

TEST(Chain, StatesOutsideTheirRangeAreClearErrors) {
  for (int states : {1, 0, kChainMaxStates + 1}) {
    auto env = MakeChain({.states = states});
    ASSERT_FALSE(env.ok()) << states;
    EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(env.status().message().find("2 <= states <= 100000"),
              std::string::npos)
        << env.status().message();
  }
  EXPECT_TRUE(ChainConfig{.states = 2}.Validate().ok());
}

}  // namespace
}  // namespace dsf
