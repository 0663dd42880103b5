#include "dsf/nn/native/dsf_engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

DsfRiskValues::DsfRiskValues(const DsfShape& shape, const BinWeightCache& risk,
                             int max_states)
    : shape_(shape), risk_(risk), k_(risk.size()) {
  DSF_CHECK_GE(k_, 1);
  const std::span<const double> c = risk.weights();
  uniform_ = risk.op().IsLinear() &&
             std::all_of(c.begin(), c.end(),
                         [&](double x) { return std::abs(x - c[0]) <= 1e-12; });
  weights_.assign(c.begin(), c.end());
  const int h = shape.hidden, a = shape.actions;
  mean_h_.resize(size_t{1} * max_states * h);
  w_weight_.resize(size_t{1} * a * h);
  w_bias_.resize(a);
  if (!uniform_) q_.resize(size_t{1} * max_states * k_ * shape.out());
  column_.resize(k_);
  z_.resize(k_);
  z64_.resize(k_);
}

DSF_NATIVE_CLONES
void DsfRiskValues::Compute(std::span<const float> params, const float* h,
                            int states, std::span<const float> w,
                            float* values) {
  const int a = shape_.actions, d = shape_.features, hd = shape_.hidden;
  const int k = k_;
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_LE(int64_t{states} * hd, static_cast<int64_t>(mean_h_.size()));
  const float* head_w = params.data() + shape_.WeightOffset(DsfShape::kHead);
  const float* head_b = params.data() + shape_.BiasOffset(DsfShape::kHead);
  if (uniform_) {
    // the mean over K commutes with the affine head: W_w [A, H] = Σ_i w_i
    // W_o[a·D + i], b_w [A], values = mean_k(h) W_wᵀ + b_w
    for (int act = 0; act < a; ++act) {
      float* row = w_weight_.data() + int64_t{act} * hd;
      std::fill(row, row + hd, 0.0f);
      float wb = 0.0f;
      for (int i = 0; i < d; ++i) {
        const int r = act * d + i;
        Axpy(w[i], head_w + int64_t{r} * hd, row, hd);
        wb += w[i] * head_b[r];
      }
      w_bias_[act] = wb;
    }
    const float inv_k = 1.0f / static_cast<float>(k);
    for (int s = 0; s < states; ++s) {
      float* m = mean_h_.data() + int64_t{s} * hd;
      const float* hs = h + int64_t{s} * k * hd;
      std::copy(hs, hs + hd, m);
      for (int q = 1; q < k; ++q) Axpy(1.0f, hs + int64_t{q} * hd, m, hd);
#pragma omp simd
      for (int j = 0; j < hd; ++j) m[j] *= inv_k;
    }
    Gemm(false, true, states, a, hd, 1.0f, mean_h_.data(), w_weight_.data(),
         0.0f, values);  // [B, A]
    Bias(w_bias_.data(), values, states, a);
    return;
  }
  // every action's quantiles [B·K, A·D]
  DsfHeadAll(shape_, params, h, states * k, q_.data());
  const int out = shape_.out();
  const bool linear = risk_.op().IsLinear();
  for (int s = 0; s < states; ++s) {
    const float* qs = q_.data() + int64_t{s} * k * out;  // [K, A·D]
    for (int act = 0; act < a; ++act) {
      // z [K] = Σ_i w_i sort_k(D_k,i): monotone rearrangement per feature
      std::fill(z_.begin(), z_.end(), 0.0f);
      for (int i = 0; i < d; ++i) {
        for (int q = 0; q < k; ++q) {
          column_[q] = qs[int64_t{q} * out + act * d + i];
        }
        std::sort(column_.begin(), column_.end());
        for (int q = 0; q < k; ++q) z_[q] += w[i] * column_[q];
      }
      float v;
      if (linear) {
        v = 0.0f;
        for (int q = 0; q < k; ++q) v += weights_[q] * z_[q];
      } else {
        // mean-variance: the operator itself on the sorted column
        for (int q = 0; q < k; ++q) z64_[q] = z_[q];
        v = static_cast<float>(risk_.Evaluate(z64_));
      }
      values[int64_t{s} * a + act] = v;
    }
  }
}

// ---------------------------------------------------------------------------

namespace {

DsfShape ShapeOf(const DsfEngineSettings& s) {
  return {.obs = s.obs_dim,
          .actions = s.num_actions,
          .features = s.feature_dim,
          .hidden = s.hidden,
          .cosines = s.num_cosines};
}

// rows × the n midpoints (2k+1)/2n in float, as MidpointRows.
void FillMidpoints(int rows, int n, std::vector<float>& out) {
  out.resize(size_t{1} * rows * n);
  for (int r = 0; r < rows; ++r) {
    for (int k = 0; k < n; ++k) {
      out[size_t{1} * r * n + k] = (2.0f * k + 1.0f) / (2.0f * n);
    }
  }
}

// U(0,1) draws of rng in memory order, as FillUniform.
void FillUniform(Rng& rng, std::span<float> out) {
  for (float& x : out) x = static_cast<float>(rng.Uniform());
}

}  // namespace

DsfEngine::DsfEngine(const DsfEngineSettings& settings,
                     const BinWeightCache& eval_risk)
    : settings_(settings),
      shape_(ShapeOf(settings)),
      loss_shape_{.batch = settings.batch_size,
                  .fractions = settings.num_quantiles,
                  .targets = settings.target_quantiles,
                  .features = settings.feature_dim},
      online_(shape_.NumParams()),
      target_(shape_.NumParams()),
      grad_(shape_.NumParams()),
      adam_(shape_.NumParams()),
      train_acts_(shape_, settings.batch_size * settings.num_quantiles),
      side_acts_(shape_,
                 settings.batch_size * std::max(settings.eval_quantiles,
                                                settings.target_quantiles)),
      backward_(shape_, settings.batch_size,
                settings.batch_size * settings.num_quantiles),
      risk_values_(shape_, eval_risk, settings.batch_size) {
  CheckDsfShape(shape_);
  const int b = settings.batch_size, n = settings.num_quantiles,
            m = settings.target_quantiles, k = settings.eval_quantiles;
  DSF_CHECK_GE(b, 1);
  DSF_CHECK_GE(n, 1);
  DSF_CHECK_GE(m, 1);
  DSF_CHECK_GE(k, 1);
  DSF_CHECK_EQ(eval_risk.size(), k);
  DSF_CHECK_GE(settings.gamma, 0.0);
  DSF_CHECK_LE(settings.gamma, 1.0);
  DSF_CHECK_GE(settings.kappa, 0.0);
  DSF_CHECK_GE(settings.target_every, 1);
  const int o = settings.obs_dim, a = settings.num_actions,
            d = settings.feature_dim, h = settings.hidden;
  x2_.resize(size_t{2} * b * o);
  e2_.resize(size_t{2} * b * h);
  e_side_.resize(size_t{1} * b * h);
  FillMidpoints(b, k, eval_tau_);
  FillMidpoints(b, n, tau_hat_);
  FillMidpoints(b, m, target_tau_);
  mass_.assign(size_t{1} * b * m, 1.0f / static_cast<float>(m));
  values_.resize(size_t{1} * b * a);
  values_other_.resize(size_t{1} * b * a);
  next_action_.resize(b);
  next_q_.resize(size_t{1} * b * m * d);
  y_.resize(size_t{1} * b * m * d);
  pred_.resize(size_t{1} * b * n * d);
  g_.resize(size_t{1} * b * n * d);
  loss_scratch_.resize(loss_shape_.ScratchSize());
  if (settings.proposed) {
    DSF_CHECK_EQ(m, n);
    DSF_CHECK_EQ(k, n);
    FractionProposalSettings ps;
    ps.embedding_dim = h;
    ps.hidden = settings.proposal_hidden;
    ps.num_fractions = n;
    ps.batch_size = b;
    ps.lr = settings.proposal_lr;
    ps.entropy_coef = settings.entropy_coef;
    ps.adam = settings.adam;
    proposal_ = std::make_unique<FractionProposal>(ps);
    next_out_ = std::make_unique<ProposalOutput>(proposal_->shape(), b);
    side_out_ = std::make_unique<ProposalOutput>(proposal_->shape(), b);
    q_all_.resize(size_t{1} * b * n * shape_.out());
    edges64_.resize(n + 1);
    mids64_.resize(n);
    c64_.resize(n);
    c_.resize(n);
    column_.resize(n);
    z_.resize(n);
    z64_.resize(n);
    edge_q_.resize(size_t{1} * b * (n - 1) * d);
    z_edges_.resize(size_t{1} * b * (n - 1));
    z_hat_.resize(size_t{1} * b * n);
    d_interior_.resize(size_t{1} * b * (n - 1));
  }
}

FractionProposal& DsfEngine::proposal() {
  DSF_CHECK_MSG(proposal_ != nullptr,
                "the engine's fractions are not proposed");
  return *proposal_;
}

const FractionProposal& DsfEngine::proposal() const {
  DSF_CHECK_MSG(proposal_ != nullptr,
                "the engine's fractions are not proposed");
  return *proposal_;
}

void DsfEngine::Reset(Rng& rng) {
  InitDsfNet(shape_, rng, online_);
  target_ = online_;  // same size: no reallocation
  std::fill(grad_.begin(), grad_.end(), 0.0f);
  adam_.Reset();
  updates_ = 0;
  if (proposal_ != nullptr) proposal_->Reset(rng);
}

void DsfEngine::set_lr(double lr) {
  DSF_CHECK_GT(lr, 0.0);
  settings_.lr = lr;
}

double DsfEngine::Update(
    const DsfBatch& batch, std::span<const float> w,
    std::span<const std::span<const float>> library, Rng& rng,
    std::span<float> sample_loss,
    std::span<const std::span<const float>> library_proposals) {
  const double loss =
      ComputeGradient(batch, w, library, rng, sample_loss, library_proposals);
  Step();
  return loss;
}

void DsfEngine::Values(std::span<const float> params, const float* e,
                       std::span<const float> w, float* values) {
  const int b = settings_.batch_size, k = settings_.eval_quantiles;
  // the K midpoints are every state's: one τ-embedding for all B states
  DsfFeaturesSharedFractions(shape_, params, e, eval_tau_.data(), b, k,
                             side_acts_);
  risk_values_.Compute(params, side_acts_.features(), b, w, values);
}

DSF_NATIVE_CLONES
void DsfEngine::ValuesAt(std::span<const float> params, const float* e,
                         const ProposalOutput& at, std::span<const float> w,
                         float* values) {
  const int b = settings_.batch_size, n = settings_.num_quantiles,
            a = settings_.num_actions, d = settings_.feature_dim;
  const int out = shape_.out();
  // the quantiles at each row's proposed midpoints [B·N, A·D]
  DsfFeatures(shape_, params, e, at.tau_hat().data(), b, n, side_acts_);
  DsfHeadAll(shape_, params, side_acts_.features(), b * n, q_all_.data());
  const RiskOperator& risk = risk_values_.risk().op();
  const bool linear = risk.IsLinear();
  const std::span<const float> tau = at.tau();  // [B, N+1]
  for (int r = 0; r < b; ++r) {
    // the row's edges in double, their midpoints (ProposedFractionsInDouble)
    for (int q = 0; q <= n; ++q) edges64_[q] = tau[size_t{1} * r * (n + 1) + q];
    for (int q = 0; q < n; ++q) {
      mids64_[q] = 0.5 * (edges64_[q] + edges64_[q + 1]);
    }
    if (linear) {
      risk.BinWeights(edges64_, mids64_, c64_);
      for (int q = 0; q < n; ++q) c_[q] = static_cast<float>(c64_[q]);
    }
    const float* qr = q_all_.data() + int64_t{r} * n * out;  // [N, A·D]
    for (int act = 0; act < a; ++act) {
      // z [N] = Σ_i w_i sort_k(D_k,i)
      std::fill(z_.begin(), z_.end(), 0.0f);
      for (int i = 0; i < d; ++i) {
        for (int q = 0; q < n; ++q)
          column_[q] = qr[int64_t{q} * out + act * d + i];
        std::sort(column_.begin(), column_.end());
        for (int q = 0; q < n; ++q) z_[q] += w[i] * column_[q];
      }
      float v;
      if (linear) {
        v = 0.0f;
        for (int q = 0; q < n; ++q) v += z_[q] * c_[q];
      } else {
        for (int q = 0; q < n; ++q) z64_[q] = z_[q];
        v = static_cast<float>(risk.Evaluate(z64_, edges64_, mids64_));
      }
      values[int64_t{r} * a + act] = v;
    }
  }
}

double DsfEngine::ComputeGradient(
    const DsfBatch& batch, std::span<const float> w,
    std::span<const std::span<const float>> library, Rng& rng,
    std::span<float> sample_loss,
    std::span<const std::span<const float>> library_proposals) {
  const int b = settings_.batch_size, o = settings_.obs_dim,
            a = settings_.num_actions, d = settings_.feature_dim,
            h = settings_.hidden, n = settings_.num_quantiles,
            m = settings_.target_quantiles;
  DSF_CHECK_EQ(batch.obs.size(), size_t{1} * b * o);
  DSF_CHECK_EQ(batch.next_obs.size(), size_t{1} * b * o);
  DSF_CHECK_EQ(batch.action.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(batch.phi.size(), size_t{1} * b * d);
  DSF_CHECK_EQ(batch.terminated.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(batch.weights.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(sample_loss.size(), static_cast<size_t>(b));
  for (const std::span<const float> p : library) {
    DSF_CHECK_EQ(static_cast<int64_t>(p.size()), shape_.NumParams());
  }
  const bool proposed = proposal_ != nullptr;
  if (proposed) {
    DSF_CHECK_EQ(library_proposals.size(), library.size());
    for (const std::span<const float> p : library_proposals) {
      DSF_CHECK_EQ(static_cast<int64_t>(p.size()),
                   proposal_->shape().NumParams());
    }
  }

  // The online torso on [s; s'] [2B, O] at once.
  std::memcpy(x2_.data(), batch.obs.data(), sizeof(float) * b * o);
  std::memcpy(x2_.data() + int64_t{b} * o, batch.next_obs.data(),
              sizeof(float) * b * o);
  DsfTorso(shape_, online_, x2_.data(), 2 * b, e2_.data());
  const float* e_s = e2_.data();                      // [B, H]
  const float* e_next = e2_.data() + int64_t{b} * h;  // [B, H]

  // D_τ̂(s, a) [B, N, D] at the training fractions (Appendix F.2).
  if (proposed) {
    // the online proposal for s, read from the torso embedding (detached)
    const ProposalOutput& train =
        proposal_->Forward(std::span<const float>(e_s, size_t{1} * b * h));
    std::ranges::copy(train.tau_hat(), tau_hat_.begin());
  } else if (settings_.sampled) {
    FillUniform(rng, tau_hat_);
  }
  DsfFeatures(shape_, online_, e_s, tau_hat_.data(), b, n, train_acts_);
  DsfHeadTaken(shape_, online_, train_acts_.features(), b, n,
               batch.action.data(), pred_.data());

  // a' = argmax_b max_P φ[D_P(s', b)ᵀw] (Algorithm 1, line 15; DGPI over
  // the library)
  const std::span<const float> next_e(e_next, size_t{1} * b * h);
  if (proposed) {
    proposal_->Evaluate(next_e, *next_out_);
    ValuesAt(online_, e_next, *next_out_, w, values_.data());  // [B, A]
  } else {
    Values(online_, e_next, w, values_.data());  // [B, A]
  }
  if (proposed) {
    for (size_t li = 0; li < library.size(); ++li) {
      // each finished network at its own proposal for s'
      const std::span<const float> params = library[li];
      DsfTorso(shape_, params, batch.next_obs.data(), b, e_side_.data());
      ProposeFractions(proposal_->shape(), library_proposals[li], e_side_,
                       *side_out_);
      ValuesAt(params, e_side_.data(), *side_out_, w, values_other_.data());
      for (size_t i = 0; i < values_.size(); ++i) {
        values_[i] = std::max(values_[i], values_other_[i]);
      }
    }
  } else if (!library.empty()) {
    // the finished networks stacked (nn/native/dsf_stack.h): one torso
    // product, their τ-embeddings of the K midpoints kept from the last
    // update whose library had these values
    const std::span<const float> mid(eval_tau_.data(),
                                     settings_.eval_quantiles);
    if (!library_stack_.Holds(library, mid)) {
      library_stack_.Assign(shape_, library, mid, b);
    }
    library_stack_.Torso(batch.next_obs.data(), b);
    for (int li = 0; li < library_stack_.size(); ++li) {
      risk_values_.Compute(library_stack_.params(li),
                           library_stack_.Features(li, b), b, w,
                           values_other_.data());
      for (size_t i = 0; i < values_.size(); ++i) {
        values_[i] = std::max(values_[i], values_other_[i]);
      }
    }
  }
  for (int r = 0; r < b; ++r) {
    const float* v = values_.data() + int64_t{r} * a;
    int best = 0;
    for (int act = 1; act < a; ++act) {
      if (v[act] > v[best]) best = act;  // first maximum: lowest action
    }
    next_action_[r] = best;
  }

  // y = φ + γ(1 − terminated) D_target,τ'(s', a')  [B, M, D]
  if (proposed) {
    // the online proposal for s', with its bin masses
    std::ranges::copy(next_out_->tau_hat(), target_tau_.begin());
    std::ranges::copy(next_out_->mass(), mass_.begin());
  } else if (settings_.sampled) {
    FillUniform(rng, target_tau_);
  }
  DsfTorso(shape_, target_, batch.next_obs.data(), b, e_side_.data());
  DsfFeatures(shape_, target_, e_side_.data(), target_tau_.data(), b, m,
              side_acts_);
  DsfHeadTaken(shape_, target_, side_acts_.features(), b, m,
               next_action_.data(), next_q_.data());
  const float gamma = static_cast<float>(settings_.gamma);
  for (int r = 0; r < b; ++r) {
    const float discount = gamma * (1.0f - batch.terminated[r]);
    const float* phi = batch.phi.data() + int64_t{r} * d;
    for (int j = 0; j < m; ++j) {
      const int64_t off = (int64_t{r} * m + j) * d;
      for (int i = 0; i < d; ++i)
        y_[off + i] = phi[i] + discount * next_q_[off + i];
    }
  }

  // The quantile loss (line 16) and its gradient at D(s, a).
  const double loss =
      DsfTdLoss(settings_.loss, loss_shape_, pred_, tau_hat_, y_, mass_, w,
                batch.weights, settings_.kappa, sample_loss, g_, loss_scratch_);

  // Back through the online network on the s rows.
  DsfBackwardTaken(shape_, online_, x2_.data(), e_s, b, n, batch.action.data(),
                   train_acts_, g_.data(), backward_, grad_);

  if (proposed && n > 1) {
    // The fraction loss (FQF Proposition 1) on Z = Dᵀw of the taken action:
    // the online network at the interior edges [B, N−1] and at τ̂ [B, N]
    const ProposalOutput& train = proposal_->output();
    DsfFeatures(shape_, online_, e_s, train.interior().data(), b, n - 1,
                side_acts_);
    DsfHeadTaken(shape_, online_, side_acts_.features(), b, n - 1,
                 batch.action.data(), edge_q_.data());
    for (int64_t r = 0; r < int64_t{b} * (n - 1); ++r) {
      z_edges_[r] = Dot(edge_q_.data() + r * d, w.data(), d);
    }
    for (int64_t r = 0; r < int64_t{b} * n; ++r) {
      z_hat_[r] = Dot(pred_.data() + r * d, w.data(), d);
    }
    FractionLossGradient(z_edges_, z_hat_, n, d_interior_);
    proposal_->Backward(d_interior_);
  } else if (proposed) {
    // one fraction: no interior edge, only the entropy bonus (0 for N = 1)
    proposal_->Backward(d_interior_);
  }
  return loss;
}

void DsfEngine::Step() {
  if (settings_.grad_clip > 0.0) ClipGlobalNorm(settings_.grad_clip, grad_);
  const double lr = LinearDecayLr(settings_.lr, settings_.lr_end,
                                  settings_.lr_decay_updates, updates_);
  AdamStep(settings_.adam, lr, grad_, adam_, online_);
  if (proposal_ != nullptr) proposal_->Step();
  ++updates_;
  // The target update after the updates_-th update (1-based).
  if (settings_.polyak) {
    PolyakAverage(settings_.polyak_rate, online_, target_);
  } else if (updates_ % settings_.target_every == 0) {
    std::copy(online_.begin(), online_.end(), target_.begin());
  }
}

}  // namespace dsf::native
