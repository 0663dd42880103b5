#include "dsf/algorithms/train_task.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/agents/test_util.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/random_mdp.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

const RiskOperator& Neutral() {
  static const auto op = std::move(MakeRiskOperator("neutral").value());
  return *op;
}

// A 3-state chain that never terminates: action 0 moves right (wrapping),
// φ = (state index). Truncated after 4 steps.
class ChainEnv final : public Environment {
 public:
  ChainEnv() {
    spec_.name = "chain";
    spec_.obs_dim = 1;
    spec_.num_actions = 2;
    spec_.feature_dim = 1;
    spec_.num_states = 3;
    spec_.max_steps = 4;
    spec_.gamma = 0.5;
  }
  const EnvSpec& Spec() const override { return spec_; }
  void Reset(Rng& rng, TimeStep* out) override {
    state_ = 0;
    steps_ = 0;
    ++resets;
    Write(out);
  }
  void Step(int action, TimeStep* out) override {
    if (action == 0) state_ = (state_ + 1) % 3;
    ++steps_;
    Write(out);
    out->phi.assign(1, static_cast<double>(state_));
    out->truncated = steps_ >= spec_.max_steps;
  }
  int resets = 0;

 private:
  void Write(TimeStep* out) const {
    out->obs.x.assign(1, static_cast<float>(state_));
    out->obs.state = state_;
    out->phi.assign(1, 0.0);
    out->terminated = false;
    out->truncated = false;
  }
  EnvSpec spec_;
  int state_ = 0;
  int steps_ = 0;
};

// Records transitions; its policy prefers action 0 everywhere.
class RecordingLearner final : public Learner {
 public:
  struct Seen {
    int state, action, next_state;
    double phi;
    bool terminated;
    int gpi_policy;
  };
  void BeginTask(std::span<const double> w) override {
    ++begun;
    policy_ = std::make_unique<TabularSfPolicy>(
        3, 2, 1, std::vector<double>(w.begin(), w.end()),
        std::vector<double>{1, 0, 1, 0, 1, 0});
  }
  const Policy& Current() const override { return *policy_; }
  void Observe(const Transition& t, Rng& rng) override {
    seen.push_back({t.obs.state, t.action, t.next_obs.state, t.phi[0],
                    t.terminated, t.gpi_policy});
  }
  std::unique_ptr<Policy> FinishTask() override { return std::move(policy_); }
  void UseLibrary(std::span<Policy* const> library) override {
    EXPECT_EQ(begun, 0) << "UseLibrary after BeginTask";
    library_seen.assign(library.begin(), library.end());
  }
  int begun = 0;
  std::vector<Seen> seen;
  std::vector<const Policy*> library_seen;

 private:
  std::unique_ptr<TabularSfPolicy> policy_;
};

TEST(TrainTask, PassesTruncatedStepsAsNonTerminalAndResets) {
  ChainEnv env;
  RecordingLearner learner;
  Library library;
  TrainTaskConfig config;
  config.steps = 10;
  config.epsilon = 0.0;
  config.log_every = 5;
  std::vector<TrainProgress> reports;
  Rng rng(3);
  const std::vector<double> w = {1.0};
  const TrainTaskResult result =
      TrainTask(env, learner, library, w, Neutral(), config, rng,
                [&](const TrainProgress& p) { reports.push_back(p); });

  EXPECT_EQ(learner.begun, 1);
  ASSERT_EQ(learner.seen.size(), 10u);
  // Greedy action 0 walks 0→1→2→0→1, truncated at the 4th step; then reset.
  const std::vector<int> states = {0, 1, 2, 0, 0, 1, 2, 0, 0, 1};
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(learner.seen[k].state, states[k]) << k;
    EXPECT_EQ(learner.seen[k].action, 0);
    EXPECT_EQ(learner.seen[k].next_state, (states[k] + 1) % 3);
    EXPECT_FALSE(learner.seen[k].terminated);
  }
  // 2 episodes of 4 steps, each with return φ = 1, 2, 0, 1 discounted by
  // 0.5^t: 1 + 1 + 0 + 0.125 = 2.125.
  EXPECT_EQ(result.steps, 10);
  EXPECT_EQ(result.episodes, 2);
  EXPECT_DOUBLE_EQ(result.mean_episode_return, 2.125);
  EXPECT_EQ(env.resets, 3);
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[0].step, 5);
  EXPECT_EQ(reports[0].episodes, 1);
  EXPECT_DOUBLE_EQ(reports[0].last_episode_return, 2.125);
  EXPECT_EQ(reports[1].step, 10);
  EXPECT_EQ(reports[1].total_steps, 10);
}

TEST(TrainTask, ExploresUniformlyWithEpsilonOne) {
  ChainEnv env;
  RecordingLearner learner;
  Library library;
  TrainTaskConfig config;
  config.steps = 4000;
  config.epsilon = 1.0;
  Rng rng(3);
  const std::vector<double> w = {1.0};
  TrainTask(env, learner, library, w, Neutral(), config, rng);
  int ones = 0;
  for (const auto& s : learner.seen) ones += s.action;
  // Binomial(4000, 1/2): mean 2000, sd 32.
  EXPECT_NEAR(ones, 2000, 160);
}

TEST(TrainTaskConfig, EpsilonDecaysLinearlyThenStaysAtItsFinalValue) {
  TrainTaskConfig config;
  EXPECT_EQ(config.EpsilonAt(0), 0.1);  // constant by default
  EXPECT_EQ(config.EpsilonAt(1000000), 0.1);
  config.epsilon = 1.0;
  config.epsilon_final = 0.05;
  config.epsilon_decay_steps = 100;
  EXPECT_TRUE(config.Validate().ok());
  EXPECT_DOUBLE_EQ(config.EpsilonAt(0), 1.0);
  EXPECT_DOUBLE_EQ(config.EpsilonAt(50), 0.05 + 0.95 * 0.5);  // 0.525
  EXPECT_DOUBLE_EQ(config.EpsilonAt(99), 0.05 + 0.95 * 0.01);
  EXPECT_DOUBLE_EQ(config.EpsilonAt(100), 0.05);
  EXPECT_DOUBLE_EQ(config.EpsilonAt(5000), 0.05);
}

TEST(TrainTaskConfig, DecayKeysComeTogether) {
  TrainTaskConfig config;
  config.epsilon_final = 0.05;
  Status s = config.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("epsilon_decay_steps"), std::string::npos)
      << s.message();
  config.epsilon_final = -1;
  config.epsilon_decay_steps = 10;
  s = config.Validate();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("epsilon_final"), std::string::npos)
      << s.message();
  config.epsilon_final = -0.5;
  EXPECT_NE(config.Validate().message().find("[0, 1]"), std::string::npos);
}

TEST(TrainTask, EpsilonDecayExploresOnlyWhileItLasts) {
  // greedy is action 0 everywhere; a random action is 1 with probability
  // ε/2. ε falls from 1 to 0 over the first 2000 of 4000 steps: the
  // expected count of 1s is Σ_t ε_t/2 = 500.25 in the decay (sd ≈ 18), and
  // exactly 0 after it
  ChainEnv env;
  RecordingLearner learner;
  Library library;
  TrainTaskConfig config;
  config.steps = 4000;
  config.epsilon = 1.0;
  config.epsilon_final = 0.0;
  config.epsilon_decay_steps = 2000;
  Rng rng(5);
  const std::vector<double> w = {1.0};
  TrainTask(env, learner, library, w, Neutral(), config, rng);
  ASSERT_EQ(learner.seen.size(), 4000u);
  int during = 0, after = 0;
  for (size_t t = 0; t < learner.seen.size(); ++t) {
    (t < 2000 ? during : after) += learner.seen[t].action;
  }
  EXPECT_NEAR(during, 500, 90);
  EXPECT_EQ(after, 0);
}

TEST(TrainTask, HandsTheLibraryToTheLearnerBeforeTheTask) {
  ChainEnv env;
  RecordingLearner learner;
  Library library;
  library.Add(std::make_unique<TabularSfPolicy>(
      3, 2, 1, std::vector<double>{1.0}, std::vector<double>(6, 0.0)));
  TrainTaskConfig config;
  config.steps = 1;
  Rng rng(0);
  TrainTask(env, learner, library, std::vector<double>{1.0}, Neutral(),
            config, rng);
  ASSERT_EQ(learner.library_seen.size(), 1u);
  EXPECT_EQ(learner.library_seen[0], &library.at(0));
}

TEST(TrainTask, NamesTheLibraryMemberThatAttainedTheGreedyChoice) {
  // the learner's ψ(s, ·) = (1, 0); a library member's (2, 0) beats it at
  // every state, so each greedy step's choice comes from member 0, and with
  // ε = 1 no step is greedy
  ChainEnv env;
  Library library;
  library.Add(std::make_unique<TabularSfPolicy>(
      3, 2, 1, std::vector<double>{1.0},
      std::vector<double>{2, 0, 2, 0, 2, 0}));
  for (const double epsilon : {0.0, 1.0}) {
    RecordingLearner learner;
    TrainTaskConfig config;
    config.steps = 20;
    config.epsilon = epsilon;
    Rng rng(2);
    TrainTask(env, learner, library, std::vector<double>{1.0}, Neutral(),
              config, rng);
    for (const auto& s : learner.seen) {
      EXPECT_EQ(s.gpi_policy, epsilon == 0.0 ? 0 : -1);
    }
  }
}

TEST(TrainTask, OnlyBeginsTheTaskOfTheExactLearner) {
  auto env = MakeDeepSeaTreasure();
  LearnerConfig config;
  config.kind = "exact";
  auto learner =
      std::move(MakeLearner(config, env->Spec(), env->Model(), Neutral()).value());
  Library library;
  TrainTaskConfig train;
  Rng rng(1);
  const std::vector<double> w = {0.5, 0.5};
  const TrainTaskResult result =
      TrainTask(*env, *learner, library, w, Neutral(), train, rng);
  EXPECT_EQ(result.steps, 0);
  EXPECT_EQ(learner->Current().Task()[0], 0.5);
}

// Algorithm 1 with the tabular SF learner on a random MDP finds the optimal
// policy of value iteration (the learned greedy policy's value equals V*).
TEST(TrainTask, TabularSfReachesTheOptimalValueOnARandomMdp) {
  // Measured over train seeds 0-4 (DSF_TEST_SEED_OFFSET): the worst state
  // is 0.62%, 0.00%, 0.80%, 0.02%, 0.00% below V* after 1M steps (0.34 s);
  // after the 300k steps used before, 0.72%, 1.83%, 1.74%, 0.81%, 1.13%,
  // so seeds 1, 2 and 4 failed. Tabular, no BLAS: the same on every kernel.
  constexpr double kTolerance = 0.01;
  RandomMdpConfig mdp;
  mdp.states = 20;
  mdp.seed = 4;
  auto env = MakeRandomMdp(mdp).value();
  const TabularModel& model = *env->Model();
  LearnerConfig config;
  config.kind = "tabular_sf";
  config.tabular_sf.lr = 1.0;
  config.tabular_sf.lr_power = 0.7;
  auto learner =
      std::move(MakeLearner(config, env->Spec(), &model, Neutral()).value());
  Library library;
  TrainTaskConfig train;
  train.steps = 1000000;
  train.epsilon = 0.5;
  Rng rng(8 + testing::TestSeedOffset());
  const std::vector<double> w = {0.6, 0.4};
  TrainTask(*env, *learner, library, w, Neutral(), train, rng);
  std::unique_ptr<Policy> policy = learner->FinishTask();
  const auto& table = static_cast<const TabularSfPolicy&>(*policy).psi_table();

  const OptimalSolution best = SolveOptimal(model, w, env->Spec().gamma);
  const std::vector<int> greedy = GreedyPolicy(model, table, w);
  const std::vector<double> q = PolicyQ(
      model, TabularPolicy::Deterministic(greedy, model.num_actions), w,
      env->Spec().gamma);
  // Values within kTolerance of V* in every state (near-ties may pick
  // another action).
  double worst = 0.0;  // the largest |V − V*| / |V*|
  for (int s = 0; s < model.num_states; ++s) {
    const double v_star = best.q[s * model.num_actions + best.policy[s]];
    const double v = q[s * model.num_actions + greedy[s]];
    worst = std::max(worst, std::abs(v - v_star) / std::abs(v_star));
    EXPECT_NEAR(v, v_star, kTolerance * std::abs(v_star)) << s;
  }
  std::printf("max |V − V*| / |V*| = %.4f\n", worst);
}

}  // namespace
}  // namespace dsf
