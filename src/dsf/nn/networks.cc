#include "dsf/nn/networks.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <numbers>
#include <sstream>

#include "dsf/core/check.h"
#include "dsf/distributional/fractions.h"

namespace dsf {
namespace {

// Aborts unless `t` is a float tensor whose sizes match `want`, where -1
// matches any size; the message shows the actual sizes.
void CheckShape(const torch::Tensor& t, std::initializer_list<int64_t> want,
                const char* name) {
  bool ok = t.defined() && t.scalar_type() == torch::kFloat &&
            t.dim() == static_cast<int64_t>(want.size());
  if (ok) {
    int64_t axis = 0;
    for (int64_t w : want) {
      if (w != -1 && t.size(axis) != w) ok = false;
      ++axis;
    }
  }
  if (ok) return;
  std::ostringstream expected;
  expected << "[";
  const char* sep = "";
  for (int64_t w : want) {
    expected << sep;
    if (w == -1) {
      expected << "*";
    } else {
      expected << w;
    }
    sep = ", ";
  }
  expected << "] float";
  std::ostringstream message;
  if (t.defined()) {
    message << name << " has shape " << t.sizes() << " " << t.scalar_type();
  } else {
    message << name << " is undefined";
  }
  message << "; expected " << expected.str();
  internal::CheckFailed(__FILE__, __LINE__, message.str());
}

}  // namespace

torch::Tensor CosineEmbedding(const torch::Tensor& tau, int n_cos) {
  CheckShape(tau, {-1, -1}, "tau");
  DSF_CHECK_GE(n_cos, 1);
  // i = 1..n_cos
  const torch::Tensor i = torch::arange(1, n_cos + 1, tau.options());  // [64]
  // cos(π i τ)
  const torch::Tensor angle =
      std::numbers::pi_v<float> * tau.unsqueeze(-1) * i;  // [B, N, 64]
  return torch::cos(angle);                               // [B, N, 64]
}

// ---------------------------------------------------------------------------

SfNetworkImpl::SfNetworkImpl(int obs_dim, int num_actions, int feature_dim,
                             const SfNetworkConfig& config)
    : obs_dim_(obs_dim),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      config_(config) {
  DSF_CHECK_GE(obs_dim, 1);
  DSF_CHECK_GE(num_actions, 1);
  DSF_CHECK_GE(feature_dim, 1);
  DSF_CHECK_GE(config.hidden, 1);
  DSF_CHECK_GE(config.hidden_layers, 1);
  // obs → H → ... → H → A·D
  int in = obs_dim;
  for (int layer = 0; layer < config.hidden_layers; ++layer) {
    mlp_->push_back(torch::nn::Linear(in, config.hidden));
    mlp_->push_back(torch::nn::ReLU());
    in = config.hidden;
  }
  mlp_->push_back(torch::nn::Linear(in, num_actions * feature_dim));
  register_module("mlp", mlp_);
}

torch::Tensor SfNetworkImpl::forward(const torch::Tensor& obs) {
  CheckShape(obs, {-1, obs_dim_}, "obs");
  const torch::Tensor out = mlp_->forward(obs);                // [B, A·D]
  return out.view({obs.size(0), num_actions_, feature_dim_});  // [B, A, D]
}

// ---------------------------------------------------------------------------

DsfNetworkImpl::DsfNetworkImpl(int obs_dim, int num_actions, int feature_dim,
                               const DsfNetworkConfig& config)
    : obs_dim_(obs_dim),
      num_actions_(num_actions),
      feature_dim_(feature_dim),
      config_(config) {
  DSF_CHECK_GE(obs_dim, 1);
  DSF_CHECK_GE(num_actions, 1);
  DSF_CHECK_GE(feature_dim, 1);
  DSF_CHECK_GE(config.hidden, 1);
  DSF_CHECK_GE(config.num_cosines, 1);
  const int h = config.hidden;
  torso_ = register_module("torso", torch::nn::Linear(obs_dim, h));
  tau_embedding_ = register_module("tau_embedding",
                                   torch::nn::Linear(config.num_cosines, h));
  hidden_ = register_module("hidden", torch::nn::Linear(h, h));
  head_ =
      register_module("head", torch::nn::Linear(h, num_actions * feature_dim));
}

torch::Tensor DsfNetworkImpl::Embed(const torch::Tensor& obs) {
  CheckShape(obs, {-1, obs_dim_}, "obs");
  return torch::relu(torso_->forward(obs));  // [B, H]
}

torch::Tensor DsfNetworkImpl::Quantiles(const torch::Tensor& embedding,
                                        const torch::Tensor& tau) {
  CheckShape(embedding, {-1, config_.hidden}, "embedding");
  CheckShape(tau, {embedding.size(0), -1}, "tau");
  const int64_t b = tau.size(0);
  const int64_t n = tau.size(1);
  // τ-embedding, ReLU(Linear(cos(π i τ)))
  // (rows flattened to [B·N, ·]: libtorch 1.13's Linear on 3-d inputs
  // measured 5-15x slower than on the same rows in 2-d)
  const int64_t h = config_.hidden;
  const torch::Tensor cos = CosineEmbedding(tau, config_.num_cosines)
                                .reshape({b * n, config_.num_cosines});
  // [B·N, 64]
  const torch::Tensor c =
      torch::relu(tau_embedding_->forward(cos));  // [B·N, H]
  // Hadamard product with the state embedding, then the hidden layer
  const torch::Tensor x =
      (embedding.unsqueeze(1) * c.view({b, n, h})).view({b * n, h});
  // [B·N, H]
  const torch::Tensor hid = torch::relu(hidden_->forward(x));  // [B·N, H]
  // D_τ(s, a) for every τ
  const torch::Tensor out = head_->forward(hid);        // [B·N, A·D]
  return out.view({b, n, num_actions_, feature_dim_});  // [B, N, A, D]
}

torch::Tensor DsfNetworkImpl::forward(const torch::Tensor& obs,
                                      const torch::Tensor& tau) {
  CheckShape(obs, {-1, obs_dim_}, "obs");
  CheckShape(tau, {obs.size(0), -1}, "tau");
  return Quantiles(Embed(obs), tau);  // [B, N, A, D]
}

// ---------------------------------------------------------------------------

FractionProposalNetImpl::FractionProposalNetImpl(
    int embedding_dim, const FractionProposalConfig& config)
    : embedding_dim_(embedding_dim), config_(config) {
  DSF_CHECK_GE(embedding_dim, 1);
  DSF_CHECK_GE(config.hidden, 1);
  DSF_CHECK_GE(config.num_fractions, 1);
  // H → 128 → 128 → N logits
  mlp_->push_back(torch::nn::Linear(embedding_dim, config.hidden));
  mlp_->push_back(torch::nn::ReLU());
  mlp_->push_back(torch::nn::Linear(config.hidden, config.hidden));
  mlp_->push_back(torch::nn::ReLU());
  mlp_->push_back(torch::nn::Linear(config.hidden, config.num_fractions));
  register_module("mlp", mlp_);
}

void ProposedFractionsInDouble(const torch::Tensor& tau,
                               std::span<double> edges,
                               std::span<double> midpoints) {
  DSF_CHECK_EQ(tau.dim(), 2);
  const int64_t b = tau.size(0), n = tau.size(1) - 1;
  DSF_CHECK_EQ(edges.size(), static_cast<size_t>(b * (n + 1)));
  DSF_CHECK_EQ(midpoints.size(), static_cast<size_t>(b * n));
  // (from any device: the risk operators run on the CPU)
  const torch::Tensor t = tau.to(torch::kCPU, torch::kFloat64).contiguous();
  const double* p = t.data_ptr<double>();
  std::copy(p, p + edges.size(), edges.begin());
  for (int64_t r = 0; r < b; ++r) {
    BinMidpoints(edges.subspan(r * (n + 1), n + 1),
                 midpoints.subspan(r * n, n));
  }
}

ProposedFractions FractionProposalNetImpl::forward(
    const torch::Tensor& embedding) {
  CheckShape(embedding, {-1, embedding_dim_}, "embedding");
  const int64_t n = config_.num_fractions;
  // the proposal net never trains the torso (FQF)
  const torch::Tensor logits = mlp_->forward(embedding.detach());  // [B, N]
  const torch::Tensor log_p = torch::log_softmax(logits, -1);      // [B, N]
  const torch::Tensor p = log_p.exp();                             // [B, N]
  // τ_k = Σ_{j<k} p_j, with the ends pinned to exactly 0 and 1
  const torch::Tensor cum = p.cumsum(-1);                              // [B, N]
  const torch::Tensor zeros = torch::zeros_like(cum.narrow(1, 0, 1));  // [B, 1]
  const torch::Tensor ones = torch::ones_like(zeros);                  // [B, 1]
  ProposedFractions out;
  // (the float sum of the first N−1 masses can round above 1)
  out.tau = torch::cat({zeros, cum.narrow(1, 0, n - 1).clamp_max(1.0), ones},
                       1);  // [B, N+1]
  // τ̂_k = (τ_k + τ_{k+1}) / 2
  out.tau_hat =
      0.5 * (out.tau.narrow(1, 0, n) + out.tau.narrow(1, 1, n));  // [B, N]
  // H(p) = −Σ p log p
  out.entropy = -(p * log_p).sum(-1);  // [B]
  return out;
}

}  // namespace dsf
