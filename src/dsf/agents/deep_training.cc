#include "dsf/agents/deep_training.h"

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include "dsf/core/check.h"

namespace dsf {

BatchTensors ViewBatch(const ReplayBuffer::Batch& batch, int obs_dim,
                       int feature_dim) {
  const int64_t b = batch.size;
  DSF_CHECK_GE(batch.obs.size(), static_cast<size_t>(b * obs_dim));
  const auto f = torch::kFloat32;
  auto view = [](const auto& v) {
    return const_cast<void*>(static_cast<const void*>(v.data()));
  };
  BatchTensors t;
  t.obs = torch::from_blob(view(batch.obs), {b, obs_dim}, f);
  t.action = torch::from_blob(view(batch.action), {b}, torch::kInt64);
  t.phi = torch::from_blob(view(batch.phi), {b, feature_dim}, f);
  t.next_obs = torch::from_blob(view(batch.next_obs), {b, obs_dim}, f);
  t.terminated = torch::from_blob(view(batch.terminated), {b}, f);
  t.weights = torch::from_blob(view(batch.weights), {b}, f);
  return t;
}

namespace {

// Pairs of (target, online) tensors: parameters then buffers.
template <typename F>
void ForEachPair(torch::nn::Module& target, const torch::nn::Module& online,
                 F f) {
  std::vector<torch::Tensor> tp = target.parameters();
  const std::vector<torch::Tensor> op = online.parameters();
  DSF_CHECK_EQ(tp.size(), op.size());
  for (size_t i = 0; i < tp.size(); ++i) {
    DSF_CHECK_MSG(tp[i].sizes() == op[i].sizes(),
                  "target and online networks differ in shape");
    f(tp[i], op[i]);
  }
  std::vector<torch::Tensor> tb = target.buffers();
  const std::vector<torch::Tensor> ob = online.buffers();
  DSF_CHECK_EQ(tb.size(), ob.size());
  for (size_t i = 0; i < tb.size(); ++i) f(tb[i], ob[i]);
}

// θ' ← (1 − rate) θ' + rate θ. REQUIRES: same architecture.
void PolyakUpdate(torch::nn::Module& target, const torch::nn::Module& online,
                  double rate) {
  torch::NoGradGuard no_grad;
  ForEachPair(target, online, [rate](torch::Tensor t, const torch::Tensor& o) {
    t.mul_(1.0 - rate).add_(o, rate);
  });
}

// The target update after the `updates`-th update (1-based): Polyak every
// update, or a hard copy when updates % target_every == 0.
void UpdateTarget(const DeepTrainConfig& config, int64_t updates,
                  torch::nn::Module& target, const torch::nn::Module& online) {
  if (config.target_update == "polyak") {
    PolyakUpdate(target, online, config.polyak);
  } else if (updates % config.target_every == 0) {
    HardUpdate(target, online);
  }
}

}  // namespace

void HardUpdate(torch::nn::Module& target, const torch::nn::Module& online) {
  torch::NoGradGuard no_grad;
  ForEachPair(target, online,
              [](torch::Tensor t, const torch::Tensor& o) { t.copy_(o); });
}

double ScheduledLearningRate(const DeepTrainConfig& config, int64_t updates) {
  if (config.lr_decay_updates <= 0) return config.lr;
  const double f =
      std::min(1.0, static_cast<double>(updates) /
                        static_cast<double>(config.lr_decay_updates));
  return config.lr + f * (config.lr_end - config.lr);
}

void SetLearningRate(torch::optim::Adam& optimizer, double lr) {
  for (torch::optim::OptimizerParamGroup& group : optimizer.param_groups()) {
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
  }
}

void OptimizerStep(const DeepTrainConfig& config, int64_t updates,
                   const torch::Tensor& loss, torch::optim::Adam& optimizer,
                   torch::optim::Optimizer* extra, torch::nn::Module& online,
                   torch::nn::Module& target) {
  optimizer.zero_grad();
  if (extra != nullptr) extra->zero_grad();
  loss.backward();
  if (config.grad_clip > 0.0) {
    torch::nn::utils::clip_grad_norm_(online.parameters(), config.grad_clip);
  }
  if (config.lr_decay_updates > 0) {
    SetLearningRate(optimizer, ScheduledLearningRate(config, updates));
  }
  optimizer.step();
  if (extra != nullptr) extra->step();
  UpdateTarget(config, updates + 1, target, online);
}

void SeedTorchForTask(int64_t seed, int64_t task_index) {
  // SplitMix64 of the pair, so neighbouring seeds give unrelated streams.
  uint64_t z = static_cast<uint64_t>(seed) * 0x9E3779B97F4A7C15ULL +
               static_cast<uint64_t>(task_index) + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  torch::manual_seed(z >> 1);
}

Status WriteArchive(
    const std::function<void(torch::serialize::OutputArchive&)>& fill,
    std::ostream& out) {
  std::ostringstream blob;
  try {
    torch::serialize::OutputArchive archive;
    fill(archive);
    archive.save_to(blob);
  } catch (const c10::Error& e) {
    return Status::Internal(std::string("libtorch could not write: ") +
                            e.what_without_backtrace());
  }
  const std::string bytes = blob.str();
  const uint64_t n = bytes.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof(n));
  out.write(bytes.data(), static_cast<std::streamsize>(n));
  if (!out) return Status::IoError("stream failure writing a libtorch archive");
  return Status::Ok();
}

Status ReadArchive(
    std::istream& in,
    const std::function<void(torch::serialize::InputArchive&)>& read) {
  uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof(n));
  if (!in) return Status::InvalidArgument("truncated libtorch archive length");
  if (n > (uint64_t{1} << 36)) {
    return Status::InvalidArgument("libtorch archive length " +
                                   std::to_string(n) + " is not plausible");
  }
  std::string bytes(n, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(n));
  if (!in) {
    return Status::InvalidArgument("truncated libtorch archive (" +
                                   std::to_string(n) + " bytes expected)");
  }
  try {
    std::istringstream blob(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(blob);
    read(archive);
  } catch (const c10::Error& e) {
    return Status::InvalidArgument(std::string("libtorch could not read: ") +
                                   e.what_without_backtrace());
  }
  return Status::Ok();
}

Status WriteModule(const torch::nn::Module& module, std::ostream& out) {
  return WriteArchive(
      [&](torch::serialize::OutputArchive& a) { module.save(a); }, out);
}

Status ReadModule(std::istream& in, torch::nn::Module& module) {
  return ReadArchive(
      in, [&](torch::serialize::InputArchive& a) { module.load(a); });
}

Status WriteOptimizer(const torch::optim::Optimizer& optimizer,
                      std::ostream& out) {
  return WriteArchive(
      [&](torch::serialize::OutputArchive& a) { optimizer.save(a); }, out);
}

Status ReadOptimizer(std::istream& in, torch::optim::Optimizer& optimizer) {
  return ReadArchive(
      in, [&](torch::serialize::InputArchive& a) { optimizer.load(a); });
}

}  // namespace dsf
