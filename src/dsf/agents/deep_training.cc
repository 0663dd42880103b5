#include "dsf/agents/deep_training.h"

#include <algorithm>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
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

BatchTensors ToDevice(const BatchTensors& batch, torch::Device device) {
  if (device.is_cpu()) return batch;
  BatchTensors t;
  t.obs = batch.obs.to(device);
  t.action = batch.action.to(device);
  t.phi = batch.phi.to(device);
  t.next_obs = batch.next_obs.to(device);
  t.terminated = batch.terminated.to(device);
  t.weights = batch.weights.to(device);
  return t;
}

namespace {

// "cuda:N" → N (0 or no leading zero, at most 4 digits); -1 otherwise.
int CudaIndex(const std::string& device) {
  constexpr std::string_view kPrefix = "cuda:";
  if (device.size() <= kPrefix.size() || device.size() > kPrefix.size() + 4 ||
      device.compare(0, kPrefix.size(), kPrefix) != 0) {
    return -1;
  }
  const std::string digits = device.substr(kPrefix.size());
  if (digits.size() > 1 && digits[0] == '0') return -1;
  int index = 0;
  for (char c : digits) {
    if (c < '0' || c > '9') return -1;
    index = 10 * index + (c - '0');
  }
  return index;
}

}  // namespace

Status CheckTorchDevice(std::string_view section, const std::string& device,
                        const std::string& engine) {
  const std::string key = std::string(section) + ".device";
  const std::string named = key + " = \"" + device + "\"";
  if (device == "cpu") return Status::Ok();
  const int index = CudaIndex(device);
  if (device != "cuda" && index < 0) {
    return Status::InvalidArgument(
        named +
        " is not an allowed value; choose one of: cpu, cuda, cuda:N (N = 0, "
        "1, ...: a CUDA device index)");
  }
  if (engine != "torch") {
    return Status::InvalidArgument(
        named + " needs " + std::string(section) +
        ".engine = \"torch\": the native engine runs on the CPU only (the "
        "engine is \"" +
        engine + "\"); set engine = \"torch\", or device = \"cpu\"");
  }
  if (!torch::cuda::is_available()) {
    return Status::InvalidArgument(
        named +
        ", but this libtorch build has no usable CUDA device "
        "(torch::cuda::is_available() is false: a CPU-only libtorch such as "
        "Debian's libtorch-dev, or no GPU or driver); build dsf against a "
        "CUDA libtorch (docs/design.md §11, \"Building against a CUDA "
        "libtorch\"), or set device = \"cpu\"");
  }
  const int64_t count = static_cast<int64_t>(torch::cuda::device_count());
  if (index >= count) {
    return Status::InvalidArgument(
        named + ", but libtorch sees " + std::to_string(count) +
        " CUDA device" + (count == 1 ? "" : "s") + " (cuda:0 to cuda:" +
        std::to_string(count - 1) + "); choose one of those, or \"cuda\"");
  }
  return Status::Ok();
}

torch::Device TorchDevice(const std::string& device) {
  if (device == "cpu") return torch::kCPU;
  if (device == "cuda") return torch::kCUDA;
  const int index = CudaIndex(device);
  DSF_CHECK_MSG(index >= 0, "not a device: \"" << device << "\"");
  return torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(index));
}

torch::Device ModuleDevice(const torch::nn::Module& module) {
  for (const torch::Tensor& p : module.parameters()) return p.device();
  for (const torch::Tensor& b : module.buffers()) return b.device();
  return torch::kCPU;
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
    const std::function<void(torch::serialize::InputArchive&)>& read,
    std::optional<torch::Device> device) {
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
    archive.load_from(blob, device.has_value()
                                ? c10::optional<torch::Device>(*device)
                                : c10::nullopt);
    read(archive);
  } catch (const c10::Error& e) {
    return Status::InvalidArgument(std::string("libtorch could not read: ") +
                                   e.what_without_backtrace());
  }
  return Status::Ok();
}

namespace {

// Module::save of `module`, with a CPU copy (of the same requires_grad) in
// place of each tensor on another device, so that the bytes do not depend
// on the device: Module::save records each tensor's device, and a CUDA
// tensor would not load on a machine without one. `keep` holds the copies
// until the archive is written, as the module holds its own tensors: the
// pickler memoizes a tensor only while something else refers to it, and
// the copies must be pickled as the CPU tensors are.
void SaveOnCpu(const torch::nn::Module& module,
               torch::serialize::OutputArchive& archive,
               std::vector<torch::Tensor>& keep) {
  torch::NoGradGuard no_grad;
  auto cpu = [&keep](const torch::Tensor& t) {
    if (t.device().is_cpu()) return t;
    torch::Tensor c = t.detach().to(torch::kCPU);
    c.set_requires_grad(t.requires_grad());
    keep.push_back(c);
    return c;
  };
  for (const auto& p : module.named_parameters(/*recurse=*/false)) {
    archive.write(p.key(), cpu(p.value()));
  }
  for (const auto& b : module.named_buffers(/*recurse=*/false)) {
    archive.write(b.key(), cpu(b.value()), /*is_buffer=*/true);
  }
  for (const auto& child : module.named_children()) {
    if (!child.value()->is_serializable()) continue;
    torch::serialize::OutputArchive child_archive(archive.compilation_unit());
    SaveOnCpu(*child.value(), child_archive, keep);
    archive.write(child.key(), child_archive);
  }
}

// The key of p's entry in an optimizer's state: its TensorImpl's address
// as text in libtorch 1.13, the address itself in later versions.
template <typename State>
typename State::key_type StateKey(const State&, const torch::Tensor& p) {
  if constexpr (std::is_same_v<typename State::key_type, std::string>) {
    return c10::guts::to_string(p.unsafeGetTensorImpl());
  } else {
    return p.unsafeGetTensorImpl();
  }
}

// What Adam::save writes (libtorch 1.13's optim/serialize.h: the version
// tag, each parameter's state, the parameter groups with their options),
// with two differences that make the bytes the same for every device and
// every run: the moments are CPU copies, and each parameter is keyed by
// its position in the groups instead of its TensorImpl's address (Adam::
// load maps the saved keys onto the optimizer's parameters in order, so
// any distinct keys read back), written in that order rather than the
// state's hash order.
// `keep` holds the CPU copies of the moments until the archive is written,
// as the optimizer holds its own (see SaveOnCpu).
void SaveAdamOnCpu(const torch::optim::Adam& adam,
                   torch::serialize::OutputArchive& archive,
                   std::vector<torch::Tensor>& keep) {
  torch::NoGradGuard no_grad;
  auto cpu = [&keep](const torch::Tensor& t) {
    if (t.device().is_cpu()) return t;
    keep.push_back(t.to(torch::kCPU));
    return keep.back();
  };
  archive.write("pytorch_version", c10::IValue("1.5.0"));
  const std::vector<torch::optim::OptimizerParamGroup>& groups =
      adam.param_groups();
  std::vector<std::vector<std::string>> keys(groups.size());
  torch::serialize::OutputArchive state_archive(archive.compilation_unit());
  int64_t position = 0;
  for (size_t g = 0; g < groups.size(); ++g) {
    for (const torch::Tensor& p : groups[g].params()) {
      const std::string key = std::to_string(position++);
      keys[g].push_back(key);
      const auto it = adam.state().find(StateKey(adam.state(), p));
      if (it == adam.state().end()) continue;  // no step yet
      const auto& from =
          static_cast<const torch::optim::AdamParamState&>(*it->second);
      torch::optim::AdamParamState state;
      state.step(from.step());
      state.exp_avg(cpu(from.exp_avg()));
      state.exp_avg_sq(cpu(from.exp_avg_sq()));
      if (from.max_exp_avg_sq().defined()) {
        state.max_exp_avg_sq(cpu(from.max_exp_avg_sq()));
      }
      torch::serialize::OutputArchive param_archive(archive.compilation_unit());
      state.serialize(param_archive);
      state_archive.write(key, param_archive);
    }
  }
  archive.write("state", state_archive);
  torch::serialize::OutputArchive groups_archive(archive.compilation_unit());
  groups_archive.write("param_groups/size",
                       torch::tensor(static_cast<int64_t>(groups.size())));
  for (size_t g = 0; g < groups.size(); ++g) {
    torch::serialize::OutputArchive group_archive(archive.compilation_unit());
    group_archive.write("params/size",
                        torch::tensor(static_cast<int64_t>(keys[g].size())));
    for (size_t i = 0; i < keys[g].size(); ++i) {
      group_archive.write("params/" + std::to_string(i),
                          c10::IValue(keys[g][i]));
    }
    torch::serialize::OutputArchive options_archive(archive.compilation_unit());
    static_cast<const torch::optim::AdamOptions&>(groups[g].options())
        .serialize(options_archive);
    group_archive.write("options", options_archive);
    groups_archive.write("param_groups/" + std::to_string(g), group_archive);
  }
  archive.write("param_groups", groups_archive);
}

// Where a module's or an optimizer's tensors are read to: their device,
// or nullopt (as written) on the CPU.
std::optional<torch::Device> LoadDevice(torch::Device device) {
  if (device.is_cpu()) return std::nullopt;
  return device;
}

}  // namespace

Status WriteModule(const torch::nn::Module& module, std::ostream& out) {
  std::vector<torch::Tensor> keep;  // alive until the archive is written
  return WriteArchive(
      [&](torch::serialize::OutputArchive& a) { SaveOnCpu(module, a, keep); },
      out);
}

Status ReadModule(std::istream& in, torch::nn::Module& module) {
  return ReadArchive(
      in, [&](torch::serialize::InputArchive& a) { module.load(a); },
      LoadDevice(ModuleDevice(module)));
}

Status WriteOptimizer(const torch::optim::Optimizer& optimizer,
                      std::ostream& out) {
  const auto* adam = dynamic_cast<const torch::optim::Adam*>(&optimizer);
  std::vector<torch::Tensor> keep;  // alive until the archive is written
  return WriteArchive(
      [&](torch::serialize::OutputArchive& a) {
        if (adam != nullptr) {
          SaveAdamOnCpu(*adam, a, keep);
        } else {
          optimizer.save(a);  // another optimizer: as it is
        }
      },
      out);
}

Status ReadOptimizer(std::istream& in, torch::optim::Optimizer& optimizer) {
  std::optional<torch::Device> device;
  for (const torch::optim::OptimizerParamGroup& g : optimizer.param_groups()) {
    if (!g.params().empty()) {
      device = LoadDevice(g.params().front().device());
      break;
    }
  }
  return ReadArchive(
      in, [&](torch::serialize::InputArchive& a) { optimizer.load(a); },
      device);
}

}  // namespace dsf
