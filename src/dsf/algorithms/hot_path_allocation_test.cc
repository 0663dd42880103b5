// Checks that the per-step hot path of Algorithm 1 (GPI action selection,
// the environment step and the learners' Observe) allocates nothing once
// warmed up, by counting calls to the global operator new.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/learners.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/allocation_counter_test_util.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

// Runs `steps` ε-greedy GPI steps with learning and returns the number of
// allocations made after the first `warmup` steps. The library and
// learner.Current() are evaluated together, or with `acting_apart` the
// library with learner.ActingPolicy(rng) as Choose's extra (TrainTask's
// form).
long AllocationsOfHotPath(Environment& env, Learner& learner,
                          const std::vector<const Policy*>& library,
                          const RiskOperator& risk, int warmup, int steps,
                          bool acting_apart = false,
                          int64_t* native_restacks = nullptr) {
  const EnvSpec& spec = env.Spec();
  const std::vector<double> w(spec.feature_dim, 1.0 / spec.feature_dim);
  learner.BeginTask(w);
  std::vector<const Policy*> policies = library;
  policies.push_back(&learner.Current());
  GpiEvaluator gpi(spec.num_actions, spec.feature_dim);
  Rng rng(1);
  TimeStep current, next;
  env.Reset(rng, &current);
  long before = 0;
  const auto greedy = [&]() {
    if (!acting_apart) return gpi.Choose(policies, current.obs, w, risk).action;
    const Policy& acting = learner.ActingPolicy(rng);
    return gpi.Choose(library, acting, current.obs, w, risk).action;
  };
  for (int step = 0; step < warmup + steps; ++step) {
    if (step == warmup) before = testing::heap_allocations.load();
    const int action =
        rng.Bernoulli(0.3) ? rng.UniformInt(spec.num_actions) : greedy();
    env.Step(action, &next);
    learner.Observe({current.obs, action, next.phi, next.obs, next.terminated},
                    rng);
    if (next.terminated || next.truncated) {
      env.Reset(rng, &current);
    } else {
      std::swap(current, next);
    }
  }
  const long allocations = testing::heap_allocations.load() - before;
  if (native_restacks != nullptr) *native_restacks = gpi.native_restacks();
  return allocations;
}

TEST(HotPath, TabularSfStepAllocatesNothing) {
  auto env = MakeFourRoom();
  const auto risk = std::move(MakeRiskOperator("neutral").value());
  LearnerConfig config;
  config.kind = "tabular_sf";
  auto learner =
      std::move(MakeLearner(config, env->Spec(), env->Model(), *risk).value());
  EXPECT_EQ(AllocationsOfHotPath(*env, *learner, {}, *risk, 1000, 20000), 0);
}

TEST(HotPath, TabularDsfStepWithDgpiAllocatesNothing) {
  RandomMdpConfig mdp;
  mdp.states = 20;
  auto env = MakeRandomMdp(mdp).value();
  for (const char* spec : {"neutral", "cvar(0.25)", "wang(0.75)",
                           "mean_variance(0.1)", "var(0.25)"}) {
    const auto risk = std::move(MakeRiskOperator(spec).value());
    LearnerConfig config;
    config.kind = "tabular_dsf";
    config.tabular_dsf.loss = "both";
    config.tabular_dsf.kappa = 1.0;
    auto learner = std::move(
        MakeLearner(config, env->Spec(), env->Model(), *risk).value());
    // A previously learned member in the library.
    learner->BeginTask(std::vector<double>{0.5, 0.5});
    std::unique_ptr<Policy> member = learner->FinishTask();
    EXPECT_EQ(
        AllocationsOfHotPath(*env, *learner, {member.get()}, *risk, 1000, 5000),
        0)
        << spec;
  }
}

// SFDQN on the native engine, FourRoom: GPI acting over a library of
// three finished native policies (one stacked forward, gpi.cc) and the
// policy being learned (its own forward), with its updates and their
// cached GPI targets over the library.
TEST(HotPath, NativeSfdqnStepWithStackedGpiAllocatesNothing) {
  auto env = MakeFourRoom();
  const auto risk = std::move(MakeRiskOperator("neutral").value());
  LearnerConfig config;
  config.kind = "sfdqn";
  config.sfdqn.engine = "native";
  config.sfdqn.network.hidden = 32;
  config.sfdqn.train.batch_size = 16;
  config.sfdqn.train.learning_starts = 32;
  config.sfdqn.train.replay.capacity = 2000;  // the ring wraps
  config.sfdqn.train.target_action = "gpi";
  auto learner =
      std::move(MakeLearner(config, env->Spec(), env->Model(), *risk).value());
  std::vector<std::unique_ptr<Policy>> members;
  Rng rng(2);
  for (int i = 0; i < 3; ++i) {
    std::vector<double> w(env->Spec().feature_dim, 0.0);
    w[i] = 1.0;
    learner->BeginTask(w);
    TimeStep current, next;
    env->Reset(rng, &current);
    for (int step = 0; step < 100; ++step) {
      const int action = rng.UniformInt(env->Spec().num_actions);
      env->Step(action, &next);
      learner->Observe(
          {current.obs, action, next.phi, next.obs, next.terminated}, rng);
      if (next.terminated || next.truncated) {
        env->Reset(rng, &current);
      } else {
        std::swap(current, next);
      }
    }
    members.push_back(learner->FinishTask());
  }
  const std::vector<const Policy*> library = {
      members[0].get(), members[1].get(), members[2].get()};
  EXPECT_EQ(AllocationsOfHotPath(*env, *learner, library, *risk, 500, 3000), 0);
}

// DSFDQN on the native engine, FourRoom, fixed fractions under CVaR(0.25)
// and sampled (IQN) under the neutral operator: DGPI acting over a library
// of three finished native DSF policies (one stack, gpi.cc with
// nn/native/dsf_stack.h) and the policy being learned (its own forward),
// or the IQN acting view at fresh fractions as Choose's extra, with the
// updates and their gpi target over the library (stacked too); the
// library is stacked once.
TEST(HotPath, NativeDsfdqnStepWithStackedDgpiAllocatesNothing) {
  struct Case {
    const char* fractions;
    const char* risk;
    bool acting_apart;
  };
  for (const Case c :
       {Case{"fixed", "cvar(0.25)", false}, Case{"sampled", "neutral", false},
        Case{"sampled", "cvar(0.25)", true}}) {
    auto env = MakeFourRoom();
    const auto risk = std::move(MakeRiskOperator(c.risk).value());
    LearnerConfig config;
    config.kind = "dsfdqn";
    config.dsfdqn.engine = "native";
    config.dsfdqn.fractions = c.fractions;
    config.dsfdqn.network.hidden = 16;
    config.dsfdqn.num_quantiles = config.dsfdqn.target_quantiles =
        config.dsfdqn.eval_quantiles = 8;
    config.dsfdqn.train.batch_size = 16;
    config.dsfdqn.train.learning_starts = 32;
    config.dsfdqn.train.replay.capacity = 2000;  // the ring wraps
    config.dsfdqn.train.target_action = "gpi";
    auto learner = std::move(
        MakeLearner(config, env->Spec(), env->Model(), *risk).value());
    std::vector<std::unique_ptr<Policy>> members;
    Rng rng(2);
    for (int i = 0; i < 3; ++i) {
      std::vector<double> w(env->Spec().feature_dim, 0.0);
      w[i] = 1.0;
      learner->BeginTask(w);
      TimeStep current, next;
      env->Reset(rng, &current);
      for (int step = 0; step < 50; ++step) {
        const int action = rng.UniformInt(env->Spec().num_actions);
        env->Step(action, &next);
        learner->Observe(
            {current.obs, action, next.phi, next.obs, next.terminated}, rng);
        if (next.terminated || next.truncated) {
          env->Reset(rng, &current);
        } else {
          std::swap(current, next);
        }
      }
      members.push_back(learner->FinishTask());
    }
    const std::vector<const Policy*> library = {
        members[0].get(), members[1].get(), members[2].get()};
    int64_t restacks = 0;
    EXPECT_EQ(AllocationsOfHotPath(*env, *learner, library, *risk, 300, 1000,
                                   c.acting_apart, &restacks),
              0)
        << c.fractions << ", " << c.risk;
    EXPECT_EQ(restacks, 1) << c.fractions << ", " << c.risk;
  }
}

// IQN acting: every greedy step draws K fresh fractions for the policy
// being learned and evaluates it beside a batched library of two DSF
// network members. Forwards allocate (libtorch), but nothing stays alive
// per step: the blocks still allocated after 2000 more steps are those
// after the first 1000 (no cache entry or buffer per draw), and the
// library's stack was copied once (2 slots).
TEST(HotPath, IqnActingKeepsNoMemoryPerStep) {
  RandomMdpConfig mdp;
  mdp.states = 10;
  auto env = MakeRandomMdp(mdp).value();
  const EnvSpec& spec = env->Spec();
  const auto risk = std::move(MakeRiskOperator("cvar(0.25)").value());
  DsfdqnConfig config;
  config.engine = "torch";  // libtorch's forwards and its batched library
  config.network.hidden = 16;
  config.network.num_cosines = 8;
  config.eval_quantiles = 8;
  config.train.replay.capacity = 64;
  config.train.learning_starts = 1 << 30;  // acting only
  DsfdqnLearner learner(config, spec, *risk);
  const std::vector<double> w(spec.feature_dim, 1.0 / spec.feature_dim);
  std::vector<std::unique_ptr<Policy>> members;
  for (int i = 0; i < 2; ++i) {
    learner.BeginTask(w);
    members.push_back(learner.FinishTask());
  }
  const std::vector<const Policy*> library = {members[0].get(),
                                              members[1].get()};
  learner.BeginTask(w);
  GpiEvaluator gpi(spec.num_actions, spec.feature_dim);
  Rng rng(1);
  TimeStep current, next;
  env->Reset(rng, &current);
  const auto steps = [&](int n) {
    for (int step = 0; step < n; ++step) {
      const Policy& acting = learner.ActingPolicy(rng);
      const int action =
          gpi.Choose(library, acting, current.obs, w, *risk).action;
      env->Step(action, &next);
      learner.Observe(
          {current.obs, action, next.phi, next.obs, next.terminated}, rng);
      if (next.terminated || next.truncated) {
        env->Reset(rng, &current);
      } else {
        std::swap(current, next);
      }
    }
    return testing::heap_allocations.load() - testing::heap_frees.load();
  };
  const long live_after_warmup = steps(1000);
  const long live_after_more = steps(2000);
  EXPECT_EQ(live_after_more, live_after_warmup);
  EXPECT_EQ(gpi.batched_refreshes(), 2);
}

}  // namespace
}  // namespace dsf
