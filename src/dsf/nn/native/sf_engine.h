// The native SFDQN update (docs/design.md §5.1, §10): what SfdqnLearner's
// libtorch update does (agents/sfdqn.cc, agents/deep_training.cc), on
// buffers allocated once, with direct sgemm calls and fused loops.
//
// One update on a minibatch of B transitions (s, a, φ, s', terminated,
// importance weight):
//   a'  = argmax_b max_i ψ_i(s', b)ᵀw over the library networks and the
//         online one (the online one alone: its greedy action), lowest
//         action among ties, with the output layer scalarized by w;
//   y   = φ + γ(1 − terminated) ψ_target(s', a');
//   δ   = ψ_online(s, a) − y;
//   loss = (1/B) Σ_b weight_b Σ_i Huber_κ(δ_bi)  (SfHuberTdLoss);
// then the gradient through the online MLP, clipping by global norm,
// Adam at the scheduled step size, and the target update (Polyak every
// update, or a hard copy every target_every updates).
//
// The online network runs once on [s; s'] stacked (2B rows share its
// weights); ψ_online(s, a) and ψ_target(s', a') compute only the D rows
// of the chosen action's head; the output layer's gradient is written only
// where the taken actions' rows are. No heap allocation after the
// constructor (sf_engine_allocation_test.cc).
//
// The library's share of a', L(s', b) = max_i ψ_i(s', b)ᵀw, is frozen
// while w and the library are: with library_cache_slots > 0 and the
// batch's replay slots given, L is kept per slot, computed the first time
// a slot is sampled and reused until InvalidateLibraryCache (w or the
// library changed; it is also detected from w and the library's addresses)
// or InvalidateLibraryCacheSlot (the slot was overwritten). L of a row is
// always computed the same way, kLibraryChunk rows per matrix product with
// the rest of the chunk zero, cached or not, so cached and uncached
// updates agree bit for bit (sf_engine_test.cc), and a cache rebuilt after
// a resume holds what the lost one did.
#ifndef DSF_NN_NATIVE_SF_ENGINE_H_
#define DSF_NN_NATIVE_SF_ENGINE_H_

#include <cstdint>
#include <span>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/nn/native/mlp.h"
#include "dsf/nn/native/optim.h"

namespace dsf::native {

// The per-feature Huber TD loss of SfTdLoss (agents/sfdqn.h) and its
// gradient: with δ = psi − target,
//   loss = (1/B) Σ_b weights_b Σ_i Huber_κ(δ_bi),
//   Huber_κ(x) = x²/2 for |x| < κ, κ(|x| − κ/2) beyond (torch::huber_loss);
//   κ = 0: x²/2 everywhere;
//   grad_bi = ∂loss/∂psi_bi = weights_b / B · clamp(δ_bi, −κ, κ) (δ_bi
//   when κ = 0);
//   td_abs_b = Σ_i |δ_bi| (the new priorities).
// REQUIRES: psi, target, grad [B·D]; weights, td_abs [B]; huber >= 0.
// Returns the loss.
float SfHuberTdLoss(std::span<const float> psi, std::span<const float> target,
                    std::span<const float> weights, double huber,
                    std::span<float> grad, std::span<float> td_abs);

// Everything one SFDQN update needs to know (SfdqnConfig and the
// environment's EnvSpec).
struct SfEngineSettings {
  int obs_dim = 1;        // O
  int num_actions = 1;    // A
  int feature_dim = 1;    // D
  int hidden = 256;       // H, every hidden layer
  int hidden_layers = 2;  // L ReLU hidden layers
  int batch_size = 256;   // B, transitions per update
  double gamma = 0.9;     // discount of the TD target
  double huber = 1.0;     // κ of the per-feature Huber loss; 0 = squared
  double lr = 1e-3;       // Adam step size (at the start of the schedule)
  double lr_end = 1e-4;   // step size after lr_decay_updates updates
  int64_t lr_decay_updates = 0;  // linear decay length; 0 = constant lr
  double grad_clip = 0.0;        // largest global L2 norm; 0 = no clipping
  bool polyak = false;           // Polyak target averaging, else hard copies
  double polyak_rate = 0.005;  // θ' ← (1 − rate) θ' + rate θ each update
  int64_t target_every = 500;  // hard: updates between target copies
  AdamSettings adam;           // torch's Adam defaults
  // Replay slots whose library values L(s', ·) [A] are cached for GPI
  // target actions (the replay capacity); 0 = no cache.
  int64_t library_cache_slots = 0;
};

// Rows per matrix product of the library's forward for GPI targets.
inline constexpr int kLibraryChunk = 16;

// Views of a minibatch (ReplayBuffer::Batch's arrays), B rows.
struct SfBatch {
  std::span<const float> obs;         // [B·O]
  std::span<const int64_t> action;    // [B] in [0, A)
  std::span<const float> phi;         // [B·D]
  std::span<const float> next_obs;    // [B·O]
  std::span<const float> terminated;  // [B] 1 = no bootstrap
  std::span<const float> weights;     // [B] importance weights
  // [B] replay slots in [0, library_cache_slots) naming each row's
  // transition, for the library cache; empty: no cache.
  std::span<const int64_t> slot = {};
};

// The online and target networks of one task, their gradient and Adam
// state, and every buffer an update uses. Not thread-safe.
class SfEngine {
 public:
  // Allocates everything. REQUIRES: every size >= 1, gamma in [0, 1],
  // huber >= 0, target_every >= 1.
  explicit SfEngine(const SfEngineSettings& settings);

  // A fresh task: online parameters drawn from rng (InitMlp), the target a
  // copy of them, a fresh Adam, no updates.
  void Reset(Rng& rng);

  // One update: ComputeGradient, then Step. Returns the loss.
  float Update(const SfBatch& batch, std::span<const float> w,
               std::span<const std::span<const float>> library,
               std::span<float> td_abs);

  // The target action a', the TD target y, the loss, td_abs [B] and the
  // gradient of the loss in grad(). `library`: the parameters of earlier
  // networks of this shape (empty for the online network's own greedy a').
  // REQUIRES: batch of batch_size rows; w [D]; each library entry
  // NumParams() long.
  float ComputeGradient(const SfBatch& batch, std::span<const float> w,
                        std::span<const std::span<const float>> library,
                        std::span<float> td_abs);

  // Clips grad() (grad_clip > 0), takes an Adam step at the scheduled step
  // size for the update after updates() updates, counts the update and
  // updates the target network.
  void Step();

  // Forgets every cached library value (w or the library changed, the
  // replay buffer was replaced), or that of one slot (its transition was
  // overwritten). REQUIRES: 0 <= slot < library_cache_slots.
  void InvalidateLibraryCache();
  void InvalidateLibraryCacheSlot(int64_t slot);
  // Rows whose library values were computed since construction (cache
  // misses, or every row of every uncached update with a library).
  int64_t library_rows_computed() const { return library_rows_computed_; }

  // ψ(s, ·) [A·D] (action, feature) of the online network for one
  // observation obs [O], for acting.
  void Psi(std::span<const float> obs, std::span<float> out);

  const SfEngineSettings& settings() const { return settings_; }
  const MlpShape& shape() const { return shape_; }
  // Parameters in mlp.h's flat layout; writable for checkpoints and tests.
  std::span<float> online() { return online_; }
  std::span<const float> online() const { return online_; }
  std::span<float> target() { return target_; }
  std::span<const float> target() const { return target_; }
  std::span<float> grad() { return grad_; }
  std::span<const float> grad() const { return grad_; }
  AdamState& adam() { return adam_; }
  const AdamState& adam() const { return adam_; }
  // Updates since Reset (counts target copies and the schedule).
  int64_t updates() const { return updates_; }
  void set_updates(int64_t updates) { updates_ = updates; }
  // What the last ComputeGradient used: a' [B] and y [B·D].
  std::span<const int> next_action() const { return next_action_; }
  std::span<const float> td_target() const { return y_; }

 private:
  // q [rows, A] = h W_wᵀ + b_w for last hidden activations h [rows, H],
  // with the output layer of `params` contracted with w first (W_w [A, H],
  // b_w [A]).
  void ScalarizedQ(std::span<const float> params, const float* h,
                   std::span<const float> w, int rows, float* q);
  // lib_best_ row rows[k] = max_i ψ_i(s'_{rows[k]}, ·)ᵀw [A] over the
  // library for k < count, kLibraryChunk rows per forward.
  void LibraryBest(std::span<const std::span<const float>> library,
                   std::span<const float> w, const float* next_obs,
                   const int* rows, int count);
  // Invalidates the cache unless w and the library are those it holds.
  void CheckCacheKey(std::span<const float> w,
                     std::span<const std::span<const float>> library);
  // out [B·D] = ψ(·, action_b) of `params` from last hidden activations h
  // [B, H]: only the D rows of each sample's action.
  void HeadAt(std::span<const float> params, const float* h,
              const int64_t* action, float* out);

  SfEngineSettings settings_;
  MlpShape shape_;
  std::vector<float> online_;  // [P]
  std::vector<float> target_;  // [P]
  std::vector<float> grad_;    // [P]
  AdamState adam_;
  int64_t updates_ = 0;

  MlpActivations online_acts_;          // 2B rows: s, then s'
  MlpActivations side_acts_;            // B rows: the target net on s'
  std::vector<float> x2_;               // [2B, O] s then s'
  std::vector<float> w_weight_;         // [A, H]
  std::vector<float> w_bias_;           // [A]
  std::vector<float> q_;                // [B, A]
  std::vector<int> next_action_;        // [B]
  std::vector<int64_t> next_action64_;  // [B]
  std::vector<float> psi_target_;       // [B·D]
  std::vector<float> y_;                // [B·D]
  std::vector<float> psi_;              // [B·D]
  std::vector<float> g_;                // [B·D] ∂loss/∂ψ(s, a)
  std::vector<float> d_hidden_;         // [B, H]
  std::vector<float> d_scratch_;        // [B, H]
  std::vector<float> one_scratch_;      // [2H] batch-1 forward

  // The library's values L(s', ·): of this update's rows, and per slot.
  MlpActivations chunk_acts_;             // kLibraryChunk rows
  std::vector<float> chunk_x_;            // [kLibraryChunk, O]
  std::vector<float> chunk_q_;            // [kLibraryChunk, A]
  std::vector<float> chunk_best_;         // [kLibraryChunk, A]
  std::vector<float> lib_best_;           // [B, A]
  std::vector<int> rows_;                 // [B] rows to compute
  std::vector<float> cache_values_;       // [slots, A]
  std::vector<uint8_t> cache_state_;      // [slots] kUnknown, kPending, kValid
  std::vector<float> cache_w_;            // [D] w of the cached values
  std::vector<const float*> cache_library_;  // their library's parameters
  int64_t library_rows_computed_ = 0;
};

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_SF_ENGINE_H_
