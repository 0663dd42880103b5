// Checks that ReplayBuffer::Add, Sample and UpdatePriorities allocate
// nothing once warmed up, by counting calls to the global operator new. A
// binary of its own, so the replaced operator new sees no other test.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "dsf/agents/replay_buffer.h"

#include "dsf/core/allocation_counter_test_util.h"


namespace dsf {
namespace {

// Allocations made by `steps` Add + Sample (+ UpdatePriorities) steps after
// one warm-up Sample, at Reacher's shapes (obs 6, D 4, batch 256).
long AllocationsOfSteps(bool prioritized, int steps) {
  ReplayConfig config;
  config.capacity = 1000;  // small, so the ring wraps
  config.prioritized = prioritized;
  ReplayBuffer buffer(config, 6, 4);
  const std::vector<float> obs(6, 0.5f), next_obs(6, -0.5f);
  const std::vector<double> phi(4, 0.25);
  std::vector<float> priorities(256, 0.0f);
  ReplayBuffer::Batch batch;
  Rng rng(1);
  buffer.Add(obs, 0, phi, next_obs, false);
  buffer.Sample(256, rng, &batch);

  const long before = testing::heap_allocations.load();
  for (int step = 0; step < steps; ++step) {
    buffer.Add(obs, step % 9, phi, next_obs, step % 50 == 0);
    buffer.Sample(256, rng, &batch);
    if (prioritized) {
      for (int k = 0; k < 256; ++k) priorities[k] = 0.01f * (k % 17);
      buffer.UpdatePriorities(batch.indices, priorities);
    }
  }
  return testing::heap_allocations.load() - before;
}

TEST(ReplayBufferHotPath, UniformAddAndSampleAllocateNothing) {
  EXPECT_EQ(AllocationsOfSteps(false, 3000), 0);
}

TEST(ReplayBufferHotPath, PrioritizedAddSampleAndUpdateAllocateNothing) {
  EXPECT_EQ(AllocationsOfSteps(true, 3000), 0);
}

}  // namespace
}  // namespace dsf
