// What the deep learners (SFDQN, DSFDQN) share: minibatch tensors, the
// optimizer step with its learning-rate schedule and target network
// updates, seeding and (de)serialising modules and optimizers.
#ifndef DSF_AGENTS_DEEP_TRAINING_H_
#define DSF_AGENTS_DEEP_TRAINING_H_

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <istream>
#include <mutex>
#include <ostream>

#include "dsf/agents/deep_train_config.h"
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

// θ' ← θ for every parameter and buffer (a fresh target network, and the
// hard target update). REQUIRES: same architecture.
void HardUpdate(torch::nn::Module& target, const torch::nn::Module& online);

// The step size of config for the update after `updates` updates of a task
// (0-based): lr falling linearly to lr_end over lr_decay_updates, then
// lr_end; lr when lr_decay_updates is 0.
double ScheduledLearningRate(const DeepTrainConfig& config, int64_t updates);
// Sets the step size of every parameter group of an Adam optimizer.
void SetLearningRate(torch::optim::Adam& optimizer, double lr);

// The optimizer step of an update of a deep learner on its objective `loss`
// [], after `updates` earlier updates in the task (docs/design.md §5.2
// "Schedule"): zero the gradients of `optimizer` and `extra`, backpropagate
// `loss`, clip the gradient norm of online's parameters to config.grad_clip
// (when > 0), set optimizer's step size to ScheduledLearningRate(config,
// updates) (when lr_decay_updates > 0), step `optimizer`, then `extra` (the
// optimizer of modules beside the online network, as FQF's proposal net, at
// its own step size and unclipped; null when there are none), and last the
// target update of UpdateTarget(config, updates + 1, target, online).
void OptimizerStep(const DeepTrainConfig& config, int64_t updates,
                   const torch::Tensor& loss, torch::optim::Adam& optimizer,
                   torch::optim::Optimizer* extra, torch::nn::Module& online,
                   torch::nn::Module& target);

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
