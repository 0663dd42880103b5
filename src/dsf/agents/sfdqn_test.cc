#include "dsf/agents/sfdqn.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/agents/deep_test_util.h"
#include "dsf/agents/learners.h"
#include "dsf/agents/policy_io.h"
#include "dsf/agents/test_util.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

torch::Tensor Floats(std::vector<float> values, std::vector<int64_t> shape) {
  return torch::tensor(values, torch::kFloat32).view(shape).clone();
}

// obs (1) → 2 hidden (ReLU) → A·D = 4 with hand-set weights, so that
// h(x) = (relu(x), relu(−x)) and ψ(x, a) = W1[a] h(x):
//   x = 2:  ψ(·, 0) = (2, 0), ψ(·, 1) = (0, 6)
//   x = −1: ψ(·, 0) = (0, 2), ψ(·, 1) = (1, 0)
// `out_rows` are the 4 rows of W1 (2 columns each), row a·2 + i.
SfNetwork HandNetwork(std::vector<float> out_rows = {1, 0, 0, 2, 0, 1, 3, 0}) {
  SfNetworkConfig config;
  config.hidden = 2;
  config.hidden_layers = 1;
  SfNetwork net(/*obs_dim=*/1, /*num_actions=*/2, /*feature_dim=*/2, config);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> p = net->parameters();  // W0, b0, W1, b1
  EXPECT_EQ(p.size(), 4u);
  p[0].copy_(Floats({1, -1}, {2, 1}));
  p[1].zero_();
  p[2].copy_(Floats(out_rows, {4, 2}));
  p[3].zero_();
  return net;
}

std::vector<float> Values(const torch::Tensor& t) {
  const torch::Tensor c = t.contiguous().to(torch::kFloat32);
  return std::vector<float>(c.data_ptr<float>(),
                            c.data_ptr<float>() + c.numel());
}

void ExpectNear(const std::vector<float>& got, const std::vector<float>& want,
                float tol = 1e-6f) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_NEAR(got[i], want[i], tol) << "entry " << i;
  }
}

TEST(ScalarizedPsi, EqualsTheFullOutputDottedWithW) {
  torch::manual_seed(3);
  SfNetwork net(6, 9, 4, SfNetworkConfig{.hidden = 32, .hidden_layers = 2});
  const torch::Tensor obs = torch::randn({17, 6});
  const torch::Tensor w = Floats({0.1f, 0.2f, 0.3f, 0.4f}, {4});
  torch::NoGradGuard no_grad;
  const torch::Tensor full = (net->forward(obs) * w).sum(-1);  // [B, A]
  const torch::Tensor fast = ScalarizedPsi(net, obs, w);       // [B, A]
  ASSERT_EQ(fast.sizes(), full.sizes());
  EXPECT_LT((fast - full).abs().max().item<float>(), 1e-5f);
}

TEST(SfTargetAction, IsTheGreedyActionOfOneNetworkAndTheGpiActionOfSeveral) {
  const SfNetwork net = HandNetwork();
  const torch::Tensor next_obs = Floats({2, -1}, {2, 1});
  const torch::Tensor w = Floats({0.5f, 0.5f}, {2});
  // Own: x = 2, q = (1, 3) → 1; x = −1, q = (1, 0.5) → 0.
  const std::vector<SfNetwork> own = {net};
  EXPECT_EQ(Values(SfTargetAction(own, next_obs, w)),
            (std::vector<float>{1, 0}));
  // With w = (1, 0): x = 2, q = (2, 0) → 0; x = −1, q = (0, 1) → 1.
  EXPECT_EQ(Values(SfTargetAction(own, next_obs, Floats({1, 0}, {2}))),
            (std::vector<float>{0, 1}));
  // A second policy with ψ(2, 0) = (4, 4): GPI at x = 2 takes action 0
  // (value 4 > 3); at x = −1 it has ψ = 0, so action 0 stays (q = 1).
  const SfNetwork other = HandNetwork({2, 0, 2, 0, 0, 0, 0, 0});
  const std::vector<SfNetwork> gpi = {net, other};
  EXPECT_EQ(Values(SfTargetAction(gpi, next_obs, w)),
            (std::vector<float>{0, 0}));
}

TEST(SfTdTarget, IsPhiWhenTerminalAndBootstrapsOtherwise) {
  const SfNetwork target = HandNetwork();
  const torch::Tensor next_obs = Floats({2, -1}, {2, 1});
  const torch::Tensor next_action = torch::tensor({1, 0}, torch::kInt64);
  const torch::Tensor phi = Floats({0.1f, 0.2f, 0.3f, 0.4f}, {2, 2});
  // y = φ + 0.5·ψ(s', a'): (0.1, 0.2) + 0.5·(0, 6) = (0.1, 3.2) and
  // (0.3, 0.4) + 0.5·(0, 2) = (0.3, 1.4); a terminal second row is φ.
  ExpectNear(Values(SfTdTarget(target, next_obs, next_action, phi,
                               Floats({0, 0}, {2}), 0.5)),
             {0.1f, 3.2f, 0.3f, 1.4f});
  ExpectNear(Values(SfTdTarget(target, next_obs, next_action, phi,
                               Floats({0, 1}, {2}), 0.5)),
             {0.1f, 3.2f, 0.3f, 0.4f});
}

TEST(SfTdLoss, IsHuberPerFeatureSummedWeightedAndAveraged) {
  SfNetwork online = HandNetwork();
  const torch::Tensor obs = Floats({2, -1}, {2, 1});
  const torch::Tensor action = torch::tensor({1, 0}, torch::kInt64);
  // ψ(s, a) = (0, 6) and (0, 2); δ = ψ − y = (−0.1, 2.8), (−0.3, 1.6).
  const torch::Tensor y = Floats({0.1f, 3.2f, 0.3f, 0.4f}, {2, 2});
  const torch::Tensor weights = Floats({1.0f, 0.5f}, {2});

  // κ = 1: Huber = (0.005, 2.3) and (0.045, 1.1); sums 2.305 and 1.145;
  // loss = (1·2.305 + 0.5·1.145) / 2 = 1.43875.
  SfLoss loss = SfTdLoss(online, obs, action, y, weights, 1.0);
  EXPECT_NEAR(loss.loss.item<float>(), 1.43875f, 1e-6f);
  ExpectNear(Values(loss.td_abs), {2.9f, 1.9f});

  // Gradient of the output bias: weight_b/B · Huber'(δ), only on the taken
  // action's rows: action 1 ← (−0.1, 1)·1/2, action 0 ← (−0.3, 1)·0.5/2.
  loss.loss.backward();
  const torch::Tensor bias_grad = online->parameters()[3].grad();
  ExpectNear(Values(bias_grad), {-0.075f, 0.25f, -0.05f, 0.5f});

  // κ = 0: δ²/2 = (0.005, 3.92) and (0.045, 1.28); unit weights give
  // (3.925 + 1.325) / 2 = 2.625.
  SfLoss squared = SfTdLoss(online, obs, action, y, Floats({1, 1}, {2}), 0.0);
  EXPECT_NEAR(squared.loss.item<float>(), 2.625f, 1e-5f);
}

// ---------------------------------------------------------------------------
// The learner.

EnvSpec SmallSpec(int obs_dim, int actions, int features, double gamma) {
  EnvSpec spec;
  spec.name = "small";
  spec.obs_dim = obs_dim;
  spec.num_actions = actions;
  spec.feature_dim = features;
  spec.gamma = gamma;
  return spec;
}

// On the libtorch engine: these tests read its modules (online(),
// target()); the native engine's are below (NativeConfig).
SfdqnConfig TinyConfig() {
  SfdqnConfig config;
  config.engine = "torch";
  config.network.hidden = 8;
  config.network.hidden_layers = 1;
  config.train.batch_size = 1;
  config.train.learning_starts = 1;
  config.train.replay.capacity = 64;
  config.train.lr = 0.01;
  return config;
}

Observation Obs(std::vector<float> x) {
  Observation obs;
  obs.x = std::move(x);
  return obs;
}

// One transition, batch 1: the learner's update equals the update written
// out here with plain tensor ops from the formula y = φ + γ(1 − term)
// ψ_target(s', a'), a' = argmax_b ψ(s', b)ᵀw, Huber loss, one Adam step.
void CheckOneUpdate(bool terminated) {
  const EnvSpec spec = SmallSpec(2, 3, 2, 0.9);
  SfdqnConfig config = TinyConfig();
  SfdqnLearner learner(config, spec);
  const std::vector<double> w = {0.3, 0.7};
  learner.BeginTask(w);

  // A copy of the fresh network (online = target before any update).
  SfNetwork copy(2, 3, 2, config.network);
  HardUpdate(*copy, *learner.online());
  const Observation s = Obs({0.5f, -1.0f}), s2 = Obs({-0.25f, 2.0f});
  const std::vector<double> phi = {1.5, -0.5};
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor next =
        copy->forward(Floats(s2.x, {1, 2}))[0];  // [A, D]
    const int64_t a2 =
        (next * Floats({0.3f, 0.7f}, {2})).sum(1).argmax().item<int64_t>();
    y = Floats({1.5f, -0.5f}, {2});
    if (!terminated) y = y + 0.9f * next[a2];
  }
  torch::optim::Adam adam(copy->parameters(), torch::optim::AdamOptions(0.01));
  const torch::Tensor psi = copy->forward(Floats(s.x, {1, 2}))[0][2];  // [D]
  const torch::Tensor loss = torch::huber_loss(psi, y, at::Reduction::Sum, 1.0);
  adam.zero_grad();
  loss.backward();
  adam.step();

  Rng rng(1);
  learner.Observe({s, 2, phi, s2, terminated}, rng);
  EXPECT_EQ(learner.updates(), 1);
  const std::vector<torch::Tensor> got = learner.online()->parameters();
  const std::vector<torch::Tensor> want = copy->parameters();
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_LT((got[i] - want[i]).abs().max().item<float>(), 1e-7f)
        << "parameter " << i;
  }
}

TEST(SfdqnLearner, OneNonTerminalUpdateMatchesTheFormula) {
  CheckOneUpdate(/*terminated=*/false);
}

TEST(SfdqnLearner, OneTerminalUpdateMatchesTheFormula) {
  CheckOneUpdate(/*terminated=*/true);
}

// update_every = 4, updates_per_step = 2, learning_starts = 3: rounds run
// after transitions 4, 8, 12, ... (ring positions 0 mod 4), two updates each,
// so 13 transitions give 3 rounds, 6 updates; the ring is 64 slots, so
// positions are transition counts here.
TEST(SfdqnLearner, UpdateEveryRunsOneRoundPerThatManyTransitions) {
  const EnvSpec spec = SmallSpec(2, 3, 2, 0.9);
  SfdqnConfig config = TinyConfig();
  config.train.learning_starts = 3;
  config.train.update_every = 4;
  config.train.updates_per_step = 2;
  SfdqnLearner learner(config, spec);
  const std::vector<double> w = {0.3, 0.7};
  learner.BeginTask(w);
  Rng rng(3);
  const Observation s = Obs({0.5f, -0.5f}), s2 = Obs({0.1f, 0.2f});
  const std::vector<double> phi = {1.0, 0.0};
  std::vector<int64_t> updates;
  for (int t = 1; t <= 13; ++t) {
    learner.Observe({s, t % 3, phi, s2, false}, rng);
    updates.push_back(learner.updates());
  }
  const std::vector<int64_t> want = {0, 0, 0, 2, 2, 2, 2, 4, 4, 4, 4, 6, 6};
  EXPECT_EQ(updates, want);
}

// train.lr_decay_updates = 1, lr_end = 1e-12: the first update steps at
// lr 0.01, every later one at 1e-12, so the network stops moving (Adam
// steps are about lr per parameter); a new task starts at lr again.
TEST(SfdqnLearner, LearningRateDecaysWithinEachTask) {
  const EnvSpec spec = SmallSpec(2, 3, 2, 0.9);
  SfdqnConfig config = TinyConfig();
  config.train.lr_decay_updates = 1;
  config.train.lr_end = 1e-12;
  SfdqnLearner learner(config, spec);
  Rng rng(5);
  const Observation s = Obs({0.5f, -0.5f}), s2 = Obs({0.1f, 0.2f});
  const std::vector<double> phi = {1.0, 0.5};
  auto change_of_one_update = [&](int action) {
    return testing::MaxParameterChange(*learner.online(), [&] {
      learner.Observe({s, action, phi, s2, false}, rng);
    });
  };
  for (int task = 0; task < 2; ++task) {
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    EXPECT_GT(change_of_one_update(0), 1e-3) << "task " << task;
    EXPECT_LT(change_of_one_update(1), 1e-9) << "task " << task;
    EXPECT_LT(change_of_one_update(2), 1e-9) << "task " << task;
    learner.FinishTask();
  }
}

TEST(SfdqnLearner, CurrentSharesTheOnlineNetworkAndFinishHandsItOver) {
  SfdqnLearner learner(TinyConfig(), SmallSpec(2, 3, 2, 0.9));
  learner.BeginTask(std::vector<double>{0.5, 0.5});
  const auto& current = dynamic_cast<const SfNetPolicy&>(learner.Current());
  EXPECT_EQ(current.network().ptr(), learner.online().ptr());
  const uint64_t version = current.version();
  Rng rng(2);
  const Observation s = Obs({1, 0}), s2 = Obs({0, 1});
  const std::vector<double> phi = {1, 0};
  learner.Observe({s, 0, phi, s2, false}, rng);
  EXPECT_EQ(current.version(), version + 1);  // marked after the update

  std::vector<double> psi(6);
  current.Psi(s, psi);
  std::unique_ptr<Policy> policy = learner.FinishTask();
  ASSERT_EQ(policy.get(), &current);
  std::vector<double> again(6);
  policy->Psi(s, again);
  EXPECT_EQ(psi, again);
  EXPECT_EQ(policy->Task()[1], 0.5);
}

// Acceptance (issue 4): on a random MDP with one-hot observations and
// stochastic transitions, SFDQN learns ψ of its final greedy policy within
// 5% of the range of the DP oracle's ψ for that policy. As the tabular SF
// test: γ = 0.6, uniform random behaviour. Seed 106 (one feature vector per
// (s, a, s')) has the largest optimal action gap of seeds 0..199 (0.042;
// the ψ range is 1.30), so the greedy policy settles. The buffer holds all
// 400k transitions (6.7k per (s, a) on average, at least about 2.2k on
// this MDP: sampling noise of the data well under the tolerance), then 5000
// updates at batch 512 and lr 2e-4. The tolerance is 1.7× the worst max
// error measured over train seeds 0, 1, 2 (DSF_TEST_SEED_OFFSET) × OpenBLAS
// kernels Haswell (= Zen), Sandybridge and Nehalem (OPENBLAS_CORETYPE) and
// ATen's default kernels (ATEN_CPU_CAPABILITY): max error 2.2-2.9% of the
// range (the seed moves it; the kernel by under 0.1%), 95th percentile
// 1.5-1.9%, mean 0.7-0.8%. Untrained it is off by 162% (max; 95th
// percentile 140%), after 500 updates by 56%. The native engine (the same
// update from its own initial draws) passes the same check: max error
// 2.1-3.1% over train seeds 0, 1, 2 and OPENBLAS_CORETYPE Haswell and
// Nehalem, 95th percentile 1.6-1.8%; the test takes 5 s instead of 16.
void CheckLearnsTheOraclePsiOfItsGreedyPolicy(const std::string& engine) {
  SetTorchThreads(1, 1);
  auto env = MakeEnvironment(
                 "random_mdp(states=20,actions=3,features=2,branches=3,"
                 "variants=1,terminal=0.05,seed=106)")
                 .value();
  const TabularModel& model = *env->Model();
  EnvSpec spec = env->Spec();
  spec.gamma = 0.6;
  ASSERT_EQ(spec.obs_dim, 20);
  const std::vector<double> w = {0.3, 0.7};

  constexpr int kTransitions = 400000;
  constexpr int kUpdates = 5000;
  SfdqnConfig config;
  config.network.hidden = 64;
  config.network.hidden_layers = 2;
  config.train.batch_size = 512;
  config.train.learning_starts = kTransitions + 1;  // updates run below
  config.train.replay.capacity = kTransitions;
  config.train.lr = 2e-4;
  config.train.target_update = "polyak";
  config.train.polyak = 0.01;
  config.train.seed = testing::TestSeedOffset();
  config.engine = engine;
  SfdqnLearner learner(config, spec);
  learner.BeginTask(w);

  // Uniform random behaviour fills the buffer, then the updates.
  const auto start = std::chrono::steady_clock::now();
  Rng rng(5 + config.train.seed);
  TimeStep current, next;
  env->Reset(rng, &current);
  for (int step = 0; step < kTransitions; ++step) {
    const int action = rng.UniformInt(spec.num_actions);
    env->Step(action, &next);
    learner.Observe({current.obs, action, next.phi, next.obs, next.terminated},
                    rng);
    if (next.terminated || next.truncated) {
      env->Reset(rng, &current);
    } else {
      std::swap(current, next);
    }
  }
  for (int k = 0; k < kUpdates; ++k) learner.Update(rng);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();

  // The learned table ψ(s, a) over the one-hot states.
  const int s_count = spec.num_states, a = spec.num_actions,
            d = spec.feature_dim;
  std::vector<double> learned(static_cast<size_t>(s_count) * a * d);
  for (int s = 0; s < s_count; ++s) {
    Observation obs;
    obs.x.assign(s_count, 0.0f);
    obs.x[s] = 1.0f;
    obs.state = s;
    learner.Current().Psi(
        obs, std::span<double>(learned).subspan(size_t(s) * a * d, a * d));
  }

  // Oracle: ψ of the learned greedy policy, by dynamic programming.
  const std::vector<int> greedy = GreedyPolicy(model, learned, w);
  const std::vector<double> oracle =
      PolicyPsi(model, TabularPolicy::Deterministic(greedy, a), spec.gamma);
  const auto [lo, hi] = std::minmax_element(oracle.begin(), oracle.end());
  const double range = *hi - *lo;
  double max_error = 0.0, mean_error = 0.0;
  std::vector<double> errors(oracle.size());
  for (size_t k = 0; k < oracle.size(); ++k) {
    errors[k] = std::abs(learned[k] - oracle[k]) / range;
    max_error = std::max(max_error, std::abs(learned[k] - oracle[k]));
    mean_error += std::abs(learned[k] - oracle[k]) / oracle.size();
  }
  const double p95 = testing::NearestRankQuantile(errors, 0.95);
  EXPECT_GT(range, 0.1);
  EXPECT_LE(max_error, 0.05 * range)
      << "max |ψ − ψ_oracle| = " << max_error << ", range " << range;
  std::printf(
      "%s: |psi error|/range max %.4f p95 %.4f mean %.4f (%d updates, %.2f "
      "s)\n",
      engine.c_str(), max_error / range, p95, mean_error / range,
      static_cast<int>(learner.updates()), seconds);
}

TEST(SfdqnLearner, LearnsTheOraclePsiOfItsGreedyPolicyOnARandomMdp) {
  CheckLearnsTheOraclePsiOfItsGreedyPolicy("torch");
}

TEST(SfdqnNativeLearner, LearnsTheOraclePsiOfItsGreedyPolicyOnARandomMdp) {
  CheckLearnsTheOraclePsiOfItsGreedyPolicy("native");
}

// Save → restore into a fresh learner → 100 more updates gives the same
// parameters, bit for bit, as never stopping (CPU, fixed seed). Runs with
// prioritized replay, GPI target actions over a finished task and gradient
// clipping, so that all of that state must be carried.
TEST(SfdqnLearner, SaveRestoreContinueIsBitIdenticalToNeverStopping) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config;
  config.engine = "torch";  // reads its modules; the native engine's below
  config.network.hidden = 16;
  config.network.hidden_layers = 2;
  config.train.batch_size = 8;
  config.train.learning_starts = 10;
  config.train.replay.capacity = 500;
  config.train.replay.prioritized = true;
  config.train.target_action = "gpi";
  config.train.target_every = 30;
  config.train.grad_clip = 1.0;
  config.train.seed = 7;

  // Random transitions.
  Rng data_rng(11);
  std::vector<Observation> obs, next;
  std::vector<std::vector<double>> phis;
  std::vector<int> actions;
  std::vector<bool> terms;
  for (int k = 0; k < 300; ++k) {
    obs.push_back(Obs({float(data_rng.Normal()), float(data_rng.Normal()),
                       float(data_rng.Normal())}));
    next.push_back(Obs({float(data_rng.Normal()), float(data_rng.Normal()),
                        float(data_rng.Normal())}));
    phis.push_back({data_rng.Uniform(), data_rng.Uniform()});
    actions.push_back(data_rng.UniformInt(4));
    terms.push_back(data_rng.Bernoulli(0.1));
  }
  auto feed = [&](SfdqnLearner& learner, int from, int to, Rng& rng) {
    for (int k = from; k < to; ++k) {
      learner.Observe({obs[k], actions[k], phis[k], next[k], terms[k]}, rng);
    }
  };

  // Task 0 finished, task 1 run for 100 steps, then the checkpoint.
  SfdqnLearner a(config, spec);
  Rng rng(3);
  a.BeginTask(std::vector<double>{0.2, 0.8});
  feed(a, 0, 100, rng);
  std::unique_ptr<Policy> first = a.FinishTask();
  a.BeginTask(std::vector<double>{0.9, 0.1});
  feed(a, 100, 200, rng);
  std::stringstream state;
  ASSERT_TRUE(a.SaveState(state).ok());
  Rng rng_b = rng;

  // Never stopping: 100 more updates.
  feed(a, 200, 300, rng);

  // Restored into a fresh learner: the same 100 updates.
  SfdqnLearner b(config, spec);
  const Status restored = b.RestoreState(state);
  ASSERT_TRUE(restored.ok()) << restored.message();
  EXPECT_EQ(b.task_index(), 2);
  EXPECT_EQ(b.replay().size(), 200);
  feed(b, 200, 300, rng_b);
  EXPECT_EQ(b.updates(), a.updates());
  // Task 1 starts with 100 stored transitions: one update per step.
  EXPECT_EQ(a.updates(), 200);

  for (const auto* which : {"online", "target"}) {
    const SfNetwork& na =
        std::string(which) == "online" ? a.online() : a.target();
    const SfNetwork& nb =
        std::string(which) == "online" ? b.online() : b.target();
    const auto pa = na->parameters(), pb = nb->parameters();
    ASSERT_EQ(pa.size(), pb.size());
    for (size_t i = 0; i < pa.size(); ++i) {
      EXPECT_TRUE(torch::equal(pa[i], pb[i])) << which << " parameter " << i;
    }
  }
  for (int64_t i = 0; i < a.replay().size(); ++i) {
    EXPECT_EQ(a.replay().priority(i), b.replay().priority(i)) << "slot " << i;
  }
}

TEST(SfdqnLearner, RestoreRefusesAStateOfAnotherShape) {
  SfdqnConfig config = TinyConfig();
  SfdqnLearner a(config, SmallSpec(2, 3, 2, 0.9));
  a.BeginTask(std::vector<double>{0.5, 0.5});
  std::stringstream state;
  ASSERT_TRUE(a.SaveState(state).ok());

  config.network.hidden = 9;
  SfdqnLearner wider(config, SmallSpec(2, 3, 2, 0.9));
  const Status status = wider.RestoreState(state);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("network.hidden is 8 there but 9 here"),
            std::string::npos)
      << status.message();

  std::stringstream garbage("not a state");
  EXPECT_NE(wider.RestoreState(garbage).message().find("magic"),
            std::string::npos);
}

const RiskOperator& Neutral() {
  static const auto op = std::move(MakeRiskOperator("neutral").value());
  return *op;
}

// The registry makes SFDQN for a tabular environment (float observations)
// and a MuJoCo one, and the learner runs a few updates on each.
TEST(SfdqnLearner, RegistryMakesItForDeepSeaTreasureAndReacher) {
  for (const char* name : {"deep_sea_treasure", "reacher"}) {
    auto env = MakeEnvironment(name);
    ASSERT_TRUE(env.ok()) << env.status().message();
    const EnvSpec& spec = (*env)->Spec();
    LearnerConfig config;
    config.kind = "sfdqn";
    config.sfdqn.engine = "torch";  // native: RegistryMakesItAndItActsOnReacher
    config.sfdqn.network.hidden = 16;
    config.sfdqn.train.batch_size = 4;
    config.sfdqn.train.learning_starts = 4;
    config.sfdqn.train.replay.capacity = 100;
    auto learner = MakeLearner(config, spec, (*env)->Model(), Neutral());
    ASSERT_TRUE(learner.ok()) << name << ": " << learner.status().message();
    std::vector<double> w(spec.feature_dim, 1.0 / spec.feature_dim);
    (*learner)->BeginTask(w);
    Rng rng(4);
    TimeStep current, next;
    (*env)->Reset(rng, &current);
    for (int step = 0; step < 10; ++step) {
      const int action = rng.UniformInt(spec.num_actions);
      (*env)->Step(action, &next);
      (*learner)->Observe(
          {current.obs, action, next.phi, next.obs, next.terminated}, rng);
      if (next.terminated || next.truncated) {
        (*env)->Reset(rng, &current);
      } else {
        std::swap(current, next);
      }
    }
    std::vector<double> psi(spec.num_actions * spec.feature_dim);
    (*learner)->Current().Psi(current.obs, psi);
    for (double x : psi) EXPECT_TRUE(std::isfinite(x)) << name;
    EXPECT_EQ((*learner)->FinishTask()->Kind(), PolicyKind::kSfNet);

    config.sfdqn.train.batch_size = 0;
    auto bad = MakeLearner(config, spec, (*env)->Model(), Neutral());
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.status().message().find("batch_size"), std::string::npos)
        << bad.status().message();
  }
}

// ---------------------------------------------------------------------------
// The native engine (engine = "native").

SfdqnConfig NativeConfig() {
  SfdqnConfig config;
  config.engine = "native";
  config.network.hidden = 16;
  config.network.hidden_layers = 2;
  config.train.batch_size = 8;
  config.train.learning_starts = 10;
  config.train.replay.capacity = 500;
  config.train.target_every = 7;
  config.train.seed = 7;
  return config;
}

// n random transitions of a 3-d observation, 4 actions, D = 2.
struct Transitions {
  explicit Transitions(int n) {
    Rng rng(11);
    for (int k = 0; k < n; ++k) {
      obs.push_back(
          Obs({float(rng.Normal()), float(rng.Normal()), float(rng.Normal())}));
      next.push_back(
          Obs({float(rng.Normal()), float(rng.Normal()), float(rng.Normal())}));
      phis.push_back({rng.Uniform(), rng.Uniform()});
      actions.push_back(rng.UniformInt(4));
      terms.push_back(rng.Bernoulli(0.1));
    }
  }
  void Feed(SfdqnLearner& learner, int from, int to, Rng& rng) const {
    for (int k = from; k < to; ++k) {
      learner.Observe({obs[k], actions[k], phis[k], next[k], terms[k]}, rng);
    }
  }
  std::vector<Observation> obs, next;
  std::vector<std::vector<double>> phis;
  std::vector<int> actions;
  std::vector<bool> terms;
};

std::vector<float> Flat(const SfNetwork& net) {
  std::vector<float> out;
  for (const torch::Tensor& p : net->parameters()) {
    const std::vector<float> v = Values(p.detach());
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

double MaxAbsDiff(std::span<const float> a, std::span<const float> b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0.0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) {
    m = std::max(m, std::fabs(double(a[i]) - double(b[i])));
  }
  return m;
}

// Both engines from the same parameters, on the same minibatches (the same
// buffer contents and sampling stream), through two tasks with GPI target
// actions over the finished one, clipping, a step-size schedule and hard
// target copies: the parameters agree to float rounding after every task.
TEST(SfdqnNativeLearner, TrainsAsTheTorchEngineDoes) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config = NativeConfig();
  config.train.target_action = "gpi";
  config.train.grad_clip = 0.5;
  config.train.lr_decay_updates = 40;
  SfdqnLearner native(config, spec);
  config.engine = "torch";
  SfdqnLearner torch_learner(config, spec);
  const Transitions data(160);
  Rng rng_native(3), rng_torch(3);
  const std::vector<std::vector<double>> tasks = {{0.2, 0.8}, {0.9, 0.1}};
  for (int task = 0; task < 2; ++task) {
    native.BeginTask(tasks[task]);
    torch_learner.BeginTask(tasks[task]);
    {
      // the torch engine starts from the native engine's initial draws
      torch::NoGradGuard no_grad;
      const SfNetwork from = SfNetworkFromNative(
          native.native_engine().shape(), 4, native.native_engine().online());
      SfNetwork online = torch_learner.online();  // the same module
      SfNetwork target = torch_learner.target();
      HardUpdate(*online, *from);
      HardUpdate(*target, *from);
    }
    data.Feed(native, 80 * task, 80 * task + 80, rng_native);
    data.Feed(torch_learner, 80 * task, 80 * task + 80, rng_torch);
    EXPECT_EQ(native.updates(), torch_learner.updates());
    EXPECT_GT(native.updates(), 60);
    EXPECT_LT(MaxAbsDiff(native.native_engine().online(),
                         Flat(torch_learner.online())),
              1e-5)
        << "online, task " << task;
    EXPECT_LT(MaxAbsDiff(native.native_engine().target(),
                         Flat(torch_learner.target())),
              1e-5)
        << "target, task " << task;
    native.FinishTask();
    torch_learner.FinishTask();
  }
}

TEST(SfdqnNativeLearner, CurrentViewsTheOnlineNetworkAndFinishHandsACopy) {
  SfdqnLearner learner(NativeConfig(), SmallSpec(3, 4, 2, 0.9));
  learner.BeginTask(std::vector<double>{0.5, 0.5});
  const auto& current = dynamic_cast<const NativeSfPolicy&>(learner.Current());
  EXPECT_EQ(current.Kind(), PolicyKind::kOther);
  EXPECT_EQ(current.params().data(), learner.native_engine().online().data());
  const Transitions data(40);
  Rng rng(2);
  std::vector<double> before(8), after(8);
  current.Psi(data.obs[0], before);
  data.Feed(learner, 0, 20, rng);
  current.Psi(data.obs[0], after);
  EXPECT_NE(before, after);  // it follows the updates

  std::unique_ptr<Policy> policy = learner.FinishTask();
  ASSERT_EQ(policy.get(), &current);
  EXPECT_NE(current.params().data(), learner.native_engine().online().data());
  learner.BeginTask(std::vector<double>{1.0, 0.0});
  data.Feed(learner, 20, 40, rng);
  std::vector<double> again(8);
  policy->Psi(data.obs[0], again);
  EXPECT_EQ(after, again);  // frozen
  EXPECT_EQ(policy->Task()[1], 0.5);
}

// A native policy's file is the torch policy's of the same parameters but
// for its kind tag (6 instead of 3), and reads back as a native policy
// with the same parameters bit for bit; rewriting the tag makes it a torch
// policy with the same ψ.
TEST(SfdqnNativeLearner, PolicyFilesAreTheTorchEnginesFilesWithTheirOwnTag) {
  SfdqnLearner learner(NativeConfig(), SmallSpec(3, 4, 2, 0.9));
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  const Transitions data(30);
  Rng rng(4);
  data.Feed(learner, 0, 30, rng);
  const std::unique_ptr<Policy> policy = learner.FinishTask();
  const auto& native_policy = dynamic_cast<const NativeSfPolicy&>(*policy);

  std::stringstream native_file, torch_file;
  ASSERT_TRUE(WritePolicy(*policy, native_file).ok());
  const SfNetPolicy torch_policy(
      SfNetworkFromNative(native_policy.shape(), 4, native_policy.params()),
      {0.3, 0.7});
  ASSERT_TRUE(WritePolicy(torch_policy, torch_file).ok());
  // magic (8 bytes), version (4), then the kind tag (4, little-endian)
  std::string native_bytes = native_file.str();
  const std::string torch_bytes = torch_file.str();
  ASSERT_EQ(native_bytes.size(), torch_bytes.size());
  EXPECT_EQ(native_bytes[12], char{NativeSfPolicy::kFileKind});
  EXPECT_EQ(torch_bytes[12], char{SfNetPolicy::kFileKind});
  EXPECT_EQ(native_bytes.substr(16), torch_bytes.substr(16));

  auto read = ReadPolicy(native_file);
  ASSERT_TRUE(read.ok()) << read.status().message();
  const auto* read_native = dynamic_cast<const NativeSfPolicy*>(read->get());
  ASSERT_NE(read_native, nullptr);
  EXPECT_EQ(read_native->shape(), native_policy.shape());
  ASSERT_EQ(read_native->params().size(), native_policy.params().size());
  EXPECT_EQ(
      std::memcmp(read_native->params().data(), native_policy.params().data(),
                  native_policy.params().size_bytes()),
      0);
  EXPECT_EQ(std::vector<double>(read_native->Task().begin(),
                                read_native->Task().end()),
            (std::vector<double>{0.3, 0.7}));

  native_bytes[12] = char{SfNetPolicy::kFileKind};
  std::stringstream retagged(native_bytes);
  auto as_torch = ReadPolicy(retagged);
  ASSERT_TRUE(as_torch.ok()) << as_torch.status().message();
  EXPECT_EQ((*as_torch)->Kind(), PolicyKind::kSfNet);
  for (int k = 0; k < 5; ++k) {
    std::vector<double> want(8), got(8);
    policy->Psi(data.obs[k], want);
    (*as_torch)->Psi(data.obs[k], got);
    for (int i = 0; i < 8; ++i) {
      EXPECT_NEAR(got[i], want[i], 1e-6 * (1.0 + std::fabs(want[i])))
          << "observation " << k << " entry " << i;
    }
  }
}

// As the torch engine's test: save → restore into a fresh learner → 100
// more updates equals never stopping, bit for bit, with prioritized replay,
// GPI targets over a finished task, clipping and Polyak targets.
TEST(SfdqnNativeLearner, SaveRestoreContinueIsBitIdenticalToNeverStopping) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config = NativeConfig();
  config.train.replay.prioritized = true;
  config.train.target_action = "gpi";
  config.train.target_update = "polyak";
  config.train.grad_clip = 1.0;
  const Transitions data(300);

  SfdqnLearner a(config, spec);
  Rng rng(3);
  a.BeginTask(std::vector<double>{0.2, 0.8});
  data.Feed(a, 0, 100, rng);
  std::unique_ptr<Policy> first = a.FinishTask();
  a.BeginTask(std::vector<double>{0.9, 0.1});
  data.Feed(a, 100, 200, rng);
  std::stringstream state;
  ASSERT_TRUE(a.SaveState(state).ok());
  Rng rng_b = rng;
  data.Feed(a, 200, 300, rng);

  SfdqnLearner b(config, spec);
  const Status restored = b.RestoreState(state);
  ASSERT_TRUE(restored.ok()) << restored.message();
  EXPECT_EQ(b.task_index(), 2);
  EXPECT_EQ(b.replay().size(), 200);
  data.Feed(b, 200, 300, rng_b);
  EXPECT_EQ(a.updates(), 200);
  EXPECT_EQ(b.updates(), a.updates());
  const native::SfEngine& ea = a.native_engine();
  const native::SfEngine& eb = b.native_engine();
  auto same = [](std::span<const float> x, std::span<const float> y) {
    return x.size() == y.size() &&
           std::memcmp(x.data(), y.data(), x.size_bytes()) == 0;
  };
  EXPECT_TRUE(same(ea.online(), eb.online()));
  EXPECT_TRUE(same(ea.target(), eb.target()));
  EXPECT_TRUE(same(ea.adam().m, eb.adam().m));
  EXPECT_TRUE(same(ea.adam().v, eb.adam().v));
  EXPECT_EQ(ea.adam().step, eb.adam().step);
  for (int64_t i = 0; i < a.replay().size(); ++i) {
    EXPECT_EQ(a.replay().priority(i), b.replay().priority(i)) << "slot " << i;
  }
}

bool SameBits(std::span<const float> x, std::span<const float> y) {
  return x.size() == y.size() &&
         std::memcmp(x.data(), y.data(), x.size_bytes()) == 0;
}

// The learner caches its GPI target's library values per replay slot
// (nn/native/sf_engine.h); an engine fed the same minibatches without
// slots recomputes them for every row. Through three tasks (no library,
// one, two finished networks) on a 120-transition ring that wraps in the
// second task, with prioritized replay, both hold the same bits.
TEST(SfdqnNativeLearner, CachedGpiTargetsTrainAsRecomputingThem) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config = NativeConfig();
  config.train.target_action = "gpi";
  config.train.replay.capacity = 120;
  config.train.replay.prioritized = true;
  const Transitions data(300);
  SfdqnLearner learner(config, spec);

  // The reference: the learner's update loop (Observe, Update) by hand.
  native::SfEngineSettings settings = learner.native_engine().settings();
  EXPECT_EQ(settings.library_cache_slots, 120);
  settings.library_cache_slots = 0;
  native::SfEngine reference(settings);
  ReplayBuffer replay(config.train.replay, 3, 2);
  ReplayBuffer::Batch batch;
  std::vector<float> td_abs(config.train.batch_size);
  std::vector<std::unique_ptr<Policy>> finished;
  std::vector<std::span<const float>> library;

  Rng rng_learner(3), rng_reference(3), unused(0);
  const std::vector<std::vector<double>> tasks = {
      {0.2, 0.8}, {0.9, 0.1}, {-0.5, 1.0}};
  for (int task = 0; task < 3; ++task) {
    learner.BeginTask(tasks[task]);
    reference.Reset(unused);
    std::ranges::copy(learner.native_engine().online(),
                      reference.online().begin());
    std::ranges::copy(learner.native_engine().target(),
                      reference.target().begin());
    const std::vector<float> w(tasks[task].begin(), tasks[task].end());
    for (int k = 100 * task; k < 100 * task + 100; ++k) {
      learner.Observe({data.obs[k], data.actions[k], data.phis[k],
                       data.next[k], data.terms[k]},
                      rng_learner);
      replay.Add(data.obs[k].x, data.actions[k], data.phis[k],
                 data.next[k].x, data.terms[k]);
      if (replay.size() < config.train.learning_starts) continue;
      replay.Sample(config.train.batch_size, rng_reference, &batch);
      reference.Update({batch.obs, batch.action, batch.phi, batch.next_obs,
                        batch.terminated, batch.weights},
                       w, library, td_abs);
      replay.UpdatePriorities(batch.indices, td_abs);
    }
    ASSERT_EQ(learner.updates(), reference.updates()) << "task " << task;
    EXPECT_TRUE(SameBits(learner.native_engine().online(), reference.online()))
        << "online, task " << task;
    EXPECT_TRUE(SameBits(learner.native_engine().target(), reference.target()))
        << "target, task " << task;
    finished.push_back(learner.FinishTask());
    library.push_back(
        dynamic_cast<const NativeSfPolicy&>(*finished.back()).params());
  }
  EXPECT_GT(learner.native_engine().library_rows_computed(), 0);
  EXPECT_LT(learner.native_engine().library_rows_computed(),
            reference.library_rows_computed() / 2);
}

// A run saved with a warm cache, after its ring wrapped, and resumed into
// a fresh learner (the cache rebuilt as slots are sampled again) goes on
// bit for bit as the uninterrupted one, into the next task too.
TEST(SfdqnNativeLearner, ResumeAfterARingWrapRebuildsTheCacheBitForBit) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config = NativeConfig();
  config.train.target_action = "gpi";
  config.train.replay.capacity = 120;
  const Transitions data(300);
  SfdqnLearner a(config, spec);
  Rng rng(5);
  a.BeginTask(std::vector<double>{0.2, 0.8});
  data.Feed(a, 0, 80, rng);
  std::unique_ptr<Policy> first = a.FinishTask();
  a.BeginTask(std::vector<double>{0.9, 0.1});
  data.Feed(a, 80, 180, rng);  // the ring wraps at 120
  std::stringstream state;
  ASSERT_TRUE(a.SaveState(state).ok());
  Rng rng_b = rng;
  auto finish = [&](SfdqnLearner& learner, Rng& r) {
    data.Feed(learner, 180, 230, r);
    std::unique_ptr<Policy> second = learner.FinishTask();
    learner.BeginTask(std::vector<double>{-0.5, 1.0});
    data.Feed(learner, 230, 300, r);
  };
  finish(a, rng);
  SfdqnLearner b(config, spec);
  const Status restored = b.RestoreState(state);
  ASSERT_TRUE(restored.ok()) << restored.message();
  finish(b, rng_b);
  EXPECT_EQ(b.updates(), a.updates());
  EXPECT_TRUE(SameBits(a.native_engine().online(), b.native_engine().online()));
  EXPECT_TRUE(SameBits(a.native_engine().target(), b.native_engine().target()));
  EXPECT_TRUE(SameBits(a.native_engine().adam().m, b.native_engine().adam().m));
}

TEST(SfdqnNativeLearner, RestoreRefusesTheOtherEnginesState) {
  const EnvSpec spec = SmallSpec(3, 4, 2, 0.9);
  SfdqnConfig config = NativeConfig();
  SfdqnLearner native(config, spec);
  config.engine = "torch";
  SfdqnLearner torch_learner(config, spec);
  for (SfdqnLearner* from : {&native, &torch_learner}) {
    from->BeginTask(std::vector<double>{0.5, 0.5});
    std::stringstream state;
    ASSERT_TRUE(from->SaveState(state).ok());
    SfdqnLearner& into = from == &native ? torch_learner : native;
    const Status status = into.RestoreState(state);
    ASSERT_FALSE(status.ok());
    const std::string want =
        from == &native ? "engine = \"native\"" : "engine = \"torch\"";
    EXPECT_NE(status.message().find(want), std::string::npos)
        << status.message();
  }
}

TEST(SfdqnNativeLearner, RegistryMakesItAndItActsOnReacher) {
  auto env = MakeEnvironment("reacher");
  ASSERT_TRUE(env.ok()) << env.status().message();
  const EnvSpec& spec = (*env)->Spec();
  LearnerConfig config;
  config.kind = "sfdqn";
  config.sfdqn.engine = "native";
  config.sfdqn.network.hidden = 16;
  config.sfdqn.train.batch_size = 4;
  config.sfdqn.train.learning_starts = 4;
  config.sfdqn.train.replay.capacity = 100;
  auto learner = MakeLearner(config, spec, (*env)->Model(), Neutral());
  ASSERT_TRUE(learner.ok()) << learner.status().message();
  std::vector<double> w(spec.feature_dim, 1.0 / spec.feature_dim);
  (*learner)->BeginTask(w);
  Rng rng(4);
  TimeStep current, next;
  (*env)->Reset(rng, &current);
  for (int step = 0; step < 10; ++step) {
    const int action = rng.UniformInt(spec.num_actions);
    (*env)->Step(action, &next);
    (*learner)->Observe(
        {current.obs, action, next.phi, next.obs, next.terminated}, rng);
    std::swap(current, next);
  }
  std::vector<double> psi(spec.num_actions * spec.feature_dim);
  (*learner)->Current().Psi(current.obs, psi);
  for (double x : psi) EXPECT_TRUE(std::isfinite(x));
  EXPECT_EQ((*learner)->FinishTask()->Kind(), PolicyKind::kOther);

  config.sfdqn.engine = "jax";
  auto bad = MakeLearner(config, spec, (*env)->Model(), Neutral());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("engine"), std::string::npos)
      << bad.status().message();
}

}  // namespace
}  // namespace dsf
