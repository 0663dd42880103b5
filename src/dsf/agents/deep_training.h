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
#include <optional>
#include <ostream>
#include <string>
#include <string_view>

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
// The same tensors on `device` (copies; on the CPU the views themselves,
// no copy).
BatchTensors ToDevice(const BatchTensors& batch, torch::Device device);

// The device of a deep learner's torch engine, learner.<kind>.device
// (docs/design.md §9): "cpu" (the default), "cuda" (libtorch's current CUDA
// device) or "cuda:N". OK when this build can run `engine` there; otherwise
// an error naming the key, as `section`.device (section "learner.sfdqn"):
// a value that is none of those, a device other than the CPU with engine =
// "native" (the native engine is CPU only), "cuda" when libtorch has no
// usable CUDA device (torch::cuda::is_available() is false, as in Debian's
// CPU-only libtorch-dev; docs/design.md §11 says how to build against a
// CUDA libtorch), or cuda:N past the devices libtorch sees. The learners
// check it at construction, and ValidateLearner before a run, so a bad
// device never reaches libtorch.
Status CheckTorchDevice(std::string_view section, const std::string& device,
                        const std::string& engine);
// The torch::Device of such a value. REQUIRES: CheckTorchDevice accepts it.
torch::Device TorchDevice(const std::string& device);
// The device of a module's first parameter (then buffer); the CPU for a
// module without tensors.
torch::Device ModuleDevice(const torch::nn::Module& module);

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
// Its tensors are loaded onto `device` (nullopt: where they were written,
// the CPU for every archive WriteModule and WriteOptimizer write).
Status ReadArchive(
    std::istream& in,
    const std::function<void(torch::serialize::InputArchive&)>& read,
    std::optional<torch::Device> device = std::nullopt);

// Module parameters and buffers, and optimizer state, as archives. They
// are written from CPU copies wherever the tensors live, so that policy
// files and learner states are the same bytes for every device: the
// module's archive is byte for byte what Module::save writes of it on the
// CPU, an Adam's what Adam::save writes but keyed by each parameter's
// position rather than its address (deep_training.cc), so the same state
// is also the same bytes in every run. Reading loads each tensor onto the
// device of the module, or of the optimizer's first parameter: a file
// written on one device reads into a learner on any other.
Status WriteModule(const torch::nn::Module& module, std::ostream& out);
Status ReadModule(std::istream& in, torch::nn::Module& module);
Status WriteOptimizer(const torch::optim::Optimizer& optimizer,
                      std::ostream& out);
Status ReadOptimizer(std::istream& in, torch::optim::Optimizer& optimizer);

}  // namespace dsf

#endif  // DSF_AGENTS_DEEP_TRAINING_H_
