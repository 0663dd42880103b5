// Acting during training (docs/design.md §5.2, §7): the IQN learner's policy
// acts at K fresh sorted τ ~ U(0,1) per greedy action, library members at
// their midpoints; every other learner acts exactly as before.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/learners.h"
#include "dsf/agents/test_util.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/train_task.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

using testing::Risk;

class TrainTaskActingTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

// Passes every call to `inner` and records the actions taken.
class RecordingEnv final : public Environment {
 public:
  explicit RecordingEnv(std::unique_ptr<Environment> inner)
      : inner_(std::move(inner)) {}
  const EnvSpec& Spec() const override { return inner_->Spec(); }
  void Reset(Rng& rng, TimeStep* out) override { inner_->Reset(rng, out); }
  void Step(int action, TimeStep* out) override {
    actions.push_back(action);
    inner_->Step(action, out);
  }
  const TabularModel* Model() const override { return inner_->Model(); }
  std::vector<int> actions;

 private:
  std::unique_ptr<Environment> inner_;
};

// One state, A = 2, D = 1, obs x = (0), φ = 0, truncated every 50 steps.
class OneStateEnv final : public Environment {
 public:
  OneStateEnv() {
    spec_.name = "one_state";
    spec_.obs_dim = 1;
    spec_.num_actions = 2;
    spec_.feature_dim = 1;
    spec_.num_states = 1;
    spec_.max_steps = 50;
    spec_.gamma = 0.9;
  }
  const EnvSpec& Spec() const override { return spec_; }
  void Reset(Rng&, TimeStep* out) override {
    steps_ = 0;
    Write(out);
  }
  void Step(int, TimeStep* out) override {
    ++steps_;
    Write(out);
    out->truncated = steps_ >= spec_.max_steps;
  }

 private:
  void Write(TimeStep* out) const {
    out->obs.x.assign(1, 0.0f);
    out->obs.state = 0;
    out->phi.assign(1, 0.0);
    out->terminated = false;
    out->truncated = false;
  }
  EnvSpec spec_;
  int steps_ = 0;
};

// A hand-made DsfNetwork with obs 1, A 2, D 1, H 2, one cosine: the torso
// gives e = (1, 1), the τ-embedding c = (ReLU(cos πτ), ReLU(−cos πτ)), the
// hidden layer is the identity, so
//   action 0: D_τ = a0
//   action 1: D_τ = a1 − neg·ReLU(cos πτ) + pos·ReLU(−cos πτ).
void SetTwoActionNet(DsfNetwork& net, float a0, float a1, float neg,
                     float pos) {
  torch::NoGradGuard no_grad;
  auto params = net->named_parameters();
  params["torso.weight"].fill_(0.0f);
  params["torso.bias"].fill_(1.0f);
  params["tau_embedding.weight"].copy_(torch::tensor({{1.0f}, {-1.0f}}));
  params["tau_embedding.bias"].fill_(0.0f);
  params["hidden.weight"].copy_(torch::eye(2));
  params["hidden.bias"].fill_(0.0f);
  params["head.weight"].copy_(torch::tensor({{0.0f, 0.0f}, {-neg, pos}}));
  params["head.bias"].copy_(torch::tensor({a0, a1}));
}

DsfdqnConfig HandNetConfig(const std::string& fractions, int k) {
  DsfdqnConfig config;
  config.engine = "torch";  // its module's parameters are set by hand
  config.network.hidden = 2;
  config.network.num_cosines = 1;
  config.train.batch_size = 1;
  config.train.replay.capacity = 16;
  config.train.learning_starts = 1 << 30;  // the hand-set net never changes
  config.fractions = fractions;
  config.num_quantiles = 2;
  config.target_quantiles = 2;
  config.eval_quantiles = k;
  return config;
}

// A DSFDQN learner whose every new online network is set by hand right
// after BeginTask (which makes fresh networks) to the "risky" net a0 = 1,
// a1 = 0, neg 4, pos 10; with learning_starts out of reach it never changes.
class HandNetLearner final : public Learner {
 public:
  explicit HandNetLearner(DsfdqnLearner& inner) : inner_(inner) {}
  void BeginTask(std::span<const double> w) override {
    inner_.BeginTask(w);
    SetTwoActionNet(inner_.online(), 1.0f, 0.0f, 4.0f, 10.0f);
  }
  const Policy& Current() const override { return inner_.Current(); }
  const Policy& ActingPolicy(Rng& rng) override {
    return inner_.ActingPolicy(rng);
  }
  void Observe(const Transition& t, Rng& rng) override {
    inner_.Observe(t, rng);
  }
  std::unique_ptr<Policy> FinishTask() override { return inner_.FinishTask(); }

 private:
  DsfdqnLearner& inner_;
};

// The share of action 1 over `steps` greedy (ε = 0) training steps of the
// hand-net learner, for task w = (1). Action 1 at τ is −4 cos πτ for
// τ < 1/2 and 10 |cos πτ| above, so it beats action 0 (= 1) exactly when
// τ > τ* = 1/2 + asin(0.1)/π ≈ 0.53188; at the midpoint τ̂ = 1/2 it is 0.
// `member`, if given, is the library's one policy.
double ShareOfActionOne(const std::string& fractions, int k,
                        const std::string& risk_spec,
                        std::unique_ptr<Policy> member = nullptr,
                        int64_t steps = 4000) {
  const auto risk = Risk(risk_spec);
  RecordingEnv env(std::make_unique<OneStateEnv>());
  DsfdqnLearner learner(HandNetConfig(fractions, k), env.Spec(), *risk);
  HandNetLearner hand(learner);
  Library library;
  if (member != nullptr) library.Add(std::move(member));
  TrainTaskConfig config;
  config.steps = steps;
  config.epsilon = 0.0;
  Rng rng(7);
  TrainTask(env, hand, library, std::vector<double>{1.0}, *risk, config, rng);
  EXPECT_EQ(env.actions.size(), static_cast<size_t>(steps));
  int ones = 0;
  for (int a : env.actions) ones += a;
  return static_cast<double>(ones) / steps;
}

// τ* = 1/2 + asin(0.1)/π: action 1 wins at a single draw τ > τ*.
const double kTauStar = 0.5 + std::asin(0.1) / M_PI;  // ≈ 0.531884

// Neutral, K = 1: one draw per action, so P(action 1) = 1 − τ* ≈ 0.46812;
// at the midpoint it is never taken. 4000 steps: std 0.0079, bound 0.03.
TEST_F(TrainTaskActingTest, SampledOneQuantileActsAtADrawNotTheMidpoint) {
  const double share = ShareOfActionOne("sampled", 1, "neutral");
  std::printf("K = 1 neutral: share of action 1 %.4f, expected %.4f\n", share,
              1.0 - kTauStar);
  EXPECT_NEAR(share, 1.0 - kTauStar, 0.03);
  EXPECT_EQ(ShareOfActionOne("fixed", 1, "neutral"), 0.0);
}

// CVaR(0.5), K = 2: bin weights (1, 0) on the sorted draws, so the value is
// the lower draw's and action 1 needs both above τ*: P = (1 − τ*)² ≈
// 0.21913 (std 0.0065 over 4000 steps, bound 0.03). At the midpoints
// 1/4, 3/4 the lower value is −4 cos(π/4) ≈ −2.83 < 1: never.
TEST_F(TrainTaskActingTest, SampledCvarActsAtTheLowerOfTwoSortedDraws) {
  const double share = ShareOfActionOne("sampled", 2, "cvar(0.5)");
  const double want = (1.0 - kTauStar) * (1.0 - kTauStar);
  std::printf("K = 2 cvar(0.5): share of action 1 %.4f, expected %.4f\n", share,
              want);
  EXPECT_NEAR(share, want, 0.03);
  EXPECT_EQ(ShareOfActionOne("fixed", 2, "cvar(0.5)"), 0.0);
}

// A library member whose action 1 is 2 − 100 ReLU(cos πτ) + 100 ReLU(−cos
// πτ), action 0 is 0: at its midpoint (K = 1, τ̂ = 1/2) action 1 is worth 2
// > 1, the learner's best action-0 value, so DGPI takes action 1 on every
// step. Were it resampled, action 1 would be worth < 1 whenever its draw is
// below 1/2 − asin(0.01)/π ≈ 0.497 and the learner's is below τ*: about
// 26% of the steps.
TEST_F(TrainTaskActingTest, LibraryMembersStayAtTheirMidpoints) {
  DsfNetwork net(1, 2, 1, DsfNetworkConfig{.hidden = 2, .num_cosines = 1});
  SetTwoActionNet(net, 0.0f, 2.0f, 100.0f, 100.0f);
  auto member = std::make_unique<DsfNetPolicy>(net, std::vector<double>{1.0},
                                               /*eval_quantiles=*/1);
  EXPECT_EQ(ShareOfActionOne("sampled", 1, "neutral", std::move(member), 2000),
            1.0);
}

// ---------------------------------------------------------------------------
// The combined (D)GPI call: library batched at midpoints, extra apart.

constexpr int kObs = 6;
constexpr int kA = 5;
constexpr int kD = 3;
constexpr int kK = 8;

// Random networks whose τ-embedding weights are scaled up 4x, so that the
// quantiles spread along τ and a draw moves the risk value visibly.
std::vector<std::unique_ptr<DsfNetPolicy>> RandomDsfPolicies(int p) {
  std::vector<std::unique_ptr<DsfNetPolicy>> out;
  for (int i = 0; i < p; ++i) {
    SeedTorchForTask(5, i);
    DsfNetwork net(kObs, kA, kD,
                   DsfNetworkConfig{.hidden = 16, .num_cosines = 8});
    {
      torch::NoGradGuard no_grad;
      net->named_parameters()["tau_embedding.weight"].mul_(4.0f);
    }
    out.push_back(std::make_unique<DsfNetPolicy>(
        net, std::vector<double>(kD, 1.0 / kD), kK));
  }
  return out;
}

// Brute force: each policy's quantiles at its own fractions, φ[D(s, a)ᵀw]
// by the free RiskValue, GpiArgmax over all.
GpiChoice BruteForce(const std::vector<const Policy*>& policies,
                     const Observation& s, std::span<const double> w,
                     const RiskOperator& risk) {
  std::vector<double> values;
  for (const Policy* p : policies) {
    const Fractions& f = p->EvalFractions();
    const size_t block = static_cast<size_t>(f.size()) * kD;
    std::vector<double> q(kA * block);
    p->Quantiles(s, q);
    for (int a = 0; a < kA; ++a) {
      values.push_back(
          RiskValue(risk, std::span<const double>(q).subspan(a * block, block),
                    w, f.tau, f.tau_hat));
    }
  }
  return GpiArgmax(values, static_cast<int>(policies.size()), kA);
}

// Over 5 operators × 30 (observation, fresh draw) pairs: the choice of
// Choose(library, extra) is the brute-force one over every policy at its
// own fractions (library at midpoints, extra at its draw), its value within
// 1e-5 (float forwards batched vs one by one), and the library's stacked
// parameters are copied once (3 slots), not per draw.
TEST_F(TrainTaskActingTest, LibraryPlusExtraEqualsBruteForceAtOwnFractions) {
  const auto members = RandomDsfPolicies(3);
  std::vector<const Policy*> library;
  for (const auto& m : members) library.push_back(m.get());
  // a copy of member 2 (same seed), the best one here, at fresh fractions:
  // it wins where its draw values an action above the midpoints
  const auto copies = RandomDsfPolicies(3);
  DsfNetPolicy& extra = *copies[2];
  const std::vector<double> w = {0.2, 0.5, 0.3};
  Rng rng(13);
  int total_extra_wins = 0;
  for (const char* spec : {"neutral", "cvar(0.25)", "wang(0.75)", "var(0.25)",
                           "mean_variance(0.1)"}) {
    const auto risk = Risk(spec);
    GpiEvaluator gpi(kA, kD);
    int extra_wins = 0;
    for (int t = 0; t < 30; ++t) {
      Observation s;
      for (int i = 0; i < kObs; ++i) {
        s.x.push_back(static_cast<float>(rng.Normal()));
      }
      extra.ResampleFractions(rng);
      const GpiChoice got = gpi.Choose(library, extra, s, w, *risk);
      std::vector<const Policy*> all = library;
      all.push_back(&extra);
      const GpiChoice want = BruteForce(all, s, w, *risk);
      EXPECT_EQ(got.action, want.action) << spec << " step " << t;
      EXPECT_EQ(got.policy, want.policy) << spec << " step " << t;
      EXPECT_NEAR(got.value, want.value, 1e-5) << spec << " step " << t;
      extra_wins += want.policy == 3 ? 1 : 0;
      // the plain call over library + extra refuses the batched stack for
      // the resampled extra and gives the same choice one by one
      GpiEvaluator plain(kA, kD);
      const GpiChoice one_by_one = plain.Choose(all, s, w, *risk);
      EXPECT_EQ(one_by_one.action, want.action) << spec;
      EXPECT_NEAR(one_by_one.value, want.value, 1e-5) << spec;
      EXPECT_EQ(plain.batched_refreshes(), 0) << spec;
    }
    EXPECT_EQ(gpi.batched_refreshes(), 3) << spec;
    std::printf("%s: extra policy chosen at %d of 30 states\n", spec,
                extra_wins);
    total_extra_wins += extra_wins;
  }
  // the extra's row decided some choices, so its values were compared
  EXPECT_GT(total_extra_wins, 0);
}

// ---------------------------------------------------------------------------
// Determinism and the other learners.

// Training runs on a random MDP with a one-member library: the library
// member from a first task, then a second task whose actions are recorded.
struct TrainedRun {
  std::vector<int> actions;
  std::vector<torch::Tensor> params;
};

LearnerConfig DeepConfig(const std::string& kind,
                         const std::string& fractions) {
  LearnerConfig config;
  config.kind = kind;
  for (DeepTrainConfig* train : {&config.dsfdqn.train, &config.sfdqn.train}) {
    train->batch_size = 16;
    train->learning_starts = 32;
    train->target_every = 20;
    train->replay.capacity = 1000;
    train->seed = 3;
  }
  config.sfdqn.network.hidden = 16;
  config.dsfdqn.network.hidden = 16;
  config.dsfdqn.network.num_cosines = 8;
  config.dsfdqn.fractions = fractions;
  config.dsfdqn.num_quantiles = 8;
  config.dsfdqn.target_quantiles = 8;
  config.dsfdqn.eval_quantiles = 8;
  config.dsfdqn.proposal.num_fractions = 8;
  config.dsfdqn.proposal.hidden = 8;
  return config;
}

std::unique_ptr<Environment> SmallMdp() {
  RandomMdpConfig mdp;
  mdp.states = 6;
  mdp.actions = 3;
  mdp.features = 2;
  mdp.terminal = 0.1;
  return MakeRandomMdp(mdp).value();
}

// The training loop as it was before acting policies (ε-greedy on GPI over
// the library plus Current()), the oracle for "acts exactly as before".
std::vector<int> LoopBeforeActingPolicies(Environment& env, Learner& learner,
                                          const Library& library,
                                          std::span<const double> w,
                                          const RiskOperator& risk,
                                          const TrainTaskConfig& config,
                                          Rng& rng) {
  const EnvSpec& spec = env.Spec();
  learner.BeginTask(w);
  std::vector<const Policy*> policies = library.Members();
  policies.push_back(&learner.Current());
  GpiEvaluator gpi(spec.num_actions, spec.feature_dim);
  std::vector<int> actions;
  TimeStep current, next;
  env.Reset(rng, &current);
  for (int64_t step = 0; step < config.steps; ++step) {
    int action;
    if (config.epsilon > 0.0 && rng.Bernoulli(config.epsilon)) {
      action = rng.UniformInt(spec.num_actions);
    } else {
      policies.back() = &learner.Current();
      action = gpi.Choose(policies, current.obs, w, risk).action;
    }
    actions.push_back(action);
    env.Step(action, &next);
    learner.Observe(
        Transition{current.obs, action, next.phi, next.obs, next.terminated},
        rng);
    if (next.terminated || next.truncated) {
      env.Reset(rng, &current);
    } else {
      std::swap(current, next);
    }
  }
  return actions;
}

std::vector<torch::Tensor> OnlineParams(Learner& learner) {
  std::vector<torch::Tensor> out;
  auto* d = dynamic_cast<DsfdqnLearner*>(&learner);
  if (d == nullptr) return out;
  if (d->native()) {
    // the native engine's online parameters, one flat tensor
    const std::span<const float> p = d->native_engine().online();
    out.push_back(torch::from_blob(const_cast<float*>(p.data()),
                                   {static_cast<int64_t>(p.size())},
                                   torch::kFloat32)
                      .clone());
    return out;
  }
  for (const auto& p : d->online()->parameters()) out.push_back(p.clone());
  return out;
}

// A first task (library member), then `steps` of a second one with
// TrainTask, or with the loop before acting policies when `before`.
TrainedRun TrainTwoTasks(const LearnerConfig& config, const RiskOperator& risk,
                         uint64_t seed, bool before, int64_t steps = 150) {
  RecordingEnv env(SmallMdp());
  auto learner =
      std::move(MakeLearner(config, env.Spec(), env.Model(), risk).value());
  TrainTaskConfig train;
  train.steps = 100;
  train.epsilon = 0.2;
  Library library;
  Rng rng(seed);
  TrainTask(env, *learner, library, std::vector<double>{0.7, 0.3}, risk, train,
            rng);
  library.Add(learner->FinishTask());
  env.actions.clear();
  train.steps = steps;
  const std::vector<double> w = {0.2, 0.8};
  TrainedRun run;
  if (before) {
    run.actions =
        LoopBeforeActingPolicies(env, *learner, library, w, risk, train, rng);
    EXPECT_EQ(run.actions, env.actions);
  } else {
    TrainTask(env, *learner, library, w, risk, train, rng);
    run.actions = env.actions;
  }
  run.params = OnlineParams(*learner);
  return run;
}

void ExpectSameParams(const TrainedRun& a, const TrainedRun& b) {
  ASSERT_EQ(a.params.size(), b.params.size());
  for (size_t i = 0; i < a.params.size(); ++i) {
    EXPECT_TRUE(torch::equal(a.params[i], b.params[i])) << "tensor " << i;
  }
}

// Same seed, same actions and bit-identical networks, with IQN acting; a
// different training seed gives different actions (150 steps).
TEST_F(TrainTaskActingTest, SampledActingIsDeterministicGivenTheSeed) {
  const auto risk = Risk("cvar(0.25)");
  const LearnerConfig config = DeepConfig("dsfdqn", "sampled");
  const TrainedRun a = TrainTwoTasks(config, *risk, 21, false);
  const TrainedRun b = TrainTwoTasks(config, *risk, 21, false);
  EXPECT_EQ(a.actions, b.actions);
  ExpectSameParams(a, b);
  EXPECT_FALSE(a.params.empty());
  const TrainedRun c = TrainTwoTasks(config, *risk, 22, false);
  EXPECT_NE(a.actions, c.actions);
}

// With IQN the acting draws change the training stream, so the run is not
// the one of the midpoint loop (a check that the fresh draws are used).
TEST_F(TrainTaskActingTest, SampledActingDiffersFromTheMidpointLoop) {
  const auto risk = Risk("cvar(0.25)");
  const LearnerConfig config = DeepConfig("dsfdqn", "sampled");
  EXPECT_NE(TrainTwoTasks(config, *risk, 21, false).actions,
            TrainTwoTasks(config, *risk, 21, true).actions);
}

// Fixed and proposed fractions, SFDQN and the tabular learners: the actions
// and networks of TrainTask are those of the loop before acting policies.
TEST_F(TrainTaskActingTest, OtherLearnersActExactlyAsBefore) {
  const auto risk = Risk("cvar(0.25)");
  const std::vector<std::pair<std::string, std::string>> kinds = {
      {"dsfdqn", "fixed"},
      {"dsfdqn", "proposed"},
      {"sfdqn", "fixed"},
      {"tabular_sf", "fixed"},
      {"tabular_dsf", "fixed"}};
  for (const auto& [kind, fractions] : kinds) {
    const LearnerConfig config = DeepConfig(kind, fractions);
    const TrainedRun now = TrainTwoTasks(config, *risk, 21, false);
    const TrainedRun before = TrainTwoTasks(config, *risk, 21, true);
    EXPECT_EQ(now.actions, before.actions) << kind << " " << fractions;
    ExpectSameParams(now, before);
  }
}

}  // namespace
}  // namespace dsf
