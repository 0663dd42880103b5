#include "dsf/agents/tabular_replay.h"

#include <gtest/gtest.h>

#include <memory>
#include <sstream>
#include <vector>

#include "dsf/agents/tabular_sf.h"
#include "dsf/agents/test_util.h"

namespace dsf {
namespace {

using testing::State;
using testing::TinySpec;

TabularReplayConfig Config(int64_t capacity, bool prioritized) {
  TabularReplayConfig c;
  c.per_step = 1;
  c.capacity = capacity;
  c.prioritized = prioritized;
  return c;
}

// Prefix search by hand over 20 leaves (three levels: 24, 8 and the top
// 8): leaf i has mass i % 4 (so leaves 0, 4, 8, ... are empty), total
// 5 · (0 + 1 + 2 + 3) = 30. The prefix intervals of the leaves with mass:
// leaf 1 [0, 1), leaf 2 [1, 3), leaf 3 [3, 6), leaf 5 [6, 7), ..., leaf 15
// [21, 24), leaf 17 [24, 25), leaf 18 [25, 27), leaf 19 [27, 30).
TEST(WideSumTree, FindsThePrefixIntervalThatHoldsU) {
  WideSumTree tree(20);
  EXPECT_EQ(tree.Sum(), 0.0);
  for (int i = 0; i < 20; ++i) tree.Set(i, i % 4);
  EXPECT_EQ(tree.Sum(), 30.0);
  EXPECT_EQ(tree.FindPrefixSum(0.0), 1);  // leaf 0 is empty
  EXPECT_EQ(tree.FindPrefixSum(0.99), 1);
  EXPECT_EQ(tree.FindPrefixSum(1.0), 2);
  EXPECT_EQ(tree.FindPrefixSum(5.99), 3);
  EXPECT_EQ(tree.FindPrefixSum(6.0), 5);  // past empty leaf 4
  EXPECT_EQ(tree.FindPrefixSum(12.0), 9);  // [12, 13): leaf 9
  EXPECT_EQ(tree.FindPrefixSum(23.99), 15);
  EXPECT_EQ(tree.FindPrefixSum(24.0), 17);  // past empty leaf 16
  EXPECT_EQ(tree.FindPrefixSum(27.0), 19);
  // past the total (rounding): the last leaf with mass
  EXPECT_EQ(tree.FindPrefixSum(30.0), 19);
  EXPECT_EQ(tree.FindPrefixSum(99.0), 19);
  tree.Set(19, 0.0);
  EXPECT_EQ(tree.FindPrefixSum(99.0), 18);
  // Assign gives the same sums as the Set calls, bit for bit
  std::vector<double> leaves(20);
  Rng rng(5);
  WideSumTree set(20), assigned(20);
  for (int i = 0; i < 20; ++i) {
    leaves[i] = rng.Uniform();
    set.Set(i, leaves[i]);
  }
  assigned.Assign(leaves);
  EXPECT_EQ(set.Sum(), assigned.Sum());
  for (double u = 0.0; u < 12.0; u += 0.37) {
    EXPECT_EQ(set.FindPrefixSum(u), assigned.FindPrefixSum(u)) << u;
  }
}

// A million leaves (the default capacity): 7 levels; draws land in each
// leaf in proportion to its mass. Leaves 0..999,999 have mass 1 except
// leaf 123,456 with 100,000: it takes 100,000 / 1,099,999 = 9.09% of the
// draws; of 20,000 draws, 1818 ± 41 (binomial sd).
TEST(WideSumTree, SamplesAMillionLeavesInProportion) {
  const int64_t n = 1000000;
  WideSumTree tree(n);
  std::vector<double> leaves(n, 1.0);
  leaves[123456] = 100000.0;
  tree.Assign(leaves);
  EXPECT_EQ(tree.Sum(), 1099999.0);
  Rng rng(9);
  int heavy = 0;
  for (int k = 0; k < 20000; ++k) {
    heavy += tree.FindPrefixSum(rng.Uniform() * tree.Sum()) == 123456;
  }
  EXPECT_NEAR(heavy, 20000 * 100000.0 / 1099999.0, 5 * 41);
  EXPECT_EQ(tree.FindPrefixSum(0.0), 0);
  EXPECT_EQ(tree.FindPrefixSum(1099999.0), n - 1);
}

TEST(TabularReplay, SamplesInProportionToTheFlooredPriorities) {
  TabularReplay replay(Config(8, true), 1);
  const std::vector<double> phi = {0.0};
  replay.Add(0, 0, phi, 1, false, -3.0);   // |δᵀw| = 3
  replay.Add(1, 0, phi, 2, false, 0.001);  // floored to 0.01
  replay.Add(2, 0, phi, 0, false, 1.0);
  EXPECT_EQ(replay.priority(0), 3.0);
  EXPECT_EQ(replay.priority(1), 0.01);
  // P = (3, 0.01, 1) / 4.01; 40,000 draws: sd of each count ≤ 100
  Rng rng(7);
  int counts[3] = {0, 0, 0};
  for (int k = 0; k < 40000; ++k) ++counts[replay.Sample(rng)];
  EXPECT_NEAR(counts[0], 40000 * 3 / 4.01, 500);
  EXPECT_NEAR(counts[1], 40000 * 0.01 / 4.01, 50);
  EXPECT_NEAR(counts[2], 40000 * 1 / 4.01, 500);
}

TEST(TabularReplay, IsARingThatSamplesUniformlyWhenNotPrioritized) {
  TabularReplay replay(Config(2, false), 2);
  const std::vector<double> a = {1, 2}, b = {3, 4}, c = {5, 6};
  replay.Add(0, 1, a, 1, false, 0);
  replay.Add(1, 0, b, 2, true, 0);
  replay.Add(2, 1, c, 0, false, 0);  // overwrites slot 0
  EXPECT_EQ(replay.size(), 2);
  EXPECT_EQ(replay.state(0), 2);
  EXPECT_EQ(replay.phi(0)[1], 6.0);
  EXPECT_TRUE(replay.terminated(1));
  Rng rng(1);
  int zeros = 0;
  for (int k = 0; k < 10000; ++k) zeros += replay.Sample(rng) == 0;
  EXPECT_NEAR(zeros, 5000, 250);  // Binomial(10000, 1/2): sd 50
}

TEST(TabularReplay, RestoredBufferSamplesTheSame) {
  TabularReplay replay(Config(16, true), 1);
  for (int i = 0; i < 10; ++i) {
    replay.Add(i, i % 2, std::vector<double>{0.1 * i}, i + 1, i == 9, i);
  }
  std::stringstream bytes;
  ASSERT_TRUE(replay.Save(bytes).ok());
  TabularReplay restored(Config(16, true), 1);
  ASSERT_TRUE(restored.Restore(bytes).ok());
  Rng a(3), b(3);
  for (int k = 0; k < 100; ++k) EXPECT_EQ(replay.Sample(a), restored.Sample(b));
  TabularReplay other(Config(32, true), 1);
  std::stringstream again;
  ASSERT_TRUE(replay.Save(again).ok());
  EXPECT_NE(other.Restore(again).message().find("another config"),
            std::string::npos);
}

// One step with one replay, by hand: a terminal transition with φ = (1, 0)
// from ψ = 0 at α = 0.5 (w = (0.6, 0.4)). The live update gives ψ = (0.5, 0)
// with δᵀw = 0.6; the buffer holds only that transition, so the replay
// updates it again: ψ = (0.75, 0), and its priority becomes |δᵀw| =
// 0.5·0.6 = 0.3.
TEST(TabularSfLearner, ReplaysAStoredTransitionAfterEachStep) {
  TabularSfConfig config;
  config.lr = 0.5;
  config.replay = Config(4, true);
  TabularSfLearner learner(config, TinySpec(2, 2, 2, 0.9));
  learner.BeginTask(std::vector<double>{0.6, 0.4});
  Rng rng(0);
  const std::vector<double> phi = {1.0, 0.0};
  learner.Observe({State(0), 1, phi, State(1), true}, rng);
  const auto row = learner.current_policy().StateRow(0);
  EXPECT_DOUBLE_EQ(row[2], 0.75);
  EXPECT_DOUBLE_EQ(row[3], 0.0);
  ASSERT_NE(learner.replay(), nullptr);
  EXPECT_EQ(learner.replay()->size(), 1);
  EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.3);
}

// replay.reprioritize on the 3-state chain, γ = 0.9, lr 0.5, per_step 1.
// Task 1, w1 = (1, 0): the step T = 0 --right--> 1 with φ = (1, 0) moves
// ψ(0, right) from 0 to 0.5·(1, 0) = (0.5, 0); its replay to (0.75, 0),
// leaving T's priority |δᵀw1| = 0.5. Task 2, w2 = (0.3, 0.7), GPI target,
// warm start, library {task 1's policy M, B} where B (w = (0, 1)) has
// ψ_B(1, left) = (0, 0.5): the new policy starts with M's rows at state 0
// (q = 0.225 > 0) and B's at state 1 (0.35 > 0). T's TD error under it:
// a' = left at s' = 1 (0.35 against 0), δ = (1, 0) + 0.9·(0, 0.5) −
// (0.75, 0) = (0.25, 0.45), δᵀw2 = 0.39. Without the option T keeps 0.5.
TEST(TabularSfLearner, ReprioritizesTheBufferForEachNewTask) {
  const EnvSpec spec = TinySpec(3, 2, 2, 0.9);
  for (const bool reprioritize : {true, false}) {
    TabularSfConfig config;
    config.lr = 0.5;
    config.target_action = "gpi";
    config.warm_start = "gpi";
    config.replay = Config(4, true);
    config.replay.reprioritize = reprioritize;
    TabularSfLearner learner(config, spec);
    learner.UseLibrary({});
    learner.BeginTask(std::vector<double>{1.0, 0.0});
    Rng rng(0);
    const std::vector<double> phi = {1.0, 0.0};
    learner.Observe({State(0), 1, phi, State(1), false}, rng);
    EXPECT_DOUBLE_EQ(learner.current_policy().StateRow(0)[2], 0.75);
    EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.5);
    const std::unique_ptr<Policy> m = learner.FinishTask();
    std::vector<double> b(12, 0.0);
    b[(1 * 2 + 0) * 2 + 1] = 0.5;
    TabularSfPolicy member_b(3, 2, 2, {0.0, 1.0}, b);
    learner.UseLibrary(std::vector<Policy*>{m.get(), &member_b});
    learner.BeginTask(std::vector<double>{0.3, 0.7});
    SCOPED_TRACE(reprioritize);
    EXPECT_DOUBLE_EQ(learner.current_policy().StateRow(1)[1], 0.5);
    EXPECT_NEAR(learner.replay()->priority(0), reprioritize ? 0.39 : 0.5,
                1e-15);
  }
}

// A terminal transition's TD error is φ − ψ(s, a): the step 0 --right-->
// end with φ = (1, 0) under w1 = (1, 0) leaves priority 0.5 (as above);
// task 2 without a library or warm start starts from ψ = 0, so its
// priority becomes |(1, 0)ᵀ(0.3, 0.7)| = 0.3.
TEST(TabularSfLearner, ReprioritizesATerminalTransitionFromPhiAlone) {
  TabularSfConfig config;
  config.lr = 0.5;
  config.replay = Config(4, true);
  config.replay.reprioritize = true;
  TabularSfLearner learner(config, TinySpec(2, 2, 2, 0.9));
  learner.BeginTask(std::vector<double>{1.0, 0.0});
  Rng rng(0);
  const std::vector<double> phi = {1.0, 0.0};
  learner.Observe({State(0), 1, phi, State(1), true}, rng);
  EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.5);
  learner.FinishTask();
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  EXPECT_DOUBLE_EQ(learner.replay()->priority(0), 0.3);
}

// replay.sweeps = 1 on the 3-state chain (γ = 0.9, lr 0.5, own target):
// task 1 stores T1 = 0 --right--> 1 (φ = 0), then T2 = 1 --right--> end
// (φ = (1, 0)). Task 2, w2 = (0.3, 0.7), starts from ψ = 0 and replays the
// buffer newest first: T2 gives ψ(1, right) = 0.5·(1, 0) = (0.5, 0), then
// T1 bootstraps from it (a' = right, 0.15 > 0): ψ(0, right) = 0.5·0.9·
// (0.5, 0) = (0.225, 0). Oldest first T1 would have read ψ(1, ·) = 0. The
// priorities are the sweep's |δᵀw2|: T2 0.3, T1 0.45·0.3 = 0.135.
TEST(TabularSfLearner, SweepsTheBufferNewestFirstAtTheStartOfATask) {
  TabularSfConfig config;
  config.lr = 0.5;
  config.replay = Config(4, true);
  config.replay.sweeps = 1;
  TabularSfLearner learner(config, TinySpec(3, 2, 2, 0.9));
  learner.BeginTask(std::vector<double>{1.0, 0.0});
  Rng rng(0);
  const std::vector<double> none = {0.0, 0.0}, right = {1.0, 0.0};
  learner.Observe({State(0), 1, none, State(1), false}, rng);
  learner.Observe({State(1), 1, right, State(2), true}, rng);
  learner.FinishTask();
  learner.BeginTask(std::vector<double>{0.3, 0.7});
  const auto psi = learner.current_policy().psi_table();
  const std::vector<double> want = {0, 0, 0.225, 0, 0, 0, 0.5, 0, 0, 0, 0, 0};
  ASSERT_EQ(psi.size(), want.size());
  for (size_t k = 0; k < want.size(); ++k) {
    EXPECT_NEAR(psi[k], want[k], 1e-15) << k;
  }
  EXPECT_NEAR(learner.replay()->priority(0), 0.135, 1e-15);
  EXPECT_NEAR(learner.replay()->priority(1), 0.3, 1e-15);
}

TEST(TabularSfLearner, ReplayStateResumesBitForBit) {
  // two tasks on a 4-state MDP of random transitions; the second task from
  // a learner restored after the first equals the uninterrupted one
  TabularSfConfig config;
  config.replay = Config(64, true);
  config.replay.per_step = 3;
  config.replay.reprioritize = true;
  config.replay.sweeps = 1;
  const EnvSpec spec = TinySpec(4, 2, 2, 0.9);
  const auto run_task = [&](TabularSfLearner& learner, Rng& rng,
                            std::vector<double> w) {
    learner.BeginTask(w);
    for (int k = 0; k < 200; ++k) {
      const int s = rng.UniformInt(4), a = rng.UniformInt(2);
      const int s2 = rng.UniformInt(4);
      const std::vector<double> phi = {rng.Uniform(), rng.Uniform()};
      learner.Observe({State(s), a, phi, State(s2), k % 17 == 16}, rng);
    }
    const std::unique_ptr<Policy> policy = learner.FinishTask();
    const auto* table = static_cast<const TabularSfPolicy*>(policy.get());
    return std::vector<double>(table->psi_table().begin(),
                               table->psi_table().end());
  };
  TabularSfLearner first(config, spec);
  Rng rng(11);
  run_task(first, rng, {1.0, 0.0});
  std::stringstream state;
  ASSERT_TRUE(first.SaveState(state).ok());
  TabularSfLearner restored(config, spec);
  ASSERT_TRUE(restored.RestoreState(state).ok());
  Rng rng_copy = rng;
  EXPECT_EQ(run_task(first, rng, {0.3, 0.7}),
            run_task(restored, rng_copy, {0.3, 0.7}));
}

}  // namespace
}  // namespace dsf
