// The native engine's optimisation (docs/design.md §5.1, §5.2 "Schedule"):
// Adam, gradient clipping by global norm, the step-size schedule and the
// target-network updates, as loops over the flat float32 parameter
// buffers of nn/native/mlp.h. Each matches its libtorch counterpart in
// agents/deep_training.cc to float rounding (checked in optim_test.cc).
#ifndef DSF_NN_NATIVE_OPTIM_H_
#define DSF_NN_NATIVE_OPTIM_H_

#include <cstdint>
#include <span>
#include <vector>

namespace dsf::native {

// torch::optim::AdamOptions' defaults (no weight decay, no amsgrad).
struct AdamSettings {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

// Adam's moments of one flat parameter buffer, and its step count t.
struct AdamState {
  explicit AdamState(int64_t num_params)
      : m(num_params, 0.0f), v(num_params, 0.0f) {}
  // Back to a fresh optimizer: zero moments, t = 0.
  void Reset();
  std::vector<float> m;  // first moment
  std::vector<float> v;  // second moment
  int64_t step = 0;
};

// One step of torch::optim::Adam (libtorch 1.13): t ← t + 1,
//   m ← β1 m + (1 − β1) g,   v ← β2 v + (1 − β2) g²,
//   θ ← θ − lr / (1 − β1^t) · m / (√v / √(1 − β2^t) + ε),
// so ε is added after v's bias correction, as torch (and not the Adam
// paper's ε̂ form) does. One difference: a moment that falls below 1e-30
// becomes 0. The moments of a parameter whose gradient stays 0 (a dead
// ReLU's weights) decay geometrically through float's subnormal range,
// where each multiply costs a microcode assist (~100 cycles); on the main
// job's SF update that made Adam a third of the update's time. The step
// such a moment would have added is below lr·1e-22.
// REQUIRES: grad, params and the moments the same length.
void AdamStep(const AdamSettings& settings, double lr,
              std::span<const float> grad, AdamState& state,
              std::span<float> params);

// ‖grad‖₂, accumulated in double.
double GlobalNorm(std::span<const float> grad);

// torch::nn::utils::clip_grad_norm_ over the whole buffer: grad ← grad ·
// min(1, max_norm / (‖grad‖₂ + 1e-6)). Returns ‖grad‖₂ before clipping.
// REQUIRES: max_norm > 0.
double ClipGlobalNorm(double max_norm, std::span<float> grad);

// θ' ← (1 − rate) θ' + rate θ (a Polyak target update).
void PolyakAverage(double rate, std::span<const float> online,
                   std::span<float> target);

// The step size for the update after `updates` updates of a task
// (0-based): lr falling linearly to lr_end over decay_updates updates, then
// lr_end; lr when decay_updates <= 0 (DeepTrainConfig's schedule,
// agents/deep_train_config.h).
double LinearDecayLr(double lr, double lr_end, int64_t decay_updates,
                     int64_t updates);

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_OPTIM_H_
