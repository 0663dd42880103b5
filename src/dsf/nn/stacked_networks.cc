#include "dsf/nn/stacked_networks.h"

#include <ATen/Parallel.h>  // at::internal::GRAIN_SIZE
#include <c10/core/InferenceMode.h>

#include <utility>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// Makes `t` a float tensor of `sizes`, reusing its storage when it is large
// enough (resize_ keeps the allocation), so the out= kernels below never
// see a mismatched output and never reallocate once warmed up.
void Reserve(torch::Tensor& t, at::IntArrayRef sizes) {
  if (!t.defined()) {
    t = torch::empty(sizes, torch::kFloat32);
  } else if (t.sizes() != sizes) {
    t.resize_(sizes);
  }
}

// Aborts unless t is a float tensor of `dim` axes whose axis `axis` has
// size `size` (size -1: any).
void CheckInput(const torch::Tensor& t, int64_t dim, int64_t axis, int64_t size,
                const char* name) {
  DSF_CHECK_MSG(t.defined() && t.scalar_type() == torch::kFloat32 &&
                    t.dim() == dim && (size < 0 || t.size(axis) == size),
                name << " has shape "
                     << (t.defined() ? t.sizes() : at::IntArrayRef{})
                     << "; expected " << dim << " float axes with axis " << axis
                     << " of size " << size);
}

// The linear layer y = x Wᵀ + b as a stacked slot pair: weight [P, in, out]
// (Wᵀ) and bias [P, 1, out], zero.
std::pair<torch::Tensor, torch::Tensor> StackedLinear(
    int num_networks, const torch::Tensor& weight) {
  const int64_t out = weight.size(0);
  const int64_t in = weight.size(1);
  return {torch::zeros({num_networks, in, out}, torch::kFloat32),
          torch::zeros({num_networks, 1, out}, torch::kFloat32)};
}

// Slot p of a stacked layer ← (weight [out, in], bias [out]).
void CopyLinear(int p, const torch::Tensor& weight, const torch::Tensor& bias,
                torch::Tensor& stacked_w, torch::Tensor& stacked_b) {
  stacked_w[p].copy_(weight.t());  // [in, out]
  stacked_b[p][0].copy_(bias);     // [out]
}

// One stacked layer, out = [ReLU](bias + x · w). When one slot's output is
// below ATen's parallel grain (B = 1 acting), it runs slot by slot: each op
// then stays on the calling thread exactly as P separate forwards would,
// whereas one op over the whole stack crosses the grain and pays a parallel
// region per op (measured here on a loaded 2-core machine, P = 16, B = 1:
// 30 ms with 2 intra-op threads against 2.5 ms slot by slot).
void StackedLayer(torch::Tensor& out, const torch::Tensor& bias,
                  const torch::Tensor& x, const torch::Tensor& w, bool relu) {
  const int64_t p = w.size(0);
  if (out.size(1) * out.size(2) <= at::internal::GRAIN_SIZE) {
    for (int64_t i = 0; i < p; ++i) {
      torch::Tensor o = out[i];                  // [R, n]
      torch::addmm_out(o, bias[i], x[i], w[i]);  // [R, n]
      if (relu) torch::relu_(o);                 // [R, n]
    }
    return;
  }
  // One baddbmm above it. Spreading the P sgemms over the intra-op threads
  // with at::parallel_for was tried and measured 2-5x slower here (P = 16,
  // B = 256, 2 threads: SF 46 -> 212 ms, DSF 340 -> 650 ms).
  torch::baddbmm_out(out, bias, x, w);  // [P, R, n]
  if (relu) torch::relu_(out);          // [P, R, n]
}

const torch::Tensor& Param(const torch::nn::Module& m, const char* name) {
  const torch::Tensor* p = m.named_parameters().find(name);
  DSF_CHECK_MSG(p != nullptr, "network has no parameter " << name);
  return *p;
}

}  // namespace

// ---------------------------------------------------------------------------

StackedSfNetworks::StackedSfNetworks(int num_networks, const SfNetwork& like)
    : num_networks_(num_networks),
      obs_dim_(like->obs_dim()),
      num_actions_(like->num_actions()),
      feature_dim_(like->feature_dim()) {
  DSF_CHECK_GE(num_networks, 1);
  c10::InferenceMode guard;
  // parameters() lists (weight, bias) per Linear, input layer first
  const std::vector<torch::Tensor> params = like->parameters();
  DSF_CHECK_EQ(params.size() % 2, 0u);
  for (size_t l = 0; l < params.size(); l += 2) {
    auto [w, b] = StackedLinear(num_networks, params[l]);
    weight_.push_back(std::move(w));
    bias_.push_back(std::move(b));
    act_.emplace_back();
  }
  DSF_CHECK_EQ(weight_.front().size(1), obs_dim_);
  DSF_CHECK_EQ(weight_.back().size(2), num_actions_ * feature_dim_);
}

bool StackedSfNetworks::Matches(const SfNetwork& net) const {
  if (net->obs_dim() != obs_dim_ || net->num_actions() != num_actions_ ||
      net->feature_dim() != feature_dim_) {
    return false;
  }
  const std::vector<torch::Tensor> params = net->parameters();
  if (params.size() != 2 * weight_.size()) return false;
  for (size_t l = 0; l < weight_.size(); ++l) {
    const torch::Tensor& w = params[2 * l];  // [out, in]
    if (w.dim() != 2 || w.size(0) != weight_[l].size(2) ||
        w.size(1) != weight_[l].size(1)) {
      return false;
    }
  }
  return true;
}

void StackedSfNetworks::Set(int p, const SfNetwork& net) {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_networks_);
  DSF_CHECK_MSG(Matches(net), "network architecture differs from the stack");
  c10::InferenceMode guard;
  const std::vector<torch::Tensor> params = net->parameters();
  for (size_t l = 0; l < weight_.size(); ++l) {
    CopyLinear(p, params[2 * l], params[2 * l + 1], weight_[l], bias_[l]);
  }
}

torch::Tensor StackedSfNetworks::Forward(const torch::Tensor& obs) {
  CheckInput(obs, 2, 1, obs_dim_, "obs");
  const int64_t b = obs.size(0);
  const int64_t p = num_networks_;
  DSF_CHECK_GE(b, 1);
  c10::InferenceMode guard;
  // the observations are shared by every slot: a stride-0 view, no copy
  torch::Tensor x = obs.unsqueeze(0).expand({p, b, obs_dim_});  // [P, B, O]
  const size_t layers = weight_.size();
  for (size_t l = 0; l < layers; ++l) {
    // y = x Wᵀ + b for all P at once, ReLU between layers
    Reserve(act_[l], {p, b, weight_[l].size(2)});
    StackedLayer(act_[l], bias_[l], x, weight_[l],
                 /*relu=*/l + 1 < layers);  // [P, B, out]
    x = act_[l];
  }
  return act_.back().view({p, b, num_actions_, feature_dim_});  // [P, B, A, D]
}

// ---------------------------------------------------------------------------

StackedDsfNetworks::StackedDsfNetworks(int num_networks, const DsfNetwork& like)
    : num_networks_(num_networks),
      obs_dim_(like->obs_dim()),
      num_actions_(like->num_actions()),
      feature_dim_(like->feature_dim()),
      hidden_(like->hidden()) {
  DSF_CHECK_GE(num_networks, 1);
  c10::InferenceMode guard;
  const torch::nn::Module& m = *like;
  num_cosines_ = static_cast<int>(Param(m, "tau_embedding.weight").size(1));
  std::tie(torso_w_, torso_b_) =
      StackedLinear(num_networks, Param(m, "torso.weight"));
  std::tie(embed_w_, embed_b_) =
      StackedLinear(num_networks, Param(m, "tau_embedding.weight"));
  std::tie(hidden_w_, hidden_b_) =
      StackedLinear(num_networks, Param(m, "hidden.weight"));
  std::tie(head_w_, head_b_) =
      StackedLinear(num_networks, Param(m, "head.weight"));
}

bool StackedDsfNetworks::Matches(const DsfNetwork& net) const {
  return net->obs_dim() == obs_dim_ && net->num_actions() == num_actions_ &&
         net->feature_dim() == feature_dim_ && net->hidden() == hidden_ &&
         Param(*net, "tau_embedding.weight").size(1) == num_cosines_;
}

void StackedDsfNetworks::Set(int p, const DsfNetwork& net) {
  DSF_CHECK_GE(p, 0);
  DSF_CHECK_LT(p, num_networks_);
  DSF_CHECK_MSG(Matches(net), "network architecture differs from the stack");
  c10::InferenceMode guard;
  const torch::nn::Module& m = *net;
  CopyLinear(p, Param(m, "torso.weight"), Param(m, "torso.bias"), torso_w_,
             torso_b_);
  CopyLinear(p, Param(m, "tau_embedding.weight"),
             Param(m, "tau_embedding.bias"), embed_w_, embed_b_);
  CopyLinear(p, Param(m, "hidden.weight"), Param(m, "hidden.bias"), hidden_w_,
             hidden_b_);
  CopyLinear(p, Param(m, "head.weight"), Param(m, "head.bias"), head_w_,
             head_b_);
}

torch::Tensor StackedDsfNetworks::Embed(const torch::Tensor& obs) {
  CheckInput(obs, 2, 1, obs_dim_, "obs");
  const int64_t b = obs.size(0);
  const int64_t p = num_networks_;
  DSF_CHECK_GE(b, 1);
  c10::InferenceMode guard;
  // e = ReLU(torso(obs)), the observations shared by every slot
  const torch::Tensor x =
      obs.unsqueeze(0).expand({p, b, obs_dim_});  // [P, B, O]
  Reserve(e_, {p, b, hidden_});
  StackedLayer(e_, torso_b_, x, torso_w_, /*relu=*/true);  // [P, B, H]
  return e_;
}

torch::Tensor StackedDsfNetworks::TauEmbedding(const torch::Tensor& tau) {
  CheckInput(tau, 2, 0, -1, "tau");
  const int64_t t = tau.size(0);
  const int64_t k = tau.size(1);
  const int64_t p = num_networks_;
  c10::InferenceMode guard;
  // cos(π i τ) once, shared by every slot
  const torch::Tensor cos =
      CosineEmbedding(tau, num_cosines_)
          .view({1, t * k, num_cosines_})
          .expand({p, t * k, num_cosines_});  // [P, T·K, n]
  // c = ReLU(Linear(cos)) per slot
  Reserve(c_, {p, t * k, hidden_});
  StackedLayer(c_, embed_b_, cos, embed_w_, /*relu=*/true);  // [P, T·K, H]
  return c_.view({p, t, k, hidden_});                        // [P, T, K, H]
}

torch::Tensor StackedDsfNetworks::SlotTauEmbedding(const torch::Tensor& tau) {
  CheckInput(tau, 3, 0, num_networks_, "tau");
  const int64_t p = num_networks_;
  const int64_t b = tau.size(1);
  const int64_t k = tau.size(2);
  c10::InferenceMode guard;
  const torch::Tensor cos =
      CosineEmbedding(tau.reshape({p * b, k}), num_cosines_)
          .view({p, b * k, num_cosines_});  // [P, B·K, n]
  // c = ReLU(Linear(cos)) per slot
  Reserve(c_, {p, b * k, hidden_});
  StackedLayer(c_, embed_b_, cos, embed_w_, /*relu=*/true);  // [P, B·K, H]
  return c_.view({p, b, k, hidden_});                        // [P, B, K, H]
}

torch::Tensor StackedDsfNetworks::Quantiles(const torch::Tensor& e,
                                            const torch::Tensor& c) {
  const int64_t p = num_networks_;
  CheckInput(e, 3, 2, hidden_, "e");
  CheckInput(c, 4, 3, hidden_, "c");
  DSF_CHECK_EQ(e.size(0), p);
  DSF_CHECK_EQ(c.size(0), p);
  const int64_t b = e.size(1);
  const int64_t t = c.size(1);
  const int64_t k = c.size(2);
  DSF_CHECK_MSG(t == b || t == 1, "c has " << t << " rows of fractions for "
                                           << b << " observations");
  const int64_t ad = static_cast<int64_t>(num_actions_) * feature_dim_;
  c10::InferenceMode guard;
  // Hadamard product of the state and τ embeddings
  Reserve(x_, {p, b, k, hidden_});
  if (b * k * hidden_ <= at::internal::GRAIN_SIZE) {
    // slot by slot below the grain, as StackedLayer
    for (int64_t i = 0; i < p; ++i) {
      torch::Tensor xi = x_[i];
      torch::mul_out(xi, e[i].view({b, 1, hidden_}), c[i]);  // [B, K, H]
    }
  } else {
    torch::mul_out(x_, e.view({p, b, 1, hidden_}), c);  // [P, B, K, H]
  }
  // h = ReLU(hidden(x))
  Reserve(h_, {p, b * k, hidden_});
  StackedLayer(h_, hidden_b_, x_.view({p, b * k, hidden_}), hidden_w_,
               /*relu=*/true);  // [P, B·K, H]
  // D_τ = head(h)
  Reserve(out_, {p, b * k, ad});
  StackedLayer(out_, head_b_, h_, head_w_, /*relu=*/false);  // [P, B·K, A·D]
  return out_.view({p, b, k, num_actions_, feature_dim_});   // [P, B, K, A, D]
}

torch::Tensor StackedDsfNetworks::Forward(const torch::Tensor& obs,
                                          const torch::Tensor& tau) {
  CheckInput(obs, 2, 1, obs_dim_, "obs");
  CheckInput(tau, 2, 0, -1, "tau");
  DSF_CHECK_MSG(tau.size(0) == obs.size(0) || tau.size(0) == 1,
                "tau has " << tau.size(0) << " rows for " << obs.size(0)
                           << " observations");
  const torch::Tensor e = Embed(obs);         // [P, B, H]
  const torch::Tensor c = TauEmbedding(tau);  // [P, T, K, H]
  return Quantiles(e, c);                     // [P, B, K, A, D]
}

}  // namespace dsf
