// Hopper::Step and Swimmer::Step do not allocate (their headers' contract):
// this binary replaces the global operator new with one that counts.
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <vector>

#include "dsf/envs/mujoco/hopper.h"
#include "dsf/envs/mujoco/swimmer.h"

namespace {

// Allocations through operator new since the program started (test
// instrumentation; nothing else in this binary writes it).
long allocations = 0;

}  // namespace

void* operator new(std::size_t n) {
  ++allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace dsf {
namespace {

// Allocations made by `steps` steps after a Reset (and one warm-up step
// that sizes the TimeStep's vectors).
long AllocationsOfSteps(Environment& env, int steps) {
  Rng rng(1), actions(2);
  TimeStep ts;
  env.Reset(rng, &ts);
  env.Step(0, &ts);
  const long before = allocations;
  for (int t = 0; t < steps && !ts.terminated && !ts.truncated; ++t) {
    env.Step(actions.UniformInt(env.Spec().num_actions), &ts);
  }
  return allocations - before;
}

TEST(MujocoLocomotion, HopperStepDoesNotAllocate) {
  auto env = Hopper::Make(HopperConfig{});
  ASSERT_TRUE(env.ok()) << env.status().message();
  EXPECT_EQ(AllocationsOfSteps(**env, 100), 0);
}

TEST(MujocoLocomotion, SwimmerStepDoesNotAllocate) {
  auto env = Swimmer::Make(SwimmerConfig{});
  ASSERT_TRUE(env.ok()) << env.status().message();
  EXPECT_EQ(AllocationsOfSteps(**env, 100), 0);
}

TEST(MujocoLocomotion, TheCounterSeesAnAllocation) {
  const long before = allocations;
  auto* x = new std::vector<double>(8);
  delete x;
  EXPECT_GE(allocations - before, 2);
}

}  // namespace
}  // namespace dsf
