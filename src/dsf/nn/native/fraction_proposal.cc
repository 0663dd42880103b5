#include "dsf/nn/native/fraction_proposal.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

MlpShape ProposalShape::mlp() const {
  MlpShape s;
  s.in = embedding;
  s.hidden = hidden;
  s.hidden_layers = 2;
  s.out = fractions;
  return s;
}

void CheckProposalShape(const ProposalShape& shape) {
  DSF_CHECK_GE(shape.embedding, 1);
  DSF_CHECK_GE(shape.hidden, 1);
  DSF_CHECK_GE(shape.fractions, 1);
}

namespace {

// Rows of `width` floats in `values`; aborts with the sizes unless whole.
int RowsOf(std::span<const float> values, int width, const char* name) {
  DSF_CHECK_MSG(
      values.size() % static_cast<size_t>(width) == 0 && !values.empty(),
      name << " has " << values.size()
           << " floats: not a whole, non-zero number of rows of " << width
           << " (row-major [rows, " << width << "])");
  return static_cast<int>(values.size() / static_cast<size_t>(width));
}

}  // namespace

ProposalOutput::ProposalOutput(const ProposalShape& shape, int max_rows)
    : shape_(shape),
      n_(shape.fractions),
      max_rows_(max_rows),
      acts_(shape.mlp(), max_rows),
      log_p_(static_cast<size_t>(max_rows) * shape.fractions),
      p_(log_p_.size()),
      cum_(static_cast<size_t>(max_rows) * (shape.fractions - 1)),
      tau_(static_cast<size_t>(max_rows) * (shape.fractions + 1)),
      interior_(cum_.size()),
      tau_hat_(log_p_.size()),
      mass_(log_p_.size()),
      entropy_(max_rows) {
  CheckProposalShape(shape);
  DSF_CHECK_GE(max_rows, 1);
}

void ProposeFractions(const ProposalShape& shape, std::span<const float> params,
                      std::span<const float> embedding, ProposalOutput& out) {
  const MlpShape mlp = shape.mlp();
  DSF_CHECK_MSG(out.shape_ == shape,
                "the ProposalOutput was made for another proposal shape");
  DSF_CHECK_MSG(static_cast<int64_t>(params.size()) == mlp.NumParams(),
                "proposal params has " << params.size() << " floats, the net "
                                       << "(H " << shape.embedding
                                       << ", hidden " << shape.hidden << ", N "
                                       << shape.fractions << ") has "
                                       << mlp.NumParams());
  const int rows = RowsOf(embedding, shape.embedding, "embedding");
  DSF_CHECK_MSG(rows <= out.max_rows(),
                "embedding has " << rows << " rows, the ProposalOutput holds "
                                 << out.max_rows());
  const int n = shape.fractions;
  out.rows_ = rows;

  // logits [rows, N] = MLP(e) (e detached: nothing flows back into it)
  MlpHiddenForward(mlp, params, embedding.data(), rows, out.acts_);
  float* log_p = out.log_p_.data();
  MlpOutputForward(mlp, params, out.acts_.hidden(1), rows, log_p);

  for (int r = 0; r < rows; ++r) {
    float* lp = log_p + int64_t{r} * n;
    float* p = out.p_.data() + int64_t{r} * n;
    // log p = (logits − max) − log Σ exp(logits − max), in that order
    // (libtorch's log_softmax)
    float max = lp[0];
    for (int k = 1; k < n; ++k) max = std::max(max, lp[k]);
    double sum = 0.0;
    for (int k = 0; k < n; ++k) sum += std::exp(lp[k] - max);
    const float log_sum = static_cast<float>(std::log(sum));
    for (int k = 0; k < n; ++k) lp[k] = (lp[k] - max) - log_sum;
    // p = exp(log p); H = −Σ p log p
    double plogp = 0.0;
    for (int k = 0; k < n; ++k) {
      p[k] = std::exp(lp[k]);
      plogp += p[k] * lp[k];
    }
    out.entropy_[r] = -static_cast<float>(plogp);

    // τ_i = min(Σ_{j<i} p_j, 1) for i = 1..N−1, the sums in double
    float* cum = out.cum_.data() + int64_t{r} * (n - 1);
    float* interior = out.interior_.data() + int64_t{r} * (n - 1);
    float* tau = out.tau_.data() + int64_t{r} * (n + 1);
    double acc = 0.0;
    tau[0] = 0.0f;
    for (int i = 1; i < n; ++i) {
      acc += p[i - 1];
      cum[i - 1] = static_cast<float>(acc);
      interior[i - 1] = std::min(cum[i - 1], 1.0f);
      tau[i] = interior[i - 1];
    }
    tau[n] = 1.0f;
    // τ̂_k = (τ_k + τ_{k+1}) / 2 and the masses τ_{k+1} − τ_k
    float* tau_hat = out.tau_hat_.data() + int64_t{r} * n;
    float* mass = out.mass_.data() + int64_t{r} * n;
    for (int k = 0; k < n; ++k) {
      tau_hat[k] = 0.5f * (tau[k] + tau[k + 1]);
      mass[k] = tau[k + 1] - tau[k];
    }
  }
}

void FractionLossGradient(std::span<const float> z_edges,
                          std::span<const float> z_hat, int n,
                          std::span<float> d_interior) {
  DSF_CHECK_GE(n, 1);
  const int rows = RowsOf(z_hat, n, "z_hat");
  const size_t b = static_cast<size_t>(rows);
  const size_t interior = static_cast<size_t>(n - 1);
  // the interior edges, or all N+1 edges with the ends skipped
  DSF_CHECK_MSG(z_edges.size() == b * interior || z_edges.size() == b * (n + 1),
                "z_edges has " << z_edges.size() << " floats; with " << rows
                               << " rows of z_hat and N = " << n
                               << " it must be [B, N−1] = " << b * interior
                               << " (the interior edges) or [B, N+1] = "
                               << b * (n + 1) << " (every edge)");
  DSF_CHECK_MSG(d_interior.size() == b * interior,
                "d_interior has "
                    << d_interior.size()
                    << " floats, not [B, N−1] = " << b * interior);
  const bool all_edges = z_edges.size() != b * interior;
  const size_t stride = all_edges ? n + 1 : interior;
  const size_t first = all_edges ? 1 : 0;
  // (1/B) as mean's backward forms it, in float
  const float inv_b = 1.0f / static_cast<float>(rows);
  for (size_t r = 0; r < b; ++r) {
    const float* ze = z_edges.data() + r * stride + first;
    const float* zh = z_hat.data() + r * n;
    float* d = d_interior.data() + r * interior;
    // g_i = 2 F⁻¹(τ_i) − F⁻¹(τ̂_i) − F⁻¹(τ̂_{i−1}) (FQF Proposition 1)
    for (size_t i = 0; i < interior; ++i) {
      const float g = (2.0f * ze[i] - zh[i + 1]) - zh[i];
      d[i] = inv_b * g;
    }
  }
}

void FractionsBackward(const ProposalOutput& fwd,
                       std::span<const float> d_interior, double entropy_coef,
                       std::span<float> d_logits) {
  const int rows = fwd.rows();
  const int n = fwd.fractions();
  DSF_CHECK_MSG(rows >= 1, "FractionsBackward before a forward");
  DSF_CHECK_MSG(d_interior.size() == static_cast<size_t>(rows) * (n - 1),
                "d_interior has " << d_interior.size()
                                  << " floats, the forward's interior edges "
                                  << "are [" << rows << ", " << n - 1 << "]");
  DSF_CHECK_MSG(d_logits.size() == static_cast<size_t>(rows) * n,
                "d_logits has " << d_logits.size() << " floats, not [" << rows
                                << ", " << n << "]");
  DSF_CHECK_GE(entropy_coef, 0.0);
  // ∂L/∂H_b = −entropy_coef / B; through H = −Σ p log p that is +c/B on
  // p ⊙ log p
  const float dh = static_cast<float>(entropy_coef) / static_cast<float>(rows);
  const std::span<const float> cum = fwd.cumulative();
  const std::span<const float> p_all = fwd.p();
  const std::span<const float> lp_all = fwd.log_p();
  for (int r = 0; r < rows; ++r) {
    const float* d_tau = d_interior.data() + int64_t{r} * (n - 1);
    const float* c = cum.data() + int64_t{r} * (n - 1);
    const float* p = p_all.data() + int64_t{r} * n;
    const float* lp = lp_all.data() + int64_t{r} * n;
    float* dl = d_logits.data() + int64_t{r} * n;
    // ∂/∂p_j of Σ_i d_i min(Σ_{k<i} p_k, 1): the reversed cumulative sum of
    // the unclamped edges' gradients (in double, as cumsum's backward), then
    // the entropy's dh·log p_j; then through p = exp(log p) and the
    // entropy's p_j·dh: ∂/∂log p_j = p_j·∂/∂p_j + dh·p_j
    double acc = 0.0;
    double sum = 0.0;
    dl[n - 1] = (0.0f + dh * lp[n - 1]) * p[n - 1] + dh * p[n - 1];
    sum += dl[n - 1];
    for (int j = n - 2; j >= 0; --j) {
      if (c[j] <= 1.0f) acc += d_tau[j];
      const float dp = static_cast<float>(acc) + dh * lp[j];
      dl[j] = dp * p[j] + dh * p[j];
      sum += dl[j];
    }
    // log_softmax: ∂/∂logits_j = ∂/∂log p_j − p_j Σ_k ∂/∂log p_k
    const float s = static_cast<float>(sum);
    for (int j = 0; j < n; ++j) dl[j] -= p[j] * s;
  }
}

// ---------------------------------------------------------------------------

namespace {

ProposalShape ShapeOf(const FractionProposalSettings& s) {
  ProposalShape shape;
  shape.embedding = s.embedding_dim;
  shape.hidden = s.hidden;
  shape.fractions = s.num_fractions;
  return shape;
}

}  // namespace

FractionProposal::FractionProposal(const FractionProposalSettings& settings)
    : settings_(settings),
      shape_(ShapeOf(settings)),
      params_(shape_.NumParams()),
      grad_(shape_.NumParams()),
      adam_(shape_.NumParams()),
      train_(shape_, settings.batch_size),
      embedding_(static_cast<size_t>(settings.batch_size) *
                 settings.embedding_dim),
      d_logits_(static_cast<size_t>(settings.batch_size) *
                settings.num_fractions),
      d_hidden_(static_cast<size_t>(settings.batch_size) * settings.hidden),
      d_scratch_(d_hidden_.size()) {
  CheckProposalShape(shape_);
  DSF_CHECK_GE(settings.batch_size, 1);
  DSF_CHECK_GT(settings.lr, 0.0);
  DSF_CHECK_GE(settings.entropy_coef, 0.0);
}

void FractionProposal::Reset(Rng& rng) {
  InitMlp(shape_.mlp(), rng, params_);
  adam_.Reset();
}

const ProposalOutput& FractionProposal::Forward(
    std::span<const float> embedding) {
  ProposeFractions(shape_, params_, embedding, train_);
  std::copy(embedding.begin(), embedding.end(), embedding_.begin());
  return train_;
}

void FractionProposal::Evaluate(std::span<const float> embedding,
                                ProposalOutput& out) const {
  ProposeFractions(shape_, params_, embedding, out);
}

void FractionProposal::Backward(std::span<const float> d_interior) {
  const int rows = train_.rows();
  DSF_CHECK_MSG(rows >= 1, "FractionProposal::Backward before a Forward");
  const int n = shape_.fractions;
  const int h = shape_.hidden;
  const MlpShape mlp = shape_.mlp();
  const std::span<float> d_logits =
      std::span<float>(d_logits_).first(static_cast<size_t>(rows) * n);
  FractionsBackward(train_, d_interior, settings_.entropy_coef, d_logits);

  // the output layer: ∂W_2 [N, hidden] = d_logitsᵀ h_1, ∂b_2 = Σ_rows
  // d_logits, ∂h_1 [rows, hidden] = d_logits W_2
  const float* h1 = train_.acts_.hidden(1);
  Gemm(true, false, n, h, rows, 1.0f, d_logits.data(), h1, 0.0f,
       grad_.data() + mlp.WeightOffset(2));
  float* db = grad_.data() + mlp.BiasOffset(2);
  std::fill(db, db + n, 0.0f);
  for (int r = 0; r < rows; ++r) {
    Axpy(1.0f, d_logits.data() + int64_t{r} * n, db, n);
  }
  Gemm(false, false, rows, h, n, 1.0f, d_logits.data(),
       params_.data() + mlp.WeightOffset(2), 0.0f, d_hidden_.data());
  // the hidden layers, from the kept embedding
  MlpHiddenBackward(mlp, params_, embedding_.data(), rows, train_.acts_,
                    d_hidden_.data(), d_scratch_.data(), grad_);
}

void FractionProposal::Step() {
  AdamStep(settings_.adam, settings_.lr, grad_, adam_, params_);
}

}  // namespace dsf::native
