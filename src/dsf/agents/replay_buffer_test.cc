#include "dsf/agents/replay_buffer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

namespace dsf {
namespace {

ReplayConfig Config(int64_t capacity, bool prioritized, double alpha = 0.6,
                    double beta = 0.4) {
  ReplayConfig config;
  config.capacity = capacity;
  config.prioritized = prioritized;
  config.alpha = alpha;
  config.beta = beta;
  return config;
}

// Transition k: obs (k, −k), action k % 3, φ (k/2), next_obs (k + 1, 0),
// terminated when k is odd.
void AddNumbered(ReplayBuffer& buffer, int k) {
  const std::vector<float> obs = {static_cast<float>(k),
                                  static_cast<float>(-k)};
  const std::vector<double> phi = {k / 2.0};
  const std::vector<float> next_obs = {static_cast<float>(k + 1), 0.0f};
  buffer.Add(obs, k % 3, phi, next_obs, k % 2 == 1);
}

Status Validate(ReplayConfig config) {
  return ValidateFields([&](FieldVisitor& v) { config.Fields(v); });
}

TEST(ReplayConfig, DefaultsAreValidAndRangesAreEnforced) {
  EXPECT_TRUE(Validate(ReplayConfig()).ok());
  ReplayConfig config;
  config.capacity = 0;
  EXPECT_FALSE(Validate(config).ok());
  config = ReplayConfig();
  config.alpha = 1.5;
  EXPECT_FALSE(Validate(config).ok());
  config = ReplayConfig();
  config.beta = -0.1;
  EXPECT_FALSE(Validate(config).ok());
  config = ReplayConfig();
  config.eps = 0.0;
  EXPECT_FALSE(Validate(config).ok());
}

TEST(ReplayBuffer, RingOverwritesTheOldestSlotFirst) {
  ReplayBuffer buffer(Config(3, false), 2, 1);
  for (int k = 0; k < 5; ++k) AddNumbered(buffer, k);
  // transitions 3 and 4 replaced 0 and 1; slot 2 still holds 2
  EXPECT_EQ(buffer.size(), 3);
  EXPECT_EQ(buffer.next_slot(), 2);
  const int expected[3] = {3, 4, 2};
  for (int i = 0; i < 3; ++i) {
    const int k = expected[i];
    EXPECT_EQ(buffer.obs(i)[0], static_cast<float>(k));
    EXPECT_EQ(buffer.obs(i)[1], static_cast<float>(-k));
    EXPECT_EQ(buffer.action(i), k % 3);
    EXPECT_EQ(buffer.phi(i)[0], static_cast<float>(k / 2.0));
    EXPECT_EQ(buffer.next_obs(i)[0], static_cast<float>(k + 1));
    EXPECT_EQ(buffer.terminated(i), k % 2 == 1);
  }
  AddNumbered(buffer, 5);
  EXPECT_EQ(buffer.obs(2)[0], 5.0f);
  EXPECT_EQ(buffer.next_slot(), 0);
}

TEST(ReplayBuffer, SampleCopiesTheRowsOfTheDrawnSlots) {
  ReplayBuffer buffer(Config(8, false), 2, 1);
  for (int k = 0; k < 5; ++k) AddNumbered(buffer, k);
  Rng rng(3);
  ReplayBuffer::Batch batch;
  buffer.Sample(16, rng, &batch);
  ASSERT_EQ(batch.size, 16);
  for (int j = 0; j < 16; ++j) {
    const int k = static_cast<int>(batch.indices[j]);
    ASSERT_GE(k, 0);
    ASSERT_LT(k, 5);
    EXPECT_EQ(batch.obs[2 * j], static_cast<float>(k));
    EXPECT_EQ(batch.obs[2 * j + 1], static_cast<float>(-k));
    EXPECT_EQ(batch.action[j], k % 3);
    EXPECT_EQ(batch.phi[j], static_cast<float>(k / 2.0));
    EXPECT_EQ(batch.next_obs[2 * j], static_cast<float>(k + 1));
    EXPECT_EQ(batch.terminated[j], k % 2 == 1 ? 1.0f : 0.0f);
    EXPECT_EQ(batch.weights[j], 1.0f);
  }
}

TEST(ReplayBuffer, UniformSamplingHitsEverySlotEquallyOften) {
  // 10 of 16 slots filled; 200,000 draws
  ReplayBuffer buffer(Config(16, false), 2, 1);
  for (int k = 0; k < 10; ++k) AddNumbered(buffer, k);
  Rng rng(7);
  ReplayBuffer::Batch batch;
  std::vector<double> counts(16, 0.0);
  const int draws = 200000;
  for (int r = 0; r < draws / 100; ++r) {
    buffer.Sample(100, rng, &batch);
    for (int64_t i : batch.indices) counts[i] += 1.0;
  }
  // Pearson χ² with 9 degrees of freedom: P(χ² > 27.9) = 0.001
  double chi2 = 0.0;
  const double expected = draws / 10.0;
  for (int i = 0; i < 10; ++i) {
    chi2 += (counts[i] - expected) * (counts[i] - expected) / expected;
  }
  EXPECT_LT(chi2, 27.9);
  for (int i = 10; i < 16; ++i) EXPECT_EQ(counts[i], 0.0) << i;
}

// Priorities 1, 2, 3, 4 (minus ε, so p + ε is exact up to rounding).
ReplayBuffer PrioritizedOneToFour(double alpha, double beta) {
  ReplayBuffer buffer(Config(4, true, alpha, beta), 2, 1);
  for (int k = 0; k < 4; ++k) AddNumbered(buffer, k);
  const std::vector<int64_t> indices = {0, 1, 2, 3};
  const float eps = 1e-6f;
  const std::vector<float> priorities = {1.0f - eps, 2.0f - eps, 3.0f - eps,
                                         4.0f - eps};
  buffer.UpdatePriorities(indices, priorities);
  return buffer;
}

TEST(ReplayBuffer, PrioritizedSamplingIsProportionalToPriorityPowerAlpha) {
  const int draws = 200000;
  for (int batch_size : {1, 64}) {
    // α = 1: P = 0.1, 0.2, 0.3, 0.4
    ReplayBuffer buffer = PrioritizedOneToFour(1.0, 0.4);
    Rng rng(11);
    ReplayBuffer::Batch batch;
    std::vector<double> counts(4, 0.0);
    for (int r = 0; r < draws / batch_size; ++r) {
      buffer.Sample(batch_size, rng, &batch);
      for (int64_t i : batch.indices) counts[i] += 1.0;
    }
    const int n = (draws / batch_size) * batch_size;
    for (int i = 0; i < 4; ++i) {
      const double p = 0.1 * (i + 1);
      // 4 binomial standard deviations
      const double tol = 4.0 * std::sqrt(p * (1.0 - p) / n);
      EXPECT_NEAR(counts[i] / n, p, tol)
          << "slot " << i << " batch " << batch_size;
    }
  }
  // α = 0.5: P ∝ √i = 1, 1.414, 1.732, 2 over 6.146
  ReplayBuffer buffer = PrioritizedOneToFour(0.5, 0.4);
  Rng rng(12);
  ReplayBuffer::Batch batch;
  std::vector<double> counts(4, 0.0);
  for (int r = 0; r < draws / 50; ++r) {
    buffer.Sample(50, rng, &batch);
    for (int64_t i : batch.indices) counts[i] += 1.0;
  }
  const double norm = 1.0 + std::sqrt(2.0) + std::sqrt(3.0) + 2.0;
  for (int i = 0; i < 4; ++i) {
    const double p = std::sqrt(i + 1.0) / norm;
    EXPECT_NEAR(counts[i] / draws, p, 4.0 * std::sqrt(p * (1 - p) / draws));
  }
}

TEST(ReplayBuffer, ImportanceWeightsAreNormalizedByTheLargest) {
  // N = 4, P(i) = i/10, β = 0.4: (4·P(i))^−β / (4·0.1)^−β = i^−0.4
  ReplayBuffer buffer = PrioritizedOneToFour(1.0, 0.4);
  Rng rng(5);
  ReplayBuffer::Batch batch;
  buffer.Sample(256, rng, &batch);
  const double expected[4] = {1.0, 0.757858283, 0.644394015, 0.574349177};
  std::vector<bool> seen(4, false);
  for (int j = 0; j < 256; ++j) {
    const int i = static_cast<int>(batch.indices[j]);
    seen[i] = true;
    EXPECT_NEAR(batch.weights[j], expected[i], 1e-6) << "slot " << i;
  }
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(seen[i]) << i;
}

TEST(ReplayBuffer, SumTreeTotalFollowsUpdatesAndNewTransitions) {
  ReplayBuffer buffer(Config(5, true, 0.5), 2, 1);
  // before any update every transition has priority 1
  for (int k = 0; k < 3; ++k) AddNumbered(buffer, k);
  EXPECT_DOUBLE_EQ(buffer.total_priority(), 3.0);
  // p = |δ| + ε, stored as p^α: 4 → 2, 9 → 3
  const std::vector<int64_t> indices = {0, 2};
  const std::vector<float> priorities = {4.0f, 9.0f};
  buffer.UpdatePriorities(indices, priorities);
  EXPECT_NEAR(buffer.priority(0), 2.0, 1e-6);
  EXPECT_DOUBLE_EQ(buffer.priority(1), 1.0);
  EXPECT_NEAR(buffer.priority(2), 3.0, 1e-6);
  EXPECT_NEAR(buffer.total_priority(), 6.0, 1e-6);
  // new transitions enter at the largest priority so far, 9 + ε
  AddNumbered(buffer, 3);
  EXPECT_NEAR(buffer.priority(3), 3.0, 1e-6);
  EXPECT_NEAR(buffer.total_priority(), 9.0, 1e-6);
  // overwrite slots 0 and 1 after filling slot 4
  AddNumbered(buffer, 4);
  AddNumbered(buffer, 5);
  AddNumbered(buffer, 6);
  EXPECT_NEAR(buffer.total_priority(), 15.0, 1e-5);
  // lowering a priority lowers the total exactly by the difference
  buffer.UpdatePriorities(std::vector<int64_t>{4}, std::vector<float>{0.0f});
  EXPECT_NEAR(buffer.total_priority(), 12.0 + std::sqrt(1e-6), 1e-5);
}

TEST(PriorityTree, SumsMinsAndPrefixSearch) {
  PriorityTree tree(5);  // 8 leaves inside
  EXPECT_EQ(tree.Sum(), 0.0);
  EXPECT_TRUE(std::isinf(tree.Min()));
  const double values[5] = {0.5, 1.5, 2.0, 0.25, 0.75};
  for (int i = 0; i < 5; ++i) tree.Set(i, values[i]);
  EXPECT_DOUBLE_EQ(tree.Sum(), 5.0);
  EXPECT_DOUBLE_EQ(tree.Min(), 0.25);
  // prefix sums 0.5, 2, 4, 4.25, 5
  EXPECT_EQ(tree.FindPrefixSum(0.0), 0);
  EXPECT_EQ(tree.FindPrefixSum(0.49), 0);
  EXPECT_EQ(tree.FindPrefixSum(0.5), 1);
  EXPECT_EQ(tree.FindPrefixSum(3.99), 2);
  EXPECT_EQ(tree.FindPrefixSum(4.1), 3);
  EXPECT_EQ(tree.FindPrefixSum(4.9), 4);
  // past the total: the last non-empty leaf
  EXPECT_EQ(tree.FindPrefixSum(5.0), 4);
  EXPECT_EQ(tree.FindPrefixSum(7.0), 4);
  tree.Set(3, 3.0);
  EXPECT_DOUBLE_EQ(tree.Sum(), 7.75);
  EXPECT_DOUBLE_EQ(tree.Min(), 0.5);
  // rebuilt from the leaves: the same root bits
  PriorityTree rebuilt(5);
  rebuilt.Assign(tree.Leaves(5));
  EXPECT_EQ(rebuilt.Sum(), tree.Sum());
  EXPECT_EQ(rebuilt.Min(), tree.Min());
}

void ExpectBatchesEqual(const ReplayBuffer::Batch& a,
                        const ReplayBuffer::Batch& b) {
  EXPECT_EQ(a.size, b.size);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.action, b.action);
  EXPECT_EQ(a.phi, b.phi);
  EXPECT_EQ(a.next_obs, b.next_obs);
  EXPECT_EQ(a.terminated, b.terminated);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.weights, b.weights);
}

// Adds, samples and sets priorities |obs| / 7 for `steps` steps.
void RunSteps(ReplayBuffer& buffer, Rng& rng, int first, int steps,
              std::vector<ReplayBuffer::Batch>* batches) {
  ReplayBuffer::Batch batch;
  for (int k = first; k < first + steps; ++k) {
    AddNumbered(buffer, k);
    buffer.Sample(4, rng, &batch);
    if (buffer.prioritized()) {
      std::vector<float> priorities;
      for (int j = 0; j < 4; ++j) {
        priorities.push_back(std::fmod(batch.obs[2 * j] * 0.37f, 1.3f));
      }
      buffer.UpdatePriorities(batch.indices, priorities);
    }
    batches->push_back(batch);
  }
}

TEST(ReplayBuffer, SaveRestoreContinuesIdentically) {
  for (bool prioritized : {false, true}) {
    // capacity 13 so the ring wraps before and after the checkpoint
    ReplayBuffer original(Config(13, prioritized), 2, 1);
    Rng rng(21);
    std::vector<ReplayBuffer::Batch> ignored;
    RunSteps(original, rng, 0, 30, &ignored);
    std::stringstream stream;
    ASSERT_TRUE(original.Save(stream).ok());
    const std::string saved = stream.str();

    ReplayBuffer restored(Config(13, prioritized), 2, 1);
    AddNumbered(restored, 99);  // replaced by Restore
    std::istringstream in(saved);
    ASSERT_TRUE(restored.Restore(in).ok());
    EXPECT_EQ(restored.size(), original.size());
    EXPECT_EQ(restored.next_slot(), original.next_slot());
    if (prioritized) {
      EXPECT_EQ(restored.total_priority(), original.total_priority());
    }

    // the same calls give the same batches, bit for bit
    Rng rng_a(5), rng_b(5);
    std::vector<ReplayBuffer::Batch> a, b;
    RunSteps(original, rng_a, 30, 25, &a);
    RunSteps(restored, rng_b, 30, 25, &b);
    ASSERT_EQ(a.size(), b.size());
    for (size_t t = 0; t < a.size(); ++t) ExpectBatchesEqual(a[t], b[t]);
    std::stringstream sa, sb;
    ASSERT_TRUE(original.Save(sa).ok());
    ASSERT_TRUE(restored.Save(sb).ok());
    EXPECT_EQ(sa.str(), sb.str()) << "prioritized " << prioritized;
  }
}

TEST(ReplayBuffer, RestoreRejectsBadStreamsAndLeavesTheBufferEmpty) {
  ReplayBuffer source(Config(6, true), 2, 1);
  for (int k = 0; k < 4; ++k) AddNumbered(source, k);
  std::stringstream stream;
  ASSERT_TRUE(source.Save(stream).ok());
  const std::string saved = stream.str();

  const auto restore = [](ReplayBuffer& buffer, const std::string& bytes) {
    if (buffer.obs_dim() == 2) AddNumbered(buffer, 1);
    std::istringstream in(bytes);
    Status status = buffer.Restore(in);
    EXPECT_EQ(buffer.size(), 0);
    return status;
  };
  ReplayBuffer same(Config(6, true), 2, 1);
  // bad magic
  std::string bad = saved;
  bad[0] = 'X';
  EXPECT_NE(restore(same, bad).message().find("bad magic"), std::string::npos);
  // truncated
  EXPECT_NE(restore(same, saved.substr(0, saved.size() - 3))
                .message()
                .find("truncated"),
            std::string::npos);
  // a different config or shape
  ReplayBuffer other_capacity(Config(7, true), 2, 1);
  EXPECT_NE(restore(other_capacity, saved).message().find("capacity = 6"),
            std::string::npos);
  ReplayBuffer uniform(Config(6, false), 2, 1);
  EXPECT_NE(restore(uniform, saved).message().find("prioritized"),
            std::string::npos);
  ReplayBuffer other_alpha(Config(6, true, 0.5), 2, 1);
  EXPECT_NE(restore(other_alpha, saved).message().find("alpha = 0.6"),
            std::string::npos);
  ReplayBuffer other_obs(Config(6, true), 3, 1);
  EXPECT_NE(restore(other_obs, saved).message().find("obs_dim"),
            std::string::npos);
  // β may differ
  ReplayBuffer other_beta(Config(6, true, 0.6, 1.0), 2, 1);
  std::istringstream in(saved);
  EXPECT_TRUE(other_beta.Restore(in).ok());
  EXPECT_EQ(other_beta.size(), 4);
}

TEST(ReplayBuffer, ClearEmptiesAndResetsPriorities) {
  ReplayBuffer buffer(Config(4, true, 1.0), 2, 1);
  for (int k = 0; k < 3; ++k) AddNumbered(buffer, k);
  buffer.UpdatePriorities(std::vector<int64_t>{0}, std::vector<float>{5.0f});
  buffer.Clear();
  EXPECT_EQ(buffer.size(), 0);
  EXPECT_EQ(buffer.next_slot(), 0);
  EXPECT_EQ(buffer.total_priority(), 0.0);
  AddNumbered(buffer, 0);
  EXPECT_DOUBLE_EQ(buffer.priority(0), 1.0);
}

}  // namespace
}  // namespace dsf
