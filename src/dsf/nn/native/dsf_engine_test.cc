// The native DSFDQN update against DsfdqnLearner's libtorch update
// (agents/dsfdqn.cc: TakenActionQuantiles, ActionRiskValues, DsfSampleLoss,
// WeightedMeanLoss and OptimizerStep), its fractions drawn from the same
// Rng in the same order.
#include "dsf/nn/native/dsf_engine.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/dsfdqn.h"
#include "dsf/nn/native/dsf_torch_test_util.h"
#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/threads.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseRelative;
using testing::ExpectDsfTensorsClose;
using testing::RandomVector;
using testing::TorchDsfNetwork;
using testing::View;

// D = 6 for the head's four-row and one-row tails (kernels.h).
constexpr int kB = 16, kO = 6, kA = 5, kD = 6, kH = 16, kC = 8, kN = 5, kM = 7,
              kK = 4;

DsfEngineSettings Settings(bool sampled, DsfTdLossKind loss) {
  DsfEngineSettings s;
  s.obs_dim = kO;
  s.num_actions = kA;
  s.feature_dim = kD;
  s.hidden = kH;
  s.num_cosines = kC;
  s.batch_size = kB;
  s.num_quantiles = kN;
  s.target_quantiles = kM;
  s.eval_quantiles = kK;
  s.sampled = sampled;
  s.loss = loss;
  s.gamma = 0.9;
  s.kappa = 1.0;
  return s;
}

DsfLossKind TorchKind(DsfTdLossKind k) {
  switch (k) {
    case DsfTdLossKind::kMarginal:
      return DsfLossKind::kMarginal;
    case DsfTdLossKind::kProjected:
      return DsfLossKind::kProjected;
    case DsfTdLossKind::kBoth:
      break;
  }
  return DsfLossKind::kBoth;
}

// A random minibatch with terminal transitions and unequal weights.
struct Batch {
  explicit Batch(Rng& rng)
      : obs(RandomVector(rng, kB * kO, -2.0, 2.0)),
        phi(RandomVector(rng, kB * kD, -1.0, 1.0)),
        next_obs(RandomVector(rng, kB * kO, -2.0, 2.0)),
        weights(RandomVector(rng, kB, 0.5, 1.5)) {
    for (int r = 0; r < kB; ++r) {
      action.push_back(rng.UniformInt(kA));
      terminated.push_back(r % 5 == 2 ? 1.0f : 0.0f);
    }
  }
  DsfBatch View() const {
    return {obs, action, phi, next_obs, terminated, weights};
  }
  std::vector<float> obs;
  std::vector<int64_t> action;
  std::vector<float> phi;
  std::vector<float> next_obs;
  std::vector<float> terminated;
  std::vector<float> weights;
};

struct TorchResult {
  torch::Tensor tau_hat;      // [B, N]
  torch::Tensor target_tau;   // [B, M]
  torch::Tensor next_action;  // [B]
  torch::Tensor target;       // [B, M, D]
  torch::Tensor sample_loss;  // [B]
  torch::Tensor loss;         // []
};

torch::Tensor Midpoints(int rows, int n) {
  torch::Tensor t = torch::empty({rows, n});
  for (int r = 0; r < rows; ++r) {
    for (int k = 0; k < n; ++k) {
      t[r][k] = (2.0f * k + 1.0f) / (2.0f * n);
    }
  }
  return t;
}

torch::Tensor Uniform(Rng& rng, int rows, int n) {
  std::vector<float> v(size_t{1} * rows * n);
  for (float& x : v) x = static_cast<float>(rng.Uniform());
  return View(v, {rows, n});
}

// DsfdqnLearner::Update's loss in libtorch (fixed or sampled fractions,
// drawn from rng as SampledStrategy does), then backward into online's
// gradients.
TorchResult TorchUpdate(DsfNetwork& online, DsfNetwork& target,
                        std::vector<DsfNetwork>& library, const Batch& batch,
                        const std::vector<float>& w, const DsfEngineSettings& s,
                        const BinWeightCache& risk, Rng& rng) {
  const torch::Tensor obs = View(batch.obs, {kB, kO});
  const torch::Tensor next_obs = View(batch.next_obs, {kB, kO});
  const torch::Tensor phi = View(batch.phi, {kB, kD});
  const torch::Tensor terminated = View(batch.terminated, {kB});
  const torch::Tensor weights = View(batch.weights, {kB});
  const torch::Tensor action = torch::tensor(batch.action, torch::kInt64);
  const torch::Tensor wt = View(w, {kD});
  const torch::Tensor eval_tau = Midpoints(kB, kK);
  TorchResult out;
  const DsfNetParams params = ParamsOf(*online);
  const torch::Tensor e = online->Embed(obs);
  out.tau_hat = s.sampled ? Uniform(rng, kB, kN) : Midpoints(kB, kN);
  const torch::Tensor pred =
      TakenActionQuantiles(params, e, out.tau_hat, action);  // [B, N, D]
  {
    torch::NoGradGuard no_grad;
    torch::Tensor values = ActionRiskValues(params, online->Embed(next_obs),
                                            eval_tau, wt, risk);  // [B, A]
    for (DsfNetwork& net : library) {
      values = torch::maximum(
          values, ActionRiskValues(ParamsOf(*net), net->Embed(next_obs),
                                   eval_tau, wt, risk));
    }
    out.next_action = values.argmax(1);
    out.target_tau = s.sampled ? Uniform(rng, kB, kM) : Midpoints(kB, kM);
    const torch::Tensor next_q =
        TakenActionQuantiles(ParamsOf(*target), target->Embed(next_obs),
                             out.target_tau, out.next_action);  // [B, M, D]
    const torch::Tensor bootstrap =
        (s.gamma * (1.0f - terminated)).view({kB, 1, 1});
    out.target = torch::addcmul(phi.unsqueeze(1), bootstrap, next_q);
  }
  const torch::Tensor mass = torch::full({kB, kM}, 1.0f / kM);
  out.sample_loss = DsfSampleLoss(TorchKind(s.loss), pred, out.tau_hat,
                                  out.target, mass, wt, s.kappa);
  out.loss = WeightedMeanLoss(out.sample_loss, weights);
  for (torch::Tensor& p : online->parameters()) {
    p.mutable_grad() = torch::Tensor();
  }
  out.loss.backward();
  return out;
}

class DsfEngineTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

// Native and libtorch agree on τ̂, τ', a', y, the per-sample and minibatch
// losses and every online parameter's gradient: each loss form × {fixed,
// sampled}, the own and the GPI target action, under the neutral (equal
// bin weights: the scalarized-head shortcut), CVaR (sorted quantiles,
// linear) and mean-variance (not linear) operators.
TEST_F(DsfEngineTest, GradientEqualsLibtorchAutograd) {
  for (const char* risk_name :
       {"neutral", "cvar(0.25)", "mean_variance(0.1)"}) {
    const std::unique_ptr<RiskOperator> risk =
        MakeRiskOperator(risk_name).value();
    const Fractions eval = FixedFractions(kK);
    const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
    for (bool sampled : {false, true}) {
      for (DsfTdLossKind loss : {DsfTdLossKind::kBoth, DsfTdLossKind::kMarginal,
                                 DsfTdLossKind::kProjected}) {
        for (int library_size : {0, 2}) {
          SCOPED_TRACE(::testing::Message()
                       << risk_name << (sampled ? ", sampled" : ", fixed")
                       << ", loss " << static_cast<int>(loss) << ", "
                       << library_size << " library networks");
          const DsfEngineSettings settings = Settings(sampled, loss);
          DsfEngine engine(settings, cache);
          Rng rng(10 * library_size + (sampled ? 1 : 0));
          engine.Reset(rng);
          InitDsfNet(engine.shape(), rng, engine.target());
          std::vector<std::vector<float>> library_params;
          for (int k = 0; k < library_size; ++k) {
            library_params.emplace_back(engine.shape().NumParams());
            InitDsfNet(engine.shape(), rng, library_params.back());
          }
          const std::vector<std::span<const float>> library(
              library_params.begin(), library_params.end());
          const Batch batch(rng);
          const std::vector<float> w = RandomVector(rng, kD, -0.5, 1.0);

          DsfNetwork online = TorchDsfNetwork(engine.shape(), engine.online());
          DsfNetwork target = TorchDsfNetwork(engine.shape(), engine.target());
          std::vector<DsfNetwork> torch_library;
          for (const std::vector<float>& p : library_params) {
            torch_library.push_back(TorchDsfNetwork(engine.shape(), p));
          }
          Rng native_rng(77), torch_rng(77);
          std::vector<float> sample_loss(kB);
          const double l = engine.ComputeGradient(batch.View(), w, library,
                                                  native_rng, sample_loss);
          const TorchResult ref =
              TorchUpdate(online, target, torch_library, batch, w, settings,
                          cache, torch_rng);
          EXPECT_EQ(native_rng.Uniform(), torch_rng.Uniform())
              << "the two drew a different number of fractions";

          ExpectCloseRelative("tau_hat [B, N]", engine.tau_hat(), ref.tau_hat,
                              0.0);
          ExpectCloseRelative("target tau [B, M]", engine.target_tau(),
                              ref.target_tau, 0.0);
          for (int r = 0; r < kB; ++r) {
            EXPECT_EQ(engine.next_action()[r],
                      ref.next_action[r].item<int64_t>())
                << "a' of sample " << r;
          }
          ExpectCloseRelative("target [B, M, D]", engine.td_target(),
                              ref.target, 1e-5);
          EXPECT_NEAR(l, ref.loss.item<double>(),
                      1e-5 * std::abs(ref.loss.item<double>()))
              << "loss";
          ExpectCloseRelative("sample loss [B]", sample_loss, ref.sample_loss,
                              1e-5);
          ExpectDsfTensorsClose(engine.shape(), engine.grad(), *online,
                                /*grads=*/true, 1e-5);
        }
      }
    }
  }
}

// The FractionProposalNet holding native proposal parameters.
FractionProposalNet TorchProposal(const ProposalShape& shape,
                                  std::span<const float> params) {
  FractionProposalNet net(
      shape.embedding,
      FractionProposalConfig{.hidden = shape.hidden,
                             .num_fractions = shape.fractions});
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (torch::Tensor& p : net->parameters()) {
    std::memcpy(p.data_ptr<float>(), params.data() + offset,
                sizeof(float) * p.numel());
    offset += p.numel();
  }
  EXPECT_EQ(offset, shape.NumParams());
  return net;
}

// DsfdqnLearner::Update with fractions = "proposed" (ProposedStrategy:
// training fractions, target action at each network's proposal for s',
// target fractions and masses, Objective with the fraction loss) in
// libtorch, then backward into online's and the proposal's gradients.
TorchResult TorchProposedUpdate(DsfNetwork& online, DsfNetwork& target,
                                FractionProposalNet& proposal,
                                std::vector<DsfNetwork>& library,
                                std::vector<FractionProposalNet>& proposals,
                                const Batch& batch, const std::vector<float>& w,
                                const DsfEngineSettings& s,
                                const RiskOperator& risk) {
  const int n = s.num_quantiles;
  const torch::Tensor obs = View(batch.obs, {kB, kO});
  const torch::Tensor next_obs = View(batch.next_obs, {kB, kO});
  const torch::Tensor phi = View(batch.phi, {kB, kD});
  const torch::Tensor terminated = View(batch.terminated, {kB});
  const torch::Tensor weights = View(batch.weights, {kB});
  const torch::Tensor action = torch::tensor(batch.action, torch::kInt64);
  const torch::Tensor wt = View(w, {kD});
  TorchResult out;
  const DsfNetParams params = ParamsOf(*online);
  const torch::Tensor e = online->Embed(obs);
  const ProposedFractions proposed = proposal->forward(e);
  out.tau_hat = proposed.tau_hat.detach();
  const torch::Tensor pred =
      TakenActionQuantiles(params, e, out.tau_hat, action);  // [B, N, D]
  torch::Tensor mass;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor next_e = online->Embed(next_obs);
    const ProposedFractions next = proposal->forward(next_e);
    torch::Tensor values = RiskValuesAt(online->Quantiles(next_e, next.tau_hat),
                                        next.tau, wt, risk);
    for (size_t i = 0; i < library.size(); ++i) {
      const torch::Tensor ei = library[i]->Embed(next_obs);
      const ProposedFractions fi = proposals[i]->forward(ei);
      values = torch::maximum(
          values, RiskValuesAt(library[i]->Quantiles(ei, fi.tau_hat), fi.tau,
                               wt, risk));
    }
    out.next_action = values.argmax(1);
    out.target_tau = next.tau_hat;
    mass = next.tau.diff(1, 1);
    const torch::Tensor next_q =
        TakenActionQuantiles(ParamsOf(*target), target->Embed(next_obs),
                             out.target_tau, out.next_action);  // [B, M, D]
    const torch::Tensor bootstrap =
        (s.gamma * (1.0f - terminated)).view({kB, 1, 1});
    out.target = torch::addcmul(phi.unsqueeze(1), bootstrap, next_q);
  }
  out.sample_loss = DsfSampleLoss(TorchKind(s.loss), pred, out.tau_hat,
                                  out.target, mass, wt, s.kappa);
  out.loss = WeightedMeanLoss(out.sample_loss, weights);
  torch::Tensor z_edges;
  {
    torch::NoGradGuard no_grad;
    z_edges = torch::matmul(
        TakenActionQuantiles(params, e.detach(),
                             proposed.tau.narrow(1, 1, n - 1).detach(), action),
        wt);
  }
  const torch::Tensor z_hat = torch::matmul(pred.detach(), wt);
  const torch::Tensor objective =
      out.loss + FractionLoss(proposed.tau, z_edges, z_hat, proposed.entropy,
                              s.entropy_coef);
  for (torch::Tensor& p : online->parameters())
    p.mutable_grad() = torch::Tensor();
  for (torch::Tensor& p : proposal->parameters()) {
    p.mutable_grad() = torch::Tensor();
  }
  objective.backward();
  return out;
}

// Proposed fractions: native and libtorch agree on τ̂, τ', a', y, the losses,
// every online parameter's gradient and every proposal parameter's
// gradient, each loss form, own and GPI targets (each finished network at
// its own proposal), under neutral, CVaR and mean-variance, with and
// without the entropy bonus.
TEST_F(DsfEngineTest, ProposedGradientEqualsLibtorchAutograd) {
  constexpr int kP = 8;  // proposal hidden width
  for (const char* risk_name :
       {"neutral", "cvar(0.25)", "mean_variance(0.1)"}) {
    const std::unique_ptr<RiskOperator> risk =
        MakeRiskOperator(risk_name).value();
    const Fractions eval = FixedFractions(kN);
    const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
    for (DsfTdLossKind loss : {DsfTdLossKind::kBoth, DsfTdLossKind::kMarginal,
                               DsfTdLossKind::kProjected}) {
      for (int library_size : {0, 2}) {
        SCOPED_TRACE(::testing::Message()
                     << risk_name << ", loss " << static_cast<int>(loss) << ", "
                     << library_size << " library networks");
        DsfEngineSettings settings = Settings(false, loss);
        settings.proposed = true;
        settings.target_quantiles = settings.eval_quantiles = kN;
        settings.proposal_hidden = kP;
        settings.entropy_coef = library_size == 0 ? 0.0 : 0.05;
        DsfEngine engine(settings, cache);
        Rng rng(30 + library_size);
        engine.Reset(rng);
        InitDsfNet(engine.shape(), rng, engine.target());
        const ProposalShape pshape = engine.proposal().shape();
        std::vector<std::vector<float>> library_params, proposal_params;
        for (int k = 0; k < library_size; ++k) {
          library_params.emplace_back(engine.shape().NumParams());
          InitDsfNet(engine.shape(), rng, library_params.back());
          proposal_params.emplace_back(pshape.NumParams());
          InitMlp(pshape.mlp(), rng, proposal_params.back());
        }
        const std::vector<std::span<const float>> library(
            library_params.begin(), library_params.end());
        const std::vector<std::span<const float>> proposals(
            proposal_params.begin(), proposal_params.end());
        const Batch batch(rng);
        const std::vector<float> w = RandomVector(rng, kD, -0.5, 1.0);

        DsfNetwork online = TorchDsfNetwork(engine.shape(), engine.online());
        DsfNetwork target = TorchDsfNetwork(engine.shape(), engine.target());
        FractionProposalNet proposal =
            TorchProposal(pshape, engine.proposal().params());
        std::vector<DsfNetwork> torch_library;
        std::vector<FractionProposalNet> torch_proposals;
        for (int k = 0; k < library_size; ++k) {
          torch_library.push_back(
              TorchDsfNetwork(engine.shape(), library_params[k]));
          torch_proposals.push_back(TorchProposal(pshape, proposal_params[k]));
        }
        Rng native_rng(77);
        std::vector<float> sample_loss(kB);
        const double l = engine.ComputeGradient(
            batch.View(), w, library, native_rng, sample_loss, proposals);
        const TorchResult ref =
            TorchProposedUpdate(online, target, proposal, torch_library,
                                torch_proposals, batch, w, settings, *risk);
        Rng fresh(77);
        EXPECT_EQ(native_rng.Uniform(), fresh.Uniform())
            << "proposed fractions draw nothing";

        testing::ExpectCloseAbsolute("tau_hat [B, N]", engine.tau_hat(),
                                     ref.tau_hat, 1e-6);
        testing::ExpectCloseAbsolute("target tau [B, M]", engine.target_tau(),
                                     ref.target_tau, 1e-6);
        for (int r = 0; r < kB; ++r) {
          EXPECT_EQ(engine.next_action()[r], ref.next_action[r].item<int64_t>())
              << "a' of sample " << r;
        }
        ExpectCloseRelative("target [B, M, D]", engine.td_target(), ref.target,
                            1e-5);
        EXPECT_NEAR(l, ref.loss.item<double>(),
                    1e-5 * std::abs(ref.loss.item<double>()))
            << "loss";
        ExpectCloseRelative("sample loss [B]", sample_loss, ref.sample_loss,
                            1e-5);
        ExpectDsfTensorsClose(engine.shape(), engine.grad(), *online,
                              /*grads=*/true, 1e-5);
        const auto named = proposal->named_parameters();
        int64_t offset = 0;
        for (const auto& item : named) {
          const torch::Tensor g = item.value().grad();
          ASSERT_TRUE(g.defined()) << item.key();
          ExpectCloseRelative(
              "grad of proposal " + std::string(item.key()),
              engine.proposal().grad().subspan(offset, g.numel()), g, 1e-5);
          offset += g.numel();
        }
      }
    }
  }
}

// Given the same gradient, Step and DsfdqnLearner's OptimizerStep
// (clip_grad_norm_, the scheduled step size, torch::optim::Adam, the target
// update) leave the same online and target parameters, update after update.
TEST_F(DsfEngineTest, StepsEqualLibtorchOptimizerSteps) {
  struct Case {
    const char* name;
    double grad_clip;
    int64_t lr_decay_updates;
    bool polyak;
  };
  const std::unique_ptr<RiskOperator> risk =
      MakeRiskOperator("neutral").value();
  const Fractions eval = FixedFractions(kK);
  const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
  for (const Case& c : {Case{"hard copies every 2", 0.0, 0, false},
                        Case{"clipped, lr schedule", 0.05, 3, false},
                        Case{"polyak", 0.0, 0, true}}) {
    SCOPED_TRACE(c.name);
    DsfEngineSettings settings = Settings(true, DsfTdLossKind::kBoth);
    settings.grad_clip = c.grad_clip;
    settings.lr_decay_updates = c.lr_decay_updates;
    settings.polyak = c.polyak;
    settings.polyak_rate = 0.1;
    settings.target_every = 2;
    DsfEngine engine(settings, cache);
    Rng rng(7);
    engine.Reset(rng);
    DsfNetwork online = TorchDsfNetwork(engine.shape(), engine.online());
    DsfNetwork target = TorchDsfNetwork(engine.shape(), engine.target());
    for (torch::Tensor& p : target->parameters()) p.set_requires_grad(false);
    torch::optim::Adam adam(online->parameters(),
                            torch::optim::AdamOptions(settings.lr));
    std::vector<DsfNetwork> no_library;
    const std::vector<float> w = {0.2f, 0.3f, 0.1f, 0.1f, 0.1f, 0.2f};
    std::vector<float> sample_loss(kB);
    for (int update = 0; update < 4; ++update) {
      SCOPED_TRACE(::testing::Message() << "update " << update + 1);
      const Batch batch(rng);
      Rng native_rng(update), torch_rng(update);
      engine.ComputeGradient(batch.View(), w, {}, native_rng, sample_loss);
      TorchUpdate(online, target, no_library, batch, w, settings, cache,
                  torch_rng);
      ExpectDsfTensorsClose(engine.shape(), engine.grad(), *online, true, 1e-5);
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
      testing::ExpectDsfAbsoluteClose(engine.shape(), engine.online(), *online,
                                      1e-6);
      testing::ExpectDsfAbsoluteClose(engine.shape(), engine.target(), *target,
                                      1e-6);
    }
  }
}

TEST_F(DsfEngineTest, ResetStartsATaskFromTheRng) {
  const std::unique_ptr<RiskOperator> risk =
      MakeRiskOperator("neutral").value();
  const Fractions eval = FixedFractions(kK);
  const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
  const DsfEngineSettings s = Settings(false, DsfTdLossKind::kBoth);
  DsfEngine a(s, cache), b(s, cache);
  Rng r1(3), r2(3);
  a.Reset(r1);
  b.Reset(r2);
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), b.online().begin()));
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), a.target().begin()));
  Rng rng(4);
  const Batch batch(rng);
  std::vector<float> sample_loss(kB);
  const std::vector<float> w = {1.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  a.Update(batch.View(), w, {}, rng, sample_loss);
  EXPECT_EQ(a.updates(), 1);
  EXPECT_EQ(a.adam().step, 1);
  Rng r3(3);
  a.Reset(r3);
  EXPECT_EQ(a.updates(), 0);
  EXPECT_EQ(a.adam().step, 0);
  EXPECT_TRUE(
      std::equal(a.online().begin(), a.online().end(), b.online().begin()));
}

// The gpi target action over a library of 4 networks (stacked,
// dsf_stack.h) is the argmax of the running max over the online network
// and each library network's own forward (DsfTorso, DsfFeatures and
// DsfRiskValues: the loop the stack replaced), under the neutral operator
// and CVaR(0.25), wherever the best two values are more than 1e-5 apart
// (the stack's torso product may round differently). After a library
// network changes in place (the same addresses), a' follows its new values
// and the update is a fresh engine's bit for bit.
TEST_F(DsfEngineTest, StackedLibraryTargetFollowsTheLibrarysValues) {
  for (const char* risk_name : {"neutral", "cvar(0.25)"}) {
    SCOPED_TRACE(risk_name);
    const std::unique_ptr<RiskOperator> risk =
        MakeRiskOperator(risk_name).value();
    const Fractions eval = FixedFractions(kK);
    const BinWeightCache cache(*risk, eval.tau, eval.tau_hat);
    const DsfEngineSettings settings = Settings(false, DsfTdLossKind::kBoth);
    DsfEngine engine(settings, cache);
    Rng rng(5);
    engine.Reset(rng);
    const DsfShape& shape = engine.shape();
    std::vector<std::vector<float>> library_params(
        4, std::vector<float>(shape.NumParams()));
    for (std::vector<float>& p : library_params) InitDsfNet(shape, rng, p);
    const std::vector<std::span<const float>> library(library_params.begin(),
                                                      library_params.end());
    const Batch batch(rng);
    const std::vector<float> w = RandomVector(rng, kD, 0.0, 1.0);

    // a' by the per-network loop, and the rows where it is clear
    const auto reference = [&](std::vector<int64_t>* action,
                               std::vector<bool>* clear) {
      DsfRiskValues values(shape, cache, kB);
      DsfActivations acts(shape, kB * kK);
      std::vector<float> e(kB * kH), v(kB * kA), best(kB * kA, -INFINITY);
      std::vector<float> tau;
      for (int r = 0; r < kB; ++r) {
        for (int k = 0; k < kK; ++k) tau.push_back((2.0f * k + 1) / (2 * kK));
      }
      std::vector<std::span<const float>> nets = {engine.online()};
      nets.insert(nets.end(), library.begin(), library.end());
      for (const std::span<const float> net : nets) {
        DsfTorso(shape, net, batch.next_obs.data(), kB, e.data());
        DsfFeatures(shape, net, e.data(), tau.data(), kB, kK, acts);
        values.Compute(net, acts.features(), kB, w, v.data());
        for (size_t i = 0; i < v.size(); ++i) best[i] = std::max(best[i], v[i]);
      }
      action->assign(kB, 0);
      clear->assign(kB, false);
      for (int r = 0; r < kB; ++r) {
        const float* row = best.data() + r * kA;
        const int64_t a = std::max_element(row, row + kA) - row;
        float second = -INFINITY;
        for (int b = 0; b < kA; ++b) {
          if (b != a) second = std::max(second, row[b]);
        }
        (*action)[r] = a;
        (*clear)[r] =
            row[a] - second > 1e-5f * std::max(1.0f, std::abs(row[a]));
      }
    };
    const auto expect_reference = [&]() {
      std::vector<int64_t> action;
      std::vector<bool> clear;
      reference(&action, &clear);
      int compared = 0;
      for (int r = 0; r < kB; ++r) {
        if (!clear[r]) continue;
        EXPECT_EQ(engine.next_action()[r], action[r]) << "a' of sample " << r;
        ++compared;
      }
      EXPECT_GE(compared, kB - 2);
    };

    std::vector<float> sample_loss(kB);
    Rng first_rng(8);
    engine.ComputeGradient(batch.View(), w, library, first_rng, sample_loss);
    expect_reference();
    const std::vector<int64_t> before(engine.next_action().begin(),
                                      engine.next_action().end());

    // network 2 made to prefer action 3 everywhere, in place: its head
    // bias for that action's D rows raised by 10
    float* bias = library_params[2].data() + shape.BiasOffset(DsfShape::kHead);
    for (int i = 0; i < kD; ++i) bias[3 * kD + i] += 10.0f;
    Rng second_rng(9);
    engine.ComputeGradient(batch.View(), w, library, second_rng, sample_loss);
    expect_reference();
    int changed = 0;
    for (int r = 0; r < kB; ++r)
      changed += engine.next_action()[r] != before[r];
    EXPECT_GT(changed, 0) << "the change should move some a'";
    for (int r = 0; r < kB; ++r) EXPECT_EQ(engine.next_action()[r], 3);

    DsfEngine fresh(settings, cache);
    std::ranges::copy(engine.online(), fresh.online().begin());
    std::ranges::copy(engine.target(), fresh.target().begin());
    Rng fresh_rng(9);
    std::vector<float> fresh_loss(kB);
    fresh.ComputeGradient(batch.View(), w, library, fresh_rng, fresh_loss);
    EXPECT_TRUE(std::ranges::equal(engine.next_action(), fresh.next_action()));
    EXPECT_TRUE(std::ranges::equal(engine.td_target(), fresh.td_target()));
    EXPECT_TRUE(std::ranges::equal(sample_loss, fresh_loss));
    EXPECT_TRUE(std::ranges::equal(engine.grad(), fresh.grad()));
  }
}

}  // namespace
}  // namespace dsf::native
