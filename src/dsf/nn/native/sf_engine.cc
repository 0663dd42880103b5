#include "dsf/nn/native/sf_engine.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "dsf/core/check.h"
#include "dsf/nn/native/kernels.h"

namespace dsf::native {

DSF_NATIVE_CLONES
float SfHuberTdLoss(std::span<const float> psi, std::span<const float> target,
                    std::span<const float> weights, double huber,
                    std::span<float> grad, std::span<float> td_abs) {
  const size_t b = weights.size();
  DSF_CHECK_GE(b, size_t{1});
  DSF_CHECK_EQ(psi.size() % b, size_t{0});
  const size_t d = psi.size() / b;
  DSF_CHECK_EQ(target.size(), psi.size());
  DSF_CHECK_EQ(grad.size(), psi.size());
  DSF_CHECK_EQ(td_abs.size(), b);
  DSF_CHECK_GE(huber, 0.0);
  const float kappa = static_cast<float>(huber);
  const float inv_b = 1.0f / static_cast<float>(b);
  double loss = 0.0;
  for (size_t r = 0; r < b; ++r) {
    // Σ_i Huber_κ(δ_ri), its gradient and Σ_i |δ_ri| for sample r.
    const float scale = weights[r] * inv_b;
    float row_loss = 0.0f;
    float row_abs = 0.0f;
    for (size_t i = 0; i < d; ++i) {
      const float delta = psi[r * d + i] - target[r * d + i];
      const float z = std::fabs(delta);
      float l, g;
      if (kappa == 0.0f || z < kappa) {
        l = 0.5f * delta * delta;
        g = delta;
      } else {
        l = kappa * (z - 0.5f * kappa);
        g = delta > 0.0f ? kappa : -kappa;
      }
      row_loss += l;
      row_abs += z;
      grad[r * d + i] = scale * g;
    }
    loss += static_cast<double>(row_loss) * weights[r];
    td_abs[r] = row_abs;
  }
  return static_cast<float>(loss / static_cast<double>(b));
}

// ---------------------------------------------------------------------------

namespace {

MlpShape ShapeOf(const SfEngineSettings& s) {
  MlpShape shape;
  shape.in = s.obs_dim;
  shape.hidden = s.hidden;
  shape.hidden_layers = s.hidden_layers;
  shape.out = s.num_actions * s.feature_dim;
  return shape;
}

}  // namespace

SfEngine::SfEngine(const SfEngineSettings& settings)
    : settings_(settings),
      shape_(ShapeOf(settings)),
      online_(shape_.NumParams()),
      target_(shape_.NumParams()),
      grad_(shape_.NumParams()),
      adam_(shape_.NumParams()),
      online_acts_(shape_, 2 * settings.batch_size),
      side_acts_(shape_, settings.batch_size),
      chunk_acts_(shape_, kLibraryChunk) {
  CheckMlpShape(shape_);
  DSF_CHECK_GE(settings.num_actions, 1);
  DSF_CHECK_GE(settings.feature_dim, 1);
  DSF_CHECK_GE(settings.batch_size, 1);
  DSF_CHECK_GE(settings.gamma, 0.0);
  DSF_CHECK_LE(settings.gamma, 1.0);
  DSF_CHECK_GE(settings.huber, 0.0);
  DSF_CHECK_GE(settings.target_every, 1);
  DSF_CHECK_GE(settings.library_cache_slots, 0);
  const int b = settings.batch_size;
  const int a = settings.num_actions;
  const int d = settings.feature_dim;
  const int h = settings.hidden;
  x2_.resize(size_t{2} * b * settings.obs_dim);
  w_weight_.resize(size_t{1} * a * h);
  w_bias_.resize(a);
  q_.resize(size_t{1} * b * a);
  next_action_.resize(b);
  next_action64_.resize(b);
  psi_target_.resize(size_t{1} * b * d);
  y_.resize(size_t{1} * b * d);
  psi_.resize(size_t{1} * b * d);
  g_.resize(size_t{1} * b * d);
  d_hidden_.resize(size_t{1} * b * h);
  d_scratch_.resize(size_t{1} * b * h);
  one_scratch_.resize(size_t{2} * h);
  chunk_x_.resize(size_t{1} * kLibraryChunk * settings.obs_dim);
  chunk_q_.resize(size_t{1} * kLibraryChunk * a);
  chunk_best_.resize(size_t{1} * kLibraryChunk * a);
  lib_best_.resize(size_t{1} * b * a);
  rows_.resize(b);
  const int64_t slots = settings.library_cache_slots;
  cache_values_.resize(static_cast<size_t>(slots * a));
  cache_state_.assign(static_cast<size_t>(slots), 0);
  cache_w_.resize(d);
  cache_library_.reserve(64);
}

namespace {
// cache_state_ values.
constexpr uint8_t kUnknown = 0;  // not computed for the cache's w, library
constexpr uint8_t kPending = 1;  // computed by the update in progress
constexpr uint8_t kValid = 2;
}  // namespace

void SfEngine::InvalidateLibraryCache() {
  std::fill(cache_state_.begin(), cache_state_.end(), kUnknown);
  cache_library_.clear();
}

void SfEngine::InvalidateLibraryCacheSlot(int64_t slot) {
  DSF_CHECK_MSG(slot >= 0 && slot < settings_.library_cache_slots,
                "slot " << slot << " outside [0, "
                        << settings_.library_cache_slots << ")");
  cache_state_[slot] = kUnknown;
}

void SfEngine::CheckCacheKey(std::span<const float> w,
                             std::span<const std::span<const float>> library) {
  bool same = cache_library_.size() == library.size() && !library.empty();
  for (size_t i = 0; same && i < library.size(); ++i) {
    same = cache_library_[i] == library[i].data();
  }
  same = same && std::equal(w.begin(), w.end(), cache_w_.begin());
  if (same) return;
  InvalidateLibraryCache();
  std::copy(w.begin(), w.end(), cache_w_.begin());
  // capacity reserved: allocates only for a library of more than 64
  for (const std::span<const float> p : library) {
    cache_library_.push_back(p.data());
  }
}

void SfEngine::Reset(Rng& rng) {
  InitMlp(shape_, rng, online_);
  target_ = online_;  // same size: no reallocation
  std::fill(grad_.begin(), grad_.end(), 0.0f);
  adam_.Reset();
  updates_ = 0;
}

float SfEngine::Update(const SfBatch& batch, std::span<const float> w,
                       std::span<const std::span<const float>> library,
                       std::span<float> td_abs) {
  const float loss = ComputeGradient(batch, w, library, td_abs);
  Step();
  return loss;
}

DSF_NATIVE_CLONES
void SfEngine::ScalarizedQ(std::span<const float> params, const float* h,
                           std::span<const float> w, int rows, float* q) {
  const int a = settings_.num_actions;
  const int d = settings_.feature_dim;
  const int hd = settings_.hidden;
  const int last = shape_.hidden_layers;
  const float* weight = params.data() + shape_.WeightOffset(last);  // [A·D, H]
  const float* bias = params.data() + shape_.BiasOffset(last);      // [A·D]
  // W_w [A, H] = Σ_i w_i W[a·D + i, :], b_w [A] = Σ_i w_i b[a·D + i]
  for (int act = 0; act < a; ++act) {
    float* row = w_weight_.data() + int64_t{act} * hd;
    std::fill(row, row + hd, 0.0f);
    float wb = 0.0f;
    for (int i = 0; i < d; ++i) {
      const int r = act * d + i;
      Axpy(w[i], weight + int64_t{r} * hd, row, hd);
      wb += w[i] * bias[r];
    }
    w_bias_[act] = wb;
  }
  // q [rows, A] = h W_wᵀ + b_w
  Gemm(false, true, rows, a, hd, 1.0f, h, w_weight_.data(), 0.0f, q);
  Bias(w_bias_.data(), q, rows, a);
}

void SfEngine::LibraryBest(std::span<const std::span<const float>> library,
                           std::span<const float> w, const float* next_obs,
                           const int* rows, int count) {
  const int o = settings_.obs_dim;
  const int a = settings_.num_actions;
  const int last_hidden = shape_.hidden_layers - 1;
  for (int k0 = 0; k0 < count; k0 += kLibraryChunk) {
    // Always kLibraryChunk rows, the unused ones zero: a row's values do
    // not depend on which rows share its chunk.
    const int n = std::min(kLibraryChunk, count - k0);
    std::fill(chunk_x_.begin(), chunk_x_.end(), 0.0f);
    for (int j = 0; j < n; ++j) {
      std::memcpy(chunk_x_.data() + int64_t{j} * o,
                  next_obs + int64_t{rows[k0 + j]} * o, sizeof(float) * o);
    }
    for (size_t i = 0; i < library.size(); ++i) {
      MlpHiddenForward(shape_, library[i], chunk_x_.data(), kLibraryChunk,
                       chunk_acts_);
      float* q = i == 0 ? chunk_best_.data() : chunk_q_.data();
      ScalarizedQ(library[i], chunk_acts_.hidden(last_hidden), w,
                  kLibraryChunk, q);
      if (i == 0) continue;
      for (size_t k = 0; k < chunk_q_.size(); ++k) {
        chunk_best_[k] = std::max(chunk_best_[k], chunk_q_[k]);
      }
    }
    for (int j = 0; j < n; ++j) {
      std::memcpy(lib_best_.data() + int64_t{rows[k0 + j]} * a,
                  chunk_best_.data() + int64_t{j} * a, sizeof(float) * a);
    }
  }
  library_rows_computed_ += count;
}

DSF_NATIVE_CLONES
void SfEngine::HeadAt(std::span<const float> params, const float* h,
                      const int64_t* action, float* out) {
  const int d = settings_.feature_dim;
  const int hd = settings_.hidden;
  const int last = shape_.hidden_layers;
  const float* weight = params.data() + shape_.WeightOffset(last);  // [A·D, H]
  const float* bias = params.data() + shape_.BiasOffset(last);      // [A·D]
  for (int r = 0; r < settings_.batch_size; ++r) {
    const int64_t row0 = action[r] * d;
    float* o = out + int64_t{r} * d;
    DotRows(weight + row0 * hd, d, h + int64_t{r} * hd, hd, o);
    for (int i = 0; i < d; ++i) o[i] += bias[row0 + i];
  }
}

DSF_NATIVE_CLONES
float SfEngine::ComputeGradient(const SfBatch& batch, std::span<const float> w,
                                std::span<const std::span<const float>> library,
                                std::span<float> td_abs) {
  const int b = settings_.batch_size;
  const int o = settings_.obs_dim;
  const int a = settings_.num_actions;
  const int d = settings_.feature_dim;
  const int hd = settings_.hidden;
  const int last_hidden = shape_.hidden_layers - 1;
  DSF_CHECK_EQ(batch.obs.size(), size_t{1} * b * o);
  DSF_CHECK_EQ(batch.next_obs.size(), size_t{1} * b * o);
  DSF_CHECK_EQ(batch.action.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(batch.phi.size(), size_t{1} * b * d);
  DSF_CHECK_EQ(batch.terminated.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(batch.weights.size(), static_cast<size_t>(b));
  DSF_CHECK_EQ(w.size(), static_cast<size_t>(d));
  DSF_CHECK_EQ(td_abs.size(), static_cast<size_t>(b));
  for (int r = 0; r < b; ++r) {
    DSF_CHECK_MSG(batch.action[r] >= 0 && batch.action[r] < a,
                  "action " << batch.action[r] << " outside [0, " << a << ")");
  }
  for (const std::span<const float> p : library) {
    DSF_CHECK_EQ(static_cast<int64_t>(p.size()), shape_.NumParams());
  }
  const bool cached = !batch.slot.empty() && !library.empty();
  if (!batch.slot.empty()) {
    DSF_CHECK_EQ(batch.slot.size(), static_cast<size_t>(b));
    DSF_CHECK_MSG(settings_.library_cache_slots > 0,
                  "a batch with replay slots needs library_cache_slots > 0");
    for (int r = 0; r < b; ++r) {
      DSF_CHECK_MSG(
          batch.slot[r] >= 0 && batch.slot[r] < settings_.library_cache_slots,
          "slot " << batch.slot[r] << " outside [0, "
                  << settings_.library_cache_slots << ")");
    }
  }

  // The online network on [s; s'] [2B, O] at once.
  std::memcpy(x2_.data(), batch.obs.data(), sizeof(float) * b * o);
  std::memcpy(x2_.data() + int64_t{b} * o, batch.next_obs.data(),
              sizeof(float) * b * o);
  MlpHiddenForward(shape_, online_, x2_.data(), 2 * b, online_acts_);
  const float* h_s = online_acts_.hidden(last_hidden);  // [B, H]
  const float* h_next = h_s + int64_t{b} * hd;          // [B, H]

  // a' = argmax_b max(ψ(s', b)ᵀw, L(s', b)) with L(s', b) = max_i
  // ψ_i(s', b)ᵀw over the library (Eq. 2; no library: the greedy action).
  ScalarizedQ(online_, h_next, w, b, q_.data());  // [B, A]
  if (cached) {
    // L of the slots not cached yet (each once), into the cache.
    CheckCacheKey(w, library);
    int count = 0;
    for (int r = 0; r < b; ++r) {
      uint8_t& state = cache_state_[batch.slot[r]];
      if (state != kUnknown) continue;
      state = kPending;
      rows_[count++] = r;
    }
    LibraryBest(library, w, batch.next_obs.data(), rows_.data(), count);
    for (int k = 0; k < count; ++k) {
      const int64_t slot = batch.slot[rows_[k]];
      std::memcpy(cache_values_.data() + slot * a,
                  lib_best_.data() + int64_t{rows_[k]} * a, sizeof(float) * a);
      cache_state_[slot] = kValid;
    }
  } else if (!library.empty()) {
    for (int r = 0; r < b; ++r) rows_[r] = r;
    LibraryBest(library, w, batch.next_obs.data(), rows_.data(), b);
  }
  if (!library.empty()) {
    for (int r = 0; r < b; ++r) {
      const float* lib = cached ? cache_values_.data() + batch.slot[r] * a
                                : lib_best_.data() + int64_t{r} * a;
      float* qr = q_.data() + int64_t{r} * a;
      for (int act = 0; act < a; ++act) qr[act] = std::max(qr[act], lib[act]);
    }
  }
  for (int r = 0; r < b; ++r) {
    const float* qr = q_.data() + int64_t{r} * a;
    int best = 0;
    for (int act = 1; act < a; ++act) {
      if (qr[act] > qr[best]) best = act;  // first maximum: lowest action
    }
    next_action_[r] = best;
    next_action64_[r] = best;
  }

  // y = φ + γ(1 − terminated) ψ_target(s', a')  [B, D]
  MlpHiddenForward(shape_, target_, batch.next_obs.data(), b, side_acts_);
  HeadAt(target_, side_acts_.hidden(last_hidden), next_action64_.data(),
         psi_target_.data());
  const float gamma = static_cast<float>(settings_.gamma);
  for (int r = 0; r < b; ++r) {
    const float discount = (1.0f - batch.terminated[r]) * gamma;
    for (int i = 0; i < d; ++i) {
      const int64_t k = int64_t{r} * d + i;
      y_[k] = batch.phi[k] + psi_target_[k] * discount;
    }
  }

  // The loss on δ = ψ_online(s, a) − y and ∂loss/∂ψ(s, a) [B, D]
  HeadAt(online_, h_s, batch.action.data(), psi_.data());
  const float loss =
      SfHuberTdLoss(psi_, y_, batch.weights, settings_.huber, g_, td_abs);

  // Output layer: only the taken action's D rows of each sample carry a
  // gradient; ∂h [B, H] = Σ_i g_bi W[a_b·D + i, :].
  const int last = shape_.hidden_layers;
  const float* weight = online_.data() + shape_.WeightOffset(last);
  float* d_weight = grad_.data() + shape_.WeightOffset(last);  // [A·D, H]
  float* d_bias = grad_.data() + shape_.BiasOffset(last);      // [A·D]
  std::fill(d_weight, d_weight + int64_t{a} * d * hd, 0.0f);
  std::fill(d_bias, d_bias + a * d, 0.0f);
  for (int r = 0; r < b; ++r) {
    const float* hr = h_s + int64_t{r} * hd;
    const float* g = g_.data() + int64_t{r} * d;
    const int64_t row0 = batch.action[r] * d;
    for (int i = 0; i < d; ++i) {
      d_bias[row0 + i] += g[i];
      Axpy(g[i], hr, d_weight + (row0 + i) * hd, hd);
    }
    CombineRows(weight + row0 * hd, g, d, hd,
                d_hidden_.data() + int64_t{r} * hd);
  }

  // Hidden layers, on the s rows of the stacked forward.
  MlpHiddenBackward(shape_, online_, x2_.data(), b, online_acts_,
                    d_hidden_.data(), d_scratch_.data(), grad_);
  return loss;
}

void SfEngine::Step() {
  if (settings_.grad_clip > 0.0) ClipGlobalNorm(settings_.grad_clip, grad_);
  const double lr = LinearDecayLr(settings_.lr, settings_.lr_end,
                                  settings_.lr_decay_updates, updates_);
  AdamStep(settings_.adam, lr, grad_, adam_, online_);
  ++updates_;
  // The target update after the updates_-th update (1-based).
  if (settings_.polyak) {
    PolyakAverage(settings_.polyak_rate, online_, target_);
  } else if (updates_ % settings_.target_every == 0) {
    std::copy(online_.begin(), online_.end(), target_.begin());
  }
}

void SfEngine::Psi(std::span<const float> obs, std::span<float> out) {
  DSF_CHECK_EQ(obs.size(), static_cast<size_t>(settings_.obs_dim));
  DSF_CHECK_EQ(static_cast<int64_t>(out.size()), int64_t{shape_.out});
  MlpForwardOne(shape_, online_, obs.data(), one_scratch_, out.data());
}

}  // namespace dsf::native
