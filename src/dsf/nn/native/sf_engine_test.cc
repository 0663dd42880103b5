#include "dsf/nn/native/sf_engine.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/threads.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseAbsolute;
using testing::ExpectCloseRelative;
using testing::ExpectParametersClose;
using testing::RandomVector;
using testing::TorchSfNetwork;
using testing::View;

class SfEngineTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

// D = 6: the head's rows go four at a time and then one by one
// (kernels.h DotRows, CombineRows).
constexpr int kB = 32, kO = 6, kA = 5, kD = 6;

SfEngineSettings Settings(int hidden_layers = 2) {
  SfEngineSettings s;
  s.obs_dim = kO;
  s.num_actions = kA;
  s.feature_dim = kD;
  s.hidden = 16;
  s.hidden_layers = hidden_layers;
  s.batch_size = kB;
  s.gamma = 0.9;
  return s;
}

// A random minibatch: some terminal transitions, unequal importance
// weights, φ large enough that some |δ| exceed the Huber threshold.
struct Batch {
  explicit Batch(Rng& rng)
      : obs(RandomVector(rng, kB * kO, -2.0, 2.0)),
        phi(RandomVector(rng, kB * kD, -2.0, 2.0)),
        next_obs(RandomVector(rng, kB * kO, -2.0, 2.0)),
        weights(RandomVector(rng, kB, 0.5, 1.5)) {
    for (int r = 0; r < kB; ++r) {
      action.push_back(rng.UniformInt(kA));
      terminated.push_back(r % 7 == 3 ? 1.0f : 0.0f);
    }
  }
  SfBatch View() const {
    return {obs, action, phi, next_obs, terminated, weights};
  }
  std::vector<float> obs;
  std::vector<int64_t> action;
  std::vector<float> phi;
  std::vector<float> next_obs;
  std::vector<float> terminated;
  std::vector<float> weights;
};

// ψ(s', ·)ᵀw [B, A] with the output layer scalarized first, as
// ScalarizedPsi of agents/sfdqn.cc.
torch::Tensor TorchScalarizedPsi(SfNetwork& net, const torch::Tensor& obs,
                                 const torch::Tensor& w) {
  const std::vector<torch::Tensor> p = net->parameters();
  const size_t layers = p.size() / 2;
  torch::Tensor h = obs;
  for (size_t l = 0; l + 1 < layers; ++l) {
    h = torch::addmm(p[2 * l + 1], h, p[2 * l].t()).relu_();
  }
  const torch::Tensor w_weight =
      torch::matmul(w.view({1, 1, kD}), p[2 * layers - 2].view({kA, kD, -1}))
          .squeeze(1);  // [A, H]
  const torch::Tensor w_bias = p[2 * layers - 1].view({kA, kD}).mv(w);  // [A]
  return torch::addmm(w_bias, h, w_weight.t());  // [B, A]
}

torch::Tensor Gather(const torch::Tensor& psi, const torch::Tensor& action) {
  return psi.gather(1, action.view({kB, 1, 1}).expand({kB, 1, kD})).squeeze(1);
}

struct TorchResult {
  torch::Tensor next_action;  // [B]
  torch::Tensor y;            // [B, D]
  torch::Tensor loss;         // []
  torch::Tensor td_abs;       // [B]
};

// SfdqnLearner::Update's target and loss (agents/sfdqn.cc: SfTargetAction,
// SfTdTarget, SfTdLoss) in libtorch, then backward into online's grads.
TorchResult TorchUpdate(SfNetwork& online, SfNetwork& target,
                        std::vector<SfNetwork>& library, const Batch& batch,
                        const std::vector<float>& w, double gamma,
                        double huber) {
  const torch::Tensor obs = View(batch.obs, {kB, kO});
  const torch::Tensor next_obs = View(batch.next_obs, {kB, kO});
  const torch::Tensor phi = View(batch.phi, {kB, kD});
  const torch::Tensor terminated = View(batch.terminated, {kB});
  const torch::Tensor weights = View(batch.weights, {kB});
  const torch::Tensor action = torch::from_blob(
      const_cast<int64_t*>(batch.action.data()), {kB}, torch::kInt64);
  const torch::Tensor wt = View(w, {kD});
  TorchResult out;
  {
    torch::NoGradGuard no_grad;
    torch::Tensor q = TorchScalarizedPsi(online, next_obs, wt);
    for (SfNetwork& net : library) {
      q = torch::maximum(q, TorchScalarizedPsi(net, next_obs, wt));
    }
    out.next_action = q.argmax(1);
    const torch::Tensor next_psi =
        Gather(target->forward(next_obs), out.next_action);
    const torch::Tensor discount = (1.0 - terminated).mul_(gamma).unsqueeze(1);
    out.y = torch::addcmul(phi, next_psi, discount);
  }
  const torch::Tensor psi = Gather(online->forward(obs), action);
  const torch::Tensor delta = psi - out.y;
  const torch::Tensor per_feature =
      huber > 0.0 ? torch::huber_loss(psi, out.y, at::Reduction::None, huber)
                  : 0.5 * delta.square();
  out.loss = (per_feature.sum(1) * weights).mean();
  out.td_abs = delta.detach().abs().sum(1);
  for (torch::Tensor& p : online->parameters())
    p.mutable_grad() = torch::Tensor();
  out.loss.backward();
  return out;
}

// Native and libtorch agree on a', y, the loss, td_abs and the gradient of
// every online parameter, for the own and the GPI target action, with and
// without the Huber threshold, at several depths.
TEST_F(SfEngineTest, GradientEqualsLibtorchAutograd) {
  for (int layers : {1, 2, 3}) {
    for (double huber : {1.0, 0.0}) {
      for (int library_size : {0, 2}) {
        SCOPED_TRACE(::testing::Message()
                     << layers << " hidden layers, huber " << huber << ", "
                     << library_size << " library networks");
        SfEngineSettings settings = Settings(layers);
        settings.huber = huber;
        SfEngine engine(settings);
        Rng rng(100 * layers + library_size);
        engine.Reset(rng);
        // a target network apart from the online one
        InitMlp(engine.shape(), rng, engine.target());
        std::vector<std::vector<float>> library_params;
        for (int k = 0; k < library_size; ++k) {
          library_params.emplace_back(engine.shape().NumParams());
          InitMlp(engine.shape(), rng, library_params.back());
        }
        std::vector<std::span<const float>> library(library_params.begin(),
                                                    library_params.end());
        const Batch batch(rng);
        const std::vector<float> w = RandomVector(rng, kD, 0.0, 1.0);
        std::vector<float> td_abs(kB);
        const float loss =
            engine.ComputeGradient(batch.View(), w, library, td_abs);

        SfNetwork online = TorchSfNetwork(engine.shape(), kA, engine.online());
        SfNetwork target = TorchSfNetwork(engine.shape(), kA, engine.target());
        std::vector<SfNetwork> torch_library;
        for (const std::vector<float>& p : library_params) {
          torch_library.push_back(TorchSfNetwork(engine.shape(), kA, p));
        }
        const TorchResult ref = TorchUpdate(online, target, torch_library,
                                            batch, w, settings.gamma, huber);

        for (int r = 0; r < kB; ++r) {
          EXPECT_EQ(engine.next_action()[r], ref.next_action[r].item<int64_t>())
              << "a' of sample " << r;
        }
        ExpectCloseRelative("y [B, D]", engine.td_target(), ref.y, 1e-5);
        EXPECT_NEAR(loss, ref.loss.item<float>(),
                    1e-5 * std::fabs(ref.loss.item<float>()))
            << "loss";
        ExpectCloseRelative("td_abs [B]", td_abs, ref.td_abs, 1e-5);
        ExpectParametersClose(engine.shape(), engine.grad(), *online,
                              /*grads=*/true, 1e-5, /*relative=*/true);
      }
    }
  }
}

// Given the same gradient, Step and SfdqnLearner's OptimizerStep
// (agents/deep_training.cc: clip_grad_norm_, the scheduled step size,
// torch::optim::Adam, the target update) leave the same online and target
// parameters, update after update.
TEST_F(SfEngineTest, StepsEqualLibtorchOptimizerSteps) {
  struct Case {
    const char* name;
    double grad_clip;
    int64_t lr_decay_updates;
    bool polyak;
  };
  for (const Case& c : {Case{"hard copies every 2", 0.0, 0, false},
                        Case{"clipped, lr schedule", 0.05, 3, false},
                        Case{"polyak", 0.0, 0, true}}) {
    SCOPED_TRACE(c.name);
    SfEngineSettings settings = Settings();
    settings.grad_clip = c.grad_clip;
    settings.lr_decay_updates = c.lr_decay_updates;
    settings.polyak = c.polyak;
    settings.polyak_rate = 0.1;
    settings.target_every = 2;
    SfEngine engine(settings);
    Rng rng(7);
    engine.Reset(rng);
    SfNetwork online = TorchSfNetwork(engine.shape(), kA, engine.online());
    SfNetwork target = TorchSfNetwork(engine.shape(), kA, engine.target());
    for (torch::Tensor& p : target->parameters()) p.set_requires_grad(false);
    torch::optim::Adam adam(online->parameters(),
                            torch::optim::AdamOptions(settings.lr));
    std::vector<SfNetwork> no_library;
    const std::vector<float> w = {0.2f, 0.3f, 0.1f, 0.1f, 0.1f, 0.2f};
    std::vector<float> td_abs(kB);
    for (int update = 0; update < 4; ++update) {
      SCOPED_TRACE(::testing::Message() << "update " << update + 1);
      const Batch batch(rng);
      engine.ComputeGradient(batch.View(), w, {}, td_abs);
      TorchUpdate(online, target, no_library, batch, w, settings.gamma,
                  settings.huber);
      ExpectParametersClose(engine.shape(), engine.grad(), *online, true, 1e-5,
                            true);
      // the same gradient on both sides
      const std::vector<float> g = testing::Flatten(online->parameters(), true);
      std::copy(g.begin(), g.end(), engine.grad().begin());

      if (c.grad_clip > 0.0) {
        torch::nn::utils::clip_grad_norm_(online->parameters(), c.grad_clip);
      }
      if (c.lr_decay_updates > 0) {
        const double lr = LinearDecayLr(settings.lr, settings.lr_end,
                                        c.lr_decay_updates, update);
        for (auto& group : adam.param_groups()) {
          static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
        }
      }
      adam.step();
      {
        torch::NoGradGuard no_grad;
        std::vector<torch::Tensor> tp = target->parameters();
        const std::vector<torch::Tensor> op = online->parameters();
        for (size_t i = 0; i < tp.size(); ++i) {
          if (c.polyak) {
            tp[i]
                .mul_(1.0 - settings.polyak_rate)
                .add_(op[i], settings.polyak_rate);
          } else if ((update + 1) % settings.target_every == 0) {
            tp[i].copy_(op[i]);
          }
        }
      }
      engine.Step();
      EXPECT_EQ(engine.updates(), update + 1);
      ExpectParametersClose(engine.shape(), engine.online(), *online, false,
                            1e-6, false);
      ExpectParametersClose(engine.shape(), engine.target(), *target, false,
                            1e-6, false);
    }
  }
}

TEST_F(SfEngineTest, ResetStartsATaskFromTheRng) {
  SfEngine a(Settings()), b(Settings());
  Rng r1(3), r2(3);
  a.Reset(r1);
  b.Reset(r2);
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), b.online().begin()));
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), a.target().begin()));
  Rng rng(4);
  const Batch batch(rng);
  std::vector<float> td_abs(kB);
  const std::vector<float> w = {1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  a.Update(batch.View(), w, {}, td_abs);
  EXPECT_EQ(a.updates(), 1);
  EXPECT_EQ(a.adam().step, 1);
  Rng r3(3);
  a.Reset(r3);
  EXPECT_EQ(a.updates(), 0);
  EXPECT_EQ(a.adam().step, 0);
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), b.online().begin()));
}

TEST_F(SfEngineTest, PsiOfOneObservationEqualsLibtorch) {
  SfEngine engine(Settings());
  Rng rng(5);
  engine.Reset(rng);
  const std::vector<float> obs = RandomVector(rng, kO);
  std::vector<float> psi(kA * kD);
  engine.Psi(obs, psi);
  SfNetwork net = TorchSfNetwork(engine.shape(), kA, engine.online());
  torch::NoGradGuard no_grad;
  ExpectCloseRelative("psi [A, D]", psi, net->forward(View(obs, {1, kO})),
                      1e-5);
}

// Hand-computed: κ = 1, B = 2, D = 2, weights 1 and 3.
// A replay pool of `slots` transitions for the library cache tests.
struct Pool {
  Pool(const SfEngineSettings& s, int slots, Rng& rng) : settings(s) {
    for (int k = 0; k < slots; ++k) Write(k, rng);
  }
  // A fresh transition in slot k (the ring overwriting it).
  void Write(int k, Rng& rng) {
    const int o = settings.obs_dim, d = settings.feature_dim;
    if (action.size() <= size_t(k)) {
      obs.resize(size_t(k + 1) * o);
      next_obs.resize(size_t(k + 1) * o);
      phi.resize(size_t(k + 1) * d);
      action.resize(k + 1);
      terminated.resize(k + 1);
    }
    for (int i = 0; i < o; ++i) {
      obs[k * o + i] = float(rng.Uniform(-2, 2));
      next_obs[k * o + i] = float(rng.Uniform(-2, 2));
    }
    for (int i = 0; i < d; ++i) phi[k * d + i] = float(rng.Uniform(-2, 2));
    action[k] = rng.UniformInt(settings.num_actions);
    terminated[k] = rng.Bernoulli(0.1) ? 1.0f : 0.0f;
  }
  // B slots drawn uniformly with replacement, gathered into the batch.
  void Sample(Rng& rng) {
    const int b = settings.batch_size, o = settings.obs_dim;
    const int d = settings.feature_dim;
    const int n = static_cast<int>(action.size());
    b_obs.resize(size_t(b) * o);
    b_next.resize(size_t(b) * o);
    b_phi.resize(size_t(b) * d);
    b_action.resize(b);
    b_term.resize(b);
    b_weights.assign(b, 1.0f);
    b_slot.resize(b);
    for (int r = 0; r < b; ++r) {
      const int k = rng.UniformInt(n);
      b_slot[r] = k;
      std::copy_n(obs.begin() + k * o, o, b_obs.begin() + r * o);
      std::copy_n(next_obs.begin() + k * o, o, b_next.begin() + r * o);
      std::copy_n(phi.begin() + k * d, d, b_phi.begin() + r * d);
      b_action[r] = action[k];
      b_term[r] = terminated[k];
      b_weights[r] = 0.5f + float(k % 3) * 0.25f;
    }
  }
  SfBatch View(bool with_slots) const {
    return {b_obs,  b_action,  b_phi,
            b_next, b_term,    b_weights,
            with_slots ? std::span<const int64_t>(b_slot)
                       : std::span<const int64_t>()};
  }
  SfEngineSettings settings;
  std::vector<float> obs, next_obs, phi, terminated;
  std::vector<int64_t> action;
  std::vector<float> b_obs, b_next, b_phi, b_term, b_weights;
  std::vector<int64_t> b_action, b_slot;
};

bool SameBits(std::span<const float> x, std::span<const float> y) {
  return x.size() == y.size() &&
         std::memcmp(x.data(), y.data(), x.size_bytes()) == 0;
}

// The GPI target's library values cached per replay slot give the updates
// that recomputing them for every row gives, bit for bit: over updates
// that resample cached slots (duplicates within a batch included), after
// slots are overwritten (a ring wrap) and after a task change (a new w and
// a larger library, noticed without being told). An engine told nothing of
// the overwritten slots drifts away, so the comparison can fail.
void ExpectCachedEqualsUncached(SfEngineSettings settings, int slots) {
  settings.library_cache_slots = slots;
  SfEngine cached(settings), uncached(settings), stale(settings);
  Rng init(21);
  cached.Reset(init);
  std::copy(cached.online().begin(), cached.online().end(),
            uncached.online().begin());
  std::copy(cached.online().begin(), cached.online().end(),
            uncached.target().begin());
  std::copy(cached.online().begin(), cached.online().end(),
            stale.online().begin());
  std::copy(cached.online().begin(), cached.online().end(),
            stale.target().begin());
  const int64_t p = cached.shape().NumParams();
  std::vector<std::vector<float>> nets(2, std::vector<float>(p));
  for (std::vector<float>& net : nets) InitMlp(cached.shape(), init, net);

  Rng rng(22);
  Pool pool(settings, slots, rng);
  std::vector<float> td_a(settings.batch_size), td_b(settings.batch_size);
  std::vector<float> td_c(settings.batch_size);
  const int d = settings.feature_dim;
  std::vector<float> w1(d), w2(d);
  for (int i = 0; i < d; ++i) {
    w1[i] = float(rng.Uniform(-1, 1));
    w2[i] = float(rng.Uniform(-1, 1));
  }
  auto run = [&](std::span<const float> w,
                 const std::vector<std::span<const float>>& library,
                 int updates, const char* phase) {
    for (int k = 0; k < updates; ++k) {
      pool.Sample(rng);
      cached.Update(pool.View(true), w, library, td_a);
      uncached.Update(pool.View(false), w, library, td_b);
      stale.Update(pool.View(true), w, library, td_c);
      ASSERT_TRUE(std::equal(cached.next_action().begin(),
                             cached.next_action().end(),
                             uncached.next_action().begin()))
          << phase << ", update " << k;
      ASSERT_TRUE(SameBits(cached.online(), uncached.online()))
          << phase << ", update " << k;
      ASSERT_TRUE(SameBits(cached.target(), uncached.target()))
          << phase << ", update " << k;
      ASSERT_TRUE(SameBits(td_a, td_b)) << phase << ", update " << k;
    }
  };

  // One finished network: each slot's values computed once.
  const std::vector<std::span<const float>> one = {nets[0]};
  run(w1, one, 12, "first task");
  EXPECT_LE(cached.library_rows_computed(), slots);
  EXPECT_EQ(uncached.library_rows_computed(), 12 * settings.batch_size);
  EXPECT_TRUE(SameBits(stale.online(), cached.online()));

  // The ring overwrites a third of the slots.
  for (int k = 0; k < slots; k += 3) {
    pool.Write(k, rng);
    cached.InvalidateLibraryCacheSlot(k);
  }
  run(w1, one, 12, "after the ring wrap");
  EXPECT_FALSE(SameBits(stale.online(), cached.online()))
      << "stale library values did not change a single target action";

  // The next task: another w, two finished networks.
  const int64_t before = cached.library_rows_computed();
  const std::vector<std::span<const float>> two = {nets[0], nets[1]};
  run(w2, two, 12, "second task");
  EXPECT_GT(cached.library_rows_computed(), before);
  EXPECT_LE(cached.library_rows_computed(), before + slots);
}

TEST_F(SfEngineTest, CachedLibraryTargetsEqualUncachedBitForBit) {
  // Small: B 32 over 48 slots (a chunk of 16 rows and its zero padding).
  ExpectCachedEqualsUncached(Settings(), 48);
}

// FourRoom's shape at the Reacher hyper-parameters (obs 14, A 4, D 3; H
// 256 × 2, B 256), OpenBLAS on two threads.
TEST_F(SfEngineTest, CachedLibraryTargetsEqualUncachedAtPaperSizes) {
  SetTorchThreads(1, 2);
  SfEngineSettings s;
  s.obs_dim = 14;
  s.num_actions = 4;
  s.feature_dim = 3;
  s.hidden = 256;
  s.hidden_layers = 2;
  s.batch_size = 256;
  ExpectCachedEqualsUncached(s, 600);
  SetTorchThreads(1, 1);
}

TEST(SfHuberTdLoss, MatchesHandComputedValues) {
  const std::vector<float> psi = {0.5f, 3.0f, -2.0f, 0.0f};
  const std::vector<float> target = {0.0f, 0.0f, 0.0f, 0.25f};
  const std::vector<float> weights = {1.0f, 3.0f};
  std::vector<float> grad(4), td_abs(2);
  // δ = (0.5, 3; −2, −0.25); Huber: 0.125, 2.5; 1.5, 0.03125
  const float loss = SfHuberTdLoss(psi, target, weights, 1.0, grad, td_abs);
  EXPECT_NEAR(loss, (1.0 * 2.625 + 3.0 * 1.53125) / 2.0, 1e-6);
  // grad = weight / B · clamp(δ, −1, 1)
  EXPECT_NEAR(grad[0], 0.25f, 1e-7);
  EXPECT_NEAR(grad[1], 0.5f, 1e-7);
  EXPECT_NEAR(grad[2], -1.5f, 1e-7);
  EXPECT_NEAR(grad[3], -0.375f, 1e-7);
  EXPECT_NEAR(td_abs[0], 3.5f, 1e-7);
  EXPECT_NEAR(td_abs[1], 2.25f, 1e-7);
  // κ = 0: squared error, gradient δ
  const float squared = SfHuberTdLoss(psi, target, weights, 0.0, grad, td_abs);
  EXPECT_NEAR(squared, (0.125 + 4.5 + 3.0 * (2.0 + 0.03125)) / 2.0, 1e-6);
  EXPECT_NEAR(grad[1], 1.5f, 1e-7);
  EXPECT_NEAR(grad[2], -3.0f, 1e-7);
}

}  // namespace
}  // namespace dsf::native
