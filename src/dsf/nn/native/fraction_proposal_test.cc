#include "dsf/nn/native/fraction_proposal.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "dsf/nn/dsf_loss.h"
#include "dsf/nn/native/torch_test_util.h"
#include "dsf/nn/network_config.h"
#include "dsf/nn/networks.h"
#include "dsf/nn/threads.h"

namespace dsf::native {
namespace {

using testing::ExpectCloseAbsolute;
using testing::ExpectCloseRelative;
using testing::ExpectParametersClose;
using testing::RandomVector;
using testing::View;

class FractionProposalTest : public ::testing::Test {
 protected:
  void SetUp() override { SetTorchThreads(1, 1); }
};

FractionProposalSettings Settings(int h, int hidden, int n, int batch,
                                  double entropy_coef = 0.0) {
  FractionProposalSettings s;
  s.embedding_dim = h;
  s.hidden = hidden;
  s.num_fractions = n;
  s.batch_size = batch;
  s.entropy_coef = entropy_coef;
  return s;
}

// The libtorch proposal net of this shape with the native parameters.
FractionProposalNet TorchProposal(const ProposalShape& shape,
                                  std::span<const float> params) {
  FractionProposalNet net(
      shape.embedding,
      FractionProposalConfig{.hidden = shape.hidden,
                             .num_fractions = shape.fractions});
  const MlpShape mlp = shape.mlp();
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> p = net->parameters();
  EXPECT_EQ(p.size(), 6u);
  for (int l = 0; l < mlp.layers(); ++l) {
    EXPECT_EQ(p[2 * l].numel(), int64_t{mlp.FanOut(l)} * mlp.FanIn(l));
    EXPECT_EQ(p[2 * l + 1].numel(), mlp.FanOut(l));
    std::memcpy(p[2 * l].data_ptr<float>(), params.data() + mlp.WeightOffset(l),
                sizeof(float) * p[2 * l].numel());
    std::memcpy(p[2 * l + 1].data_ptr<float>(),
                params.data() + mlp.BiasOffset(l),
                sizeof(float) * p[2 * l + 1].numel());
  }
  return net;
}

std::vector<float> Values(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous();
  return std::vector<float>(c.data_ptr<float>(),
                            c.data_ptr<float>() + c.numel());
}

// Every output of a native forward against FractionProposalNetImpl's:
// the edges, midpoints and masses within 1e-6, the entropy within 1e-6 of
// its largest value. Measured over 60 draws of 256 states at H 256, 128,
// N 32 (2-core Xeon): edges, midpoints and masses differ by at most
// 3.6e-7, the entropy by 1.2e-6 = 3.5e-7 of its scale (log 32 = 3.47,
// where a float's ulp is 2.4e-7): libtorch's log_softmax rounds its
// log Σ exp in a vectorized float sum, which shifts every log p_k alike.
void ExpectForwardsEqual(const ProposalOutput& out,
                         const ProposedFractions& f) {
  ExpectCloseAbsolute("tau [B, N+1]", out.tau(), f.tau, 1e-6);
  ExpectCloseAbsolute("tau_hat [B, N]", out.tau_hat(), f.tau_hat, 1e-6);
  ExpectCloseAbsolute("mass [B, N] (tau.diff)", out.mass(), f.tau.diff(1, 1),
                      1e-6);
  const int n = out.fractions();
  ExpectCloseAbsolute("interior [B, N-1]", out.interior(),
                      f.tau.narrow(1, 1, n - 1), 1e-6);
  ExpectCloseRelative("entropy [B]", out.entropy(), f.entropy, 1e-6);
}

// D_τ(s_b, a_b)ᵀw [B, K] of a DSF network at the taken actions, without
// gradient: the values ProposedStrategy::Objective feeds the fraction loss.
torch::Tensor TakenScalarized(DsfNetwork& net, const torch::Tensor& e,
                              const torch::Tensor& tau,
                              const torch::Tensor& action,
                              const torch::Tensor& w) {
  torch::NoGradGuard no_grad;
  const torch::Tensor q = net->Quantiles(e, tau.detach());  // [B, K, A, D]
  const int64_t b = q.size(0), k = q.size(1), d = q.size(3);
  const torch::Tensor idx = action.view({b, 1, 1, 1}).expand({b, k, 1, d});
  return torch::matmul(q.gather(2, idx).squeeze(2), w);  // [B, K]
}

TEST_F(FractionProposalTest, LayoutIsTheOrderOfFractionProposalNetParameters) {
  const ProposalShape shape{.embedding = 16, .hidden = 12, .fractions = 5};
  const MlpShape mlp = shape.mlp();
  FractionProposalNet net(
      16, FractionProposalConfig{.hidden = 12, .num_fractions = 5});
  const auto named = net->named_parameters();
  ASSERT_EQ(named.size(), 6u);
  const char* names[6] = {"mlp.0.weight", "mlp.0.bias",   "mlp.2.weight",
                          "mlp.2.bias",   "mlp.4.weight", "mlp.4.bias"};
  int64_t offset = 0;
  for (int l = 0; l < 3; ++l) {
    EXPECT_EQ(named[2 * l].key(), names[2 * l]);
    EXPECT_EQ(mlp.WeightOffset(l), offset) << named[2 * l].key();
    offset += named[2 * l].value().numel();
    EXPECT_EQ(named[2 * l + 1].key(), names[2 * l + 1]);
    EXPECT_EQ(mlp.BiasOffset(l), offset) << named[2 * l + 1].key();
    offset += named[2 * l + 1].value().numel();
  }
  EXPECT_EQ(shape.NumParams(), offset);
}

TEST_F(FractionProposalTest, SettingsDefaultsAreFractionProposalConfigs) {
  const FractionProposalSettings s;
  const FractionProposalConfig c;
  EXPECT_EQ(s.hidden, c.hidden);
  EXPECT_EQ(s.num_fractions, c.num_fractions);
  EXPECT_EQ(s.lr, c.lr);
  EXPECT_EQ(s.entropy_coef, c.entropy_coef);
  const torch::optim::AdamOptions torch_adam(c.lr);
  EXPECT_EQ(s.adam.beta1, std::get<0>(torch_adam.betas()));
  EXPECT_EQ(s.adam.beta2, std::get<1>(torch_adam.betas()));
  EXPECT_EQ(s.adam.eps, torch_adam.eps());
  EXPECT_EQ(torch_adam.weight_decay(), 0.0);
}

// N = 2, logits (0, 0): p = (1/2, 1/2), τ = (0, 1/2, 1), τ̂ = (1/4, 3/4),
// H = log 2. With L = τ_1: ∂τ_1/∂logit_0 = p_0 p_1 = 1/4, and −1/4 for
// logit_1. With L = −H/1 (entropy_coef 1, B = 1): ∂H/∂logits = 0 at the
// uniform distribution.
TEST_F(FractionProposalTest, HandComputedTwoFractions) {
  FractionProposal proposal(Settings(1, 1, 2, 1, /*entropy_coef=*/1.0));
  std::fill(proposal.params().begin(), proposal.params().end(), 0.0f);
  const std::vector<float> e = {0.7f};
  const ProposalOutput& out = proposal.Forward(e);
  EXPECT_EQ(out.rows(), 1);
  EXPECT_EQ(std::vector<float>(out.tau().begin(), out.tau().end()),
            (std::vector<float>{0.0f, 0.5f, 1.0f}));
  EXPECT_EQ(std::vector<float>(out.tau_hat().begin(), out.tau_hat().end()),
            (std::vector<float>{0.25f, 0.75f}));
  EXPECT_EQ(std::vector<float>(out.mass().begin(), out.mass().end()),
            (std::vector<float>{0.5f, 0.5f}));
  EXPECT_NEAR(out.entropy()[0], std::log(2.0), 1e-7);
  std::vector<float> d_logits(2);
  const std::vector<float> d_tau = {1.0f};
  FractionsBackward(out, d_tau, 0.0, d_logits);
  EXPECT_NEAR(d_logits[0], 0.25f, 1e-7);
  EXPECT_NEAR(d_logits[1], -0.25f, 1e-7);
  const std::vector<float> none = {0.0f};
  FractionsBackward(out, none, 1.0, d_logits);
  EXPECT_NEAR(d_logits[0], 0.0f, 1e-7);
  EXPECT_NEAR(d_logits[1], 0.0f, 1e-7);
  // the output bias gets ∂L/∂logits (the hidden activations are 0)
  proposal.Backward(d_tau);
  const MlpShape mlp = proposal.shape().mlp();
  EXPECT_NEAR(proposal.grad()[mlp.BiasOffset(2)], 0.25f, 1e-7);
  EXPECT_NEAR(proposal.grad()[mlp.BiasOffset(2) + 1], -0.25f, 1e-7);
}

// The edges, midpoints, masses and entropy of FractionProposalNetImpl
// from the same weights, at the design's sizes (H 256, 128, N 32), at an
// odd N, at N = 1 (no interior edge), and for fewer rows than the buffers
// hold.
TEST_F(FractionProposalTest, ForwardEqualsLibtorch) {
  struct Case {
    int h, hidden, n, rows, max_rows;
  };
  for (const Case c : {Case{256, 128, 32, 64, 64}, Case{20, 16, 7, 5, 9},
                       Case{8, 6, 1, 3, 3}}) {
    SCOPED_TRACE(::testing::Message() << "N " << c.n << ", rows " << c.rows);
    const ProposalShape shape{
        .embedding = c.h, .hidden = c.hidden, .fractions = c.n};
    Rng rng(c.n);
    std::vector<float> params(shape.NumParams());
    InitMlp(shape.mlp(), rng, params);
    // a torso embedding: ReLU output, so ≥ 0 with zeros
    const std::vector<float> e = RandomVector(rng, c.rows * c.h, -1.0, 3.0);
    std::vector<float> relu_e(e.size());
    for (size_t i = 0; i < e.size(); ++i) relu_e[i] = std::max(e[i], 0.0f);

    ProposalOutput out(shape, c.max_rows);
    ProposeFractions(shape, params, relu_e, out);
    ASSERT_EQ(out.rows(), c.rows);
    FractionProposalNet net = TorchProposal(shape, params);
    torch::NoGradGuard no_grad;
    const ProposedFractions f = net->forward(View(relu_e, {c.rows, c.h}));
    ExpectForwardsEqual(out, f);
    // the ends exactly 0 and 1
    for (int r = 0; r < c.rows; ++r) {
      EXPECT_EQ(out.tau()[r * (c.n + 1)], 0.0f);
      EXPECT_EQ(out.tau()[r * (c.n + 1) + c.n], 1.0f);
    }
  }
}

// FractionLossGradient is what autograd puts on the interior edges of
// FractionLoss's τ, bit for bit (the same float operations), from either
// layout of the edge values; the entropy term does not touch τ.
TEST_F(FractionProposalTest, FractionLossGradientIsAutogradsOnTheEdges) {
  const int b = 6, n = 5;
  Rng rng(3);
  const std::vector<float> z_all = RandomVector(rng, b * (n + 1), -3.0, 3.0);
  const std::vector<float> z_hat = RandomVector(rng, b * n, -3.0, 3.0);
  const torch::Tensor z_all_t = View(z_all, {b, n + 1});
  const torch::Tensor z_edges_t = z_all_t.narrow(1, 1, n - 1).contiguous();
  torch::Tensor tau = torch::rand({b, n + 1}).requires_grad_(true);
  const torch::Tensor entropy = torch::rand({b}).requires_grad_(true);
  FractionLoss(tau, z_edges_t, View(z_hat, {b, n}), entropy, 0.3).backward();
  const torch::Tensor want = tau.grad().narrow(1, 1, n - 1);  // [B, N−1]

  std::vector<float> d(b * (n - 1));
  FractionLossGradient(Values(z_edges_t), z_hat, n, d);
  ExpectCloseAbsolute("d_interior from [B, N-1] edge values", d, want, 0.0);
  std::fill(d.begin(), d.end(), 0.0f);
  FractionLossGradient(z_all, z_hat, n, d);
  ExpectCloseAbsolute("d_interior from [B, N+1] edge values", d, want, 0.0);
  // and nothing on τ_0, τ_N
  EXPECT_EQ(tau.grad().narrow(1, 0, 1).abs().max().item<float>(), 0.0f);
  EXPECT_EQ(tau.grad().narrow(1, n, 1).abs().max().item<float>(), 0.0f);
}

// The whole training path of ProposedStrategy::Objective in libtorch: a DSF
// network's torso embedding e of the states, the proposal's forward on it,
// z_edges and z_hat of the DSF network at the taken actions scalarized by
// w (no gradient), FractionLoss with the entropy bonus, backward; and the
// native FractionLossGradient and Backward on the same values. Every
// parameter's gradient within 1e-5 of its largest magnitude (measured: at
// most 4e-7).
TEST_F(FractionProposalTest, GradientsEqualLibtorchAutogradOfTheFractionLoss) {
  struct Case {
    int n;
    double entropy_coef;
  };
  for (const Case c : {Case{32, 0.0}, Case{32, 0.01}, Case{7, 0.5}}) {
    SCOPED_TRACE(::testing::Message()
                 << "N " << c.n << ", entropy_coef " << c.entropy_coef);
    const int b = 32, obs = 6, a = 5, d = 3, h = 64, hidden = 48;
    torch::manual_seed(c.n);
    DsfNetwork dsf(obs, a, d, DsfNetworkConfig{.hidden = h, .num_cosines = 16});
    Rng rng(100 + c.n);
    const torch::Tensor s =
        View(RandomVector(rng, b * obs, -2.0, 2.0), {b, obs});
    std::vector<int64_t> actions(b);
    for (int64_t& x : actions) x = rng.UniformInt(a);
    const torch::Tensor action = torch::tensor(actions, torch::kInt64);
    const torch::Tensor w = torch::tensor({0.5f, -0.3f, 0.8f});
    const torch::Tensor e = dsf->Embed(s);  // [B, H], requires grad

    FractionProposal proposal(Settings(h, hidden, c.n, b, c.entropy_coef));
    proposal.Reset(rng);
    FractionProposalNet net =
        TorchProposal(proposal.shape(), proposal.params());

    // libtorch: the oracle
    const ProposedFractions f = net->forward(e);
    const torch::Tensor z_edges = TakenScalarized(
        dsf, e, f.tau.narrow(1, 1, c.n - 1), action, w);  // [B, N−1]
    const torch::Tensor z_hat =
        TakenScalarized(dsf, e, f.tau_hat, action, w);  // [B, N]
    FractionLoss(f.tau, z_edges, z_hat, f.entropy, c.entropy_coef).backward();
    // nothing reached the torso (the embedding is read detached)
    for (const auto& p : dsf->named_parameters()) {
      EXPECT_FALSE(p.value().grad().defined()) << p.key();
    }

    // native, from the same embedding and quantile values
    const ProposalOutput& out = proposal.Forward(Values(e));
    ExpectForwardsEqual(out, f);
    std::vector<float> d_interior(b * (c.n - 1));
    FractionLossGradient(Values(z_edges), Values(z_hat), c.n, d_interior);
    proposal.Backward(d_interior);
    ExpectParametersClose(proposal.shape().mlp(), proposal.grad(), *net,
                          /*grads=*/true, 1e-5, /*relative=*/true);
  }
}

// One and two Adam steps of the proposal after that backward, against
// torch::optim::Adam as ProposedStrategy::BeginTask makes it (AdamOptions
// of the config's lr), at the default lr and at a large one.
TEST_F(FractionProposalTest, AdamStepsEqualTheTorchProposalOptimizer) {
  for (double lr : {FractionProposalConfig{}.lr, 1e-2}) {
    SCOPED_TRACE(::testing::Message() << "lr " << lr);
    const int b = 16, h = 24, hidden = 20, n = 8;
    FractionProposalSettings settings = Settings(h, hidden, n, b, 0.05);
    settings.lr = lr;
    FractionProposal proposal(settings);
    Rng rng(7);
    proposal.Reset(rng);
    FractionProposalNet net =
        TorchProposal(proposal.shape(), proposal.params());
    torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(lr));
    for (int step = 0; step < 2; ++step) {
      SCOPED_TRACE(::testing::Message() << "step " << step + 1);
      const std::vector<float> e = RandomVector(rng, b * h, 0.0, 2.0);
      const std::vector<float> z_edges = RandomVector(rng, b * (n - 1));
      const std::vector<float> z_hat = RandomVector(rng, b * n);
      adam.zero_grad();
      const ProposedFractions f = net->forward(View(e, {b, h}));
      FractionLoss(f.tau, View(z_edges, {b, n - 1}), View(z_hat, {b, n}),
                   f.entropy, settings.entropy_coef)
          .backward();
      adam.step();
      proposal.Forward(e);
      std::vector<float> d(b * (n - 1));
      FractionLossGradient(z_edges, z_hat, n, d);
      proposal.Backward(d);
      proposal.Step();
      ExpectParametersClose(proposal.shape().mlp(), proposal.params(), *net,
                            /*grads=*/false, 1e-6, /*relative=*/false);
    }
    EXPECT_EQ(proposal.adam().step, 2);
  }
}

// Rows whose masses sum past 1 in float: a net whose logits are its input
// (identity layers shifted to stay above the ReLUs), the last logit far
// below the others so that p_{N−1} is below float's rounding of the other
// masses' sum. Both implementations clamp τ_{N−1} to 1 there, and the
// forward and the gradients still agree with libtorch (measured: 7e-7 of
// each gradient's scale).
TEST_F(FractionProposalTest, EdgesWhoseMassesSumPastOneAreClamped) {
  const int n = 32, b = 256;
  const ProposalShape shape{.embedding = n, .hidden = n, .fractions = n};
  const MlpShape mlp = shape.mlp();
  std::vector<float> params(shape.NumParams(), 0.0f);
  for (int l = 0; l < 3; ++l) {
    for (int j = 0; j < n; ++j) {
      params[mlp.WeightOffset(l) + j * n + j] = 1.0f;
    }
    const float shift = l == 0 ? 10.0f : l == 1 ? 0.0f : -10.0f;
    for (int j = 0; j < n; ++j) params[mlp.BiasOffset(l) + j] = shift;
  }
  Rng rng(11);
  std::vector<float> logits = RandomVector(rng, b * n, 0.0, 8.0);
  for (int r = 0; r < b; ++r) logits[r * n + n - 1] = -9.9f;

  FractionProposal proposal(Settings(n, n, n, b, 0.01));
  std::copy(params.begin(), params.end(), proposal.params().begin());
  const ProposalOutput& out = proposal.Forward(logits);
  FractionProposalNet net = TorchProposal(shape, params);
  const torch::Tensor x = View(logits, {b, n});
  const ProposedFractions f = net->forward(x);
  // libtorch's own sums before the clamp, as forward forms them
  torch::Tensor torch_cum;
  {
    torch::NoGradGuard no_grad;
    const auto p = net->parameters();
    torch::Tensor z = x;
    for (int l = 0; l < 3; ++l) {
      z = torch::nn::functional::linear(z, p[2 * l], p[2 * l + 1]);
      if (l < 2) z = torch::relu(z);
    }
    torch_cum = torch::log_softmax(z, -1).exp().cumsum(-1);  // [B, N]
  }
  int both = 0;
  for (int r = 0; r < b; ++r) {
    const bool torch_over = torch_cum[r][n - 2].item<float>() > 1.0f;
    const bool native_over = out.cumulative()[r * (n - 1) + n - 2] > 1.0f;
    if (native_over) {
      EXPECT_EQ(out.tau()[r * (n + 1) + n - 1], 1.0f);
    }
    both += torch_over && native_over;
    for (int i = 0; i <= n; ++i) ASSERT_LE(out.tau()[r * (n + 1) + i], 1.0f);
  }
  // measured on the 2-core Xeon: 23 of the 256 rows (libtorch's sum
  // exceeds 1 in 46, the native one in 31)
  EXPECT_GT(both, 10) << "too few rows exercise the clamp";
  ExpectForwardsEqual(out, f);

  const std::vector<float> z_edges = RandomVector(rng, b * (n - 1));
  const std::vector<float> z_hat = RandomVector(rng, b * n);
  FractionLoss(f.tau, View(z_edges, {b, n - 1}), View(z_hat, {b, n}), f.entropy,
               0.01)
      .backward();
  std::vector<float> d(b * (n - 1));
  FractionLossGradient(z_edges, z_hat, n, d);
  proposal.Backward(d);
  ExpectParametersClose(mlp, proposal.grad(), *net, /*grads=*/true, 1e-5,
                        /*relative=*/true);
}

// Evaluate (s', acting) writes only its own output: a Backward after it
// is the Backward of the training Forward.
TEST_F(FractionProposalTest, EvaluateLeavesTheTrainingForwardAlone) {
  const int b = 8, h = 10, n = 6;
  FractionProposal proposal(Settings(h, 12, n, b, 0.1));
  Rng rng(5);
  proposal.Reset(rng);
  const std::vector<float> e = RandomVector(rng, b * h, 0.0, 1.0);
  const std::vector<float> d = RandomVector(rng, b * (n - 1));
  proposal.Forward(e);
  proposal.Backward(d);
  const std::vector<float> want(proposal.grad().begin(), proposal.grad().end());
  const std::vector<float> tau(proposal.output().tau().begin(),
                               proposal.output().tau().end());

  proposal.Forward(e);
  ProposalOutput other(proposal.shape(), 1);
  proposal.Evaluate(RandomVector(rng, h, 0.0, 1.0), other);
  EXPECT_EQ(other.rows(), 1);
  proposal.Backward(d);
  EXPECT_EQ(std::vector<float>(proposal.grad().begin(), proposal.grad().end()),
            want);
  EXPECT_EQ(std::vector<float>(proposal.output().tau().begin(),
                               proposal.output().tau().end()),
            tau);
}

// Shape violations abort through DSF_CHECK. The statements run only native
// code, so the child of a "fast" (fork) death test needs no libtorch; the
// death tests run first, while the process has one thread.
class FractionProposalDeathTest : public ::testing::Test {
 protected:
  void SetUp() override { GTEST_FLAG_SET(death_test_style, "fast"); }
};

TEST_F(FractionProposalDeathTest, BadShapesAbortWithTheSizes) {
  const int b = 4, h = 5, n = 3;
  FractionProposal proposal(Settings(h, 6, n, b));
  Rng rng(1);
  proposal.Reset(rng);
  const std::vector<float> e(b * h, 0.5f);
  // an embedding that is not whole rows of H, or more rows than B
  EXPECT_DEATH(proposal.Forward(std::vector<float>(b * h - 1, 0.5f)),
               "embedding has 19 floats: not a whole, non-zero number of rows "
               "of 5");
  EXPECT_DEATH(proposal.Forward(std::vector<float>{}),
               "embedding has 0 floats");
  EXPECT_DEATH(proposal.Forward(std::vector<float>((b + 1) * h, 0.5f)),
               "embedding has 5 rows, the ProposalOutput holds 4");
  // parameters of another net, an output of another shape
  ProposalOutput out(proposal.shape(), b);
  const std::vector<float> wrong(proposal.shape().NumParams() + 1);
  EXPECT_DEATH(ProposeFractions(proposal.shape(), wrong, e, out),
               "proposal params has 100 floats, the net \\(H 5, hidden 6, N "
               "3\\) has 99");
  ProposalOutput other(
      ProposalShape{.embedding = h, .hidden = 6, .fractions = n + 1}, b);
  EXPECT_DEATH(proposal.Evaluate(e, other), "made for another proposal shape");
  // backward before a forward, or with the wrong gradient shape
  EXPECT_DEATH(proposal.Backward(std::vector<float>(b * (n - 1))),
               "Backward before a Forward");
  proposal.Forward(e);
  EXPECT_DEATH(proposal.Backward(std::vector<float>(b * n)),
               "d_interior has 12 floats, the forward's interior edges are "
               "\\[4, 2\\]");
  // edge values of neither layout
  std::vector<float> d(b * (n - 1));
  EXPECT_DEATH(FractionLossGradient(std::vector<float>(b * n),
                                    std::vector<float>(b * n), n, d),
               "z_edges has 12 floats; with 4 rows of z_hat and N = 3 it must "
               "be \\[B, N−1\\] = 8 \\(the interior edges\\) or \\[B, N\\+1\\] "
               "= 16 \\(every edge\\)");
  EXPECT_DEATH(FractionLossGradient(std::vector<float>(b * (n - 1)),
                                    std::vector<float>(b * n - 1), n, d),
               "z_hat has 11 floats");
}

}  // namespace
}  // namespace dsf::native
