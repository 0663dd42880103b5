// What the deep learners (SFDQN, DSFDQN) share: minibatch tensors, target
// network updates, seeding and (de)serialising modules and optimizers.
#ifndef DSF_AGENTS_DEEP_TRAINING_H_
#define DSF_AGENTS_DEEP_TRAINING_H_

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <istream>
#include <mutex>
#include <ostream>

#include "dsf/agents/learners.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

// Tensors viewing a sampled minibatch (no copy: valid while `batch` lives
// and is not refilled).
struct BatchTensors {
  torch::Tensor obs;         // [B, O] float
  torch::Tensor action;      // [B] int64
  torch::Tensor phi;         // [B, D] float
  torch::Tensor next_obs;    // [B, O] float
  torch::Tensor terminated;  // [B] float, 1 = no bootstrap
  torch::Tensor weights;     // [B] float importance weights (1 if uniform)
};
BatchTensors ViewBatch(const ReplayBuffer::Batch& batch, int obs_dim,
                       int feature_dim);

// θ' ← θ for every parameter and buffer. REQUIRES: same architecture.
void HardUpdate(torch::nn::Module& target, const torch::nn::Module& online);
// θ' ← (1 − rate) θ' + rate θ. REQUIRES: same architecture.
void PolyakUpdate(torch::nn::Module& target, const torch::nn::Module& online,
                  double rate);
// The target update of config after the `updates`-th update (1-based):
// Polyak every update, or a hard copy when updates % target_every == 0.
void UpdateTarget(const DeepTrainConfig& config, int64_t updates,
                  torch::nn::Module& target, const torch::nn::Module& online);

// The step size of config for the update after `updates` updates of a task
// (0-based): lr falling linearly to lr_end over lr_decay_updates, then
// lr_end; lr when lr_decay_updates is 0.
double ScheduledLearningRate(const DeepTrainConfig& config, int64_t updates);
// Sets the step size of every parameter group of an Adam optimizer.
void SetLearningRate(torch::optim::Adam& optimizer, double lr);

// Puts libtorch's global CPU generator back as it was when it goes out of
// scope: building a network to read or restore into draws initial weights,
// and reading must not move the stream later code depends on.
class PreserveTorchRng {
 public:
  PreserveTorchRng() : generator_(at::detail::getDefaultCPUGenerator()) {
    std::lock_guard<std::mutex> lock(generator_.mutex());
    state_ = generator_.get_state();
  }
  ~PreserveTorchRng() {
    std::lock_guard<std::mutex> lock(generator_.mutex());
    generator_.set_state(state_);
  }
  PreserveTorchRng(const PreserveTorchRng&) = delete;
  PreserveTorchRng& operator=(const PreserveTorchRng&) = delete;

 private:
  at::Generator generator_;
  at::Tensor state_;
};

// Seeds libtorch's global CPU generator (used by module initialisation)
// from (seed, task index), so each task's fresh network is reproducible.
void SeedTorchForTask(int64_t seed, int64_t task_index);

// A libtorch archive inside a dsf stream: a length-prefixed blob, so that
// several archives and other data can share one stream (libtorch's own
// reader wants a whole stream per archive). c10 errors become Status.
Status WriteArchive(
    const std::function<void(torch::serialize::OutputArchive&)>& fill,
    std::ostream& out);
Status ReadArchive(
    std::istream& in,
    const std::function<void(torch::serialize::InputArchive&)>& read);

// Module parameters and buffers, and optimizer state, as archives.
Status WriteModule(const torch::nn::Module& module, std::ostream& out);
Status ReadModule(std::istream& in, torch::nn::Module& module);
Status WriteOptimizer(const torch::optim::Optimizer& optimizer,
                      std::ostream& out);
Status ReadOptimizer(std::istream& in, torch::optim::Optimizer& optimizer);

}  // namespace dsf

#endif  // DSF_AGENTS_DEEP_TRAINING_H_
