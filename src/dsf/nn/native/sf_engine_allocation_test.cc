// Checks that the native SF engine's update and its batch-1 ψ for acting
// allocate nothing once made (docs/design.md §10), by counting calls to the
// global operator new. A binary of its own, so the replaced operator new
// sees no other test.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include "dsf/nn/native/sf_engine.h"

#include "dsf/core/allocation_counter_test_util.h"


namespace dsf::native {
namespace {

// Allocations of `updates` updates (each followed by one acting ψ) after
// one warm-up update, at the main job's shapes (Reacher: obs 6, A 9, D 4;
// H 64, batch 64), with a GPI library of `library_size` networks; `cached`:
// its values cached for 200 replay slots, each update drawing 64 of them
// (misses, hits and duplicates) after overwriting one.
long AllocationsOfUpdates(int library_size, bool polyak, double grad_clip,
                          int updates, bool cached = false) {
  SfEngineSettings settings;
  settings.obs_dim = 6;
  settings.num_actions = 9;
  settings.feature_dim = 4;
  settings.hidden = 64;
  settings.batch_size = 64;
  settings.polyak = polyak;
  settings.grad_clip = grad_clip;
  settings.lr_decay_updates = 10;
  settings.target_every = 3;
  constexpr int kSlots = 200;
  if (cached) settings.library_cache_slots = kSlots;
  SfEngine engine(settings);
  Rng rng(1);
  engine.Reset(rng);
  std::vector<std::vector<float>> library_params(
      library_size, std::vector<float>(engine.shape().NumParams()));
  for (std::vector<float>& p : library_params) {
    InitMlp(engine.shape(), rng, p);
  }
  const std::vector<std::span<const float>> library(library_params.begin(),
                                                    library_params.end());
  const int b = 64;
  std::vector<float> obs(b * 6), next_obs(b * 6), phi(b * 4);
  std::vector<float> terminated(b, 0.0f), weights(b, 1.0f), td_abs(b);
  std::vector<int64_t> action(b);
  for (float& x : obs) x = static_cast<float>(rng.Uniform(-1, 1));
  for (float& x : next_obs) x = static_cast<float>(rng.Uniform(-1, 1));
  for (float& x : phi) x = static_cast<float>(rng.Uniform(-1, 1));
  for (int r = 0; r < b; ++r) action[r] = r % 9;
  terminated[5] = 1.0f;
  std::vector<int64_t> slot(b);
  auto draw_slots = [&] {
    for (int64_t& x : slot) x = rng.UniformInt(kSlots);
  };
  draw_slots();
  const SfBatch batch{obs,        action,  phi,
                      next_obs,   terminated, weights,
                      cached ? std::span<const int64_t>(slot)
                             : std::span<const int64_t>()};
  const std::vector<float> w = {0.1f, 0.2f, 0.3f, 0.4f};
  std::vector<float> psi(9 * 4);
  engine.Update(batch, w, library, td_abs);
  engine.Psi(std::span<const float>(obs).first(6), psi);

  const long before = testing::heap_allocations.load();
  for (int k = 0; k < updates; ++k) {
    if (cached) {
      engine.InvalidateLibraryCacheSlot(k % kSlots);
      draw_slots();
    }
    engine.Update(batch, w, library, td_abs);
    engine.Psi(std::span<const float>(obs).subspan(6 * (k % b), 6), psi);
  }
  return testing::heap_allocations.load() - before;
}

TEST(SfEngineHotPath, UpdateAndActingAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates(0, false, 0.0, 50), 0);
}

TEST(SfEngineHotPath, GpiTargetPolyakAndClippingAllocateNothing) {
  EXPECT_EQ(AllocationsOfUpdates(3, true, 0.5, 50), 0);
}

TEST(SfEngineHotPath, CachedGpiTargetAllocatesNothing) {
  EXPECT_EQ(AllocationsOfUpdates(3, false, 0.0, 50, /*cached=*/true), 0);
}

}  // namespace
}  // namespace dsf::native
