// learner.sfdqn.device and learner.dsfdqn.device (docs/design.md §9): the
// CPU named explicitly is the default bit for bit, a bad device is refused
// with a message naming the key before libtorch sees it, the archives are
// device-independent, and CUDA trains as the CPU does where libtorch has a
// CUDA device (skipped where it has none, as on the dev machine).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "dsf/agents/deep_training.h"
#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/learners.h"
#include "dsf/agents/policy_io.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/core/rng.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr char kNoCuda[] =
    "libtorch has a usable CUDA device here; the message for a build "
    "without one cannot be checked";
constexpr char kNeedsCuda[] =
    "this libtorch build has no usable CUDA device "
    "(torch::cuda::is_available() is false: Debian's libtorch-dev is "
    "CPU-only); CUDA runs only with a CUDA libtorch (docs/design.md §11)";

// The exact texts of CheckTorchDevice (agents/deep_training.cc) for
// learner.sfdqn.
const std::string kUnknownGpu =
    "learner.sfdqn.device = \"gpu\" is not an allowed value; choose one of: "
    "cpu, cuda, cuda:N (N = 0, 1, ...: a CUDA device index)";
const std::string kNativeCuda =
    "learner.sfdqn.device = \"cuda\" needs learner.sfdqn.engine = \"torch\": "
    "the native engine runs on the CPU only (the engine is \"native\"); set "
    "engine = \"torch\", or device = \"cpu\"";
const std::string kUnavailableCuda =
    "learner.sfdqn.device = \"cuda\", but this libtorch build has no usable "
    "CUDA device (torch::cuda::is_available() is false: a CPU-only libtorch "
    "such as Debian's libtorch-dev, or no GPU or driver); build dsf against "
    "a CUDA libtorch (docs/design.md §11, \"Building against a CUDA "
    "libtorch\"), or set device = \"cpu\"";

const RiskOperator& Risk(const std::string& name) {
  static std::vector<std::unique_ptr<RiskOperator>> ops;
  for (const auto& op : ops) {
    if (op->Name() == name) return *op;
  }
  ops.push_back(std::move(MakeRiskOperator(name).value()));
  return *ops.back();
}

EnvSpec Spec() {
  EnvSpec spec;
  spec.name = "small";
  spec.obs_dim = 3;
  spec.num_actions = 4;
  spec.feature_dim = 2;
  spec.gamma = 0.9;
  return spec;
}

Observation Obs(std::vector<float> x) {
  Observation obs;
  obs.x = std::move(x);
  return obs;
}

// Random transitions of Spec()'s shape, the same in every call.
struct Data {
  std::vector<Observation> obs, next;
  std::vector<std::vector<double>> phi;
  std::vector<int> action;
  std::vector<bool> terminated;
};
const Data& RandomData() {
  static const Data data = [] {
    Data d;
    Rng rng(11);
    for (int k = 0; k < 120; ++k) {
      d.obs.push_back(
          Obs({float(rng.Normal()), float(rng.Normal()), float(rng.Normal())}));
      d.next.push_back(
          Obs({float(rng.Normal()), float(rng.Normal()), float(rng.Normal())}));
      d.phi.push_back({rng.Uniform(), rng.Uniform()});
      d.action.push_back(rng.UniformInt(4));
      d.terminated.push_back(rng.Bernoulli(0.1));
    }
    return d;
  }();
  return data;
}

// Two tasks on the data (the second with GPI targets over the first),
// ~60 and ~50 updates: what the learner then holds in `state`, the first
// policy's and the current policy's files in `policies`.
template <typename Learner>
void Train(Learner& learner, std::string* state, std::string* policies) {
  const Data& d = RandomData();
  Rng rng(3);
  auto feed = [&](int from, int to) {
    for (int k = from; k < to; ++k) {
      learner.Observe(
          {d.obs[k], d.action[k], d.phi[k], d.next[k], d.terminated[k]}, rng);
    }
  };
  learner.BeginTask(std::vector<double>{0.2, 0.8});
  feed(0, 70);
  const std::unique_ptr<Policy> first = learner.FinishTask();
  learner.BeginTask(std::vector<double>{0.9, 0.1});
  feed(70, 120);
  std::ostringstream s, p;
  ASSERT_TRUE(learner.SaveState(s).ok());
  ASSERT_TRUE(WritePolicy(*first, p).ok());
  ASSERT_TRUE(WritePolicy(learner.Current(), p).ok());
  *state = s.str();
  *policies = p.str();
}

// "" when a == b; otherwise where they first differ, for the message.
std::string FirstDifference(const std::string& a, const std::string& b) {
  if (a == b) return "";
  size_t i = 0;
  while (i < a.size() && i < b.size() && a[i] == b[i]) ++i;
  return "sizes " + std::to_string(a.size()) + " and " +
         std::to_string(b.size()) + ", first difference at byte " +
         std::to_string(i);
}

SfdqnConfig SfConfig() {
  SfdqnConfig c;
  c.engine = "torch";
  c.network.hidden = 16;
  c.network.hidden_layers = 2;
  c.train.batch_size = 8;
  c.train.learning_starts = 10;
  c.train.replay.capacity = 200;
  c.train.replay.prioritized = true;
  c.train.target_action = "gpi";
  c.train.target_every = 20;
  c.train.grad_clip = 1.0;
  c.train.seed = 7;
  return c;
}

DsfdqnConfig DsfConfig(const std::string& fractions) {
  DsfdqnConfig c;
  c.engine = "torch";
  c.fractions = fractions;
  c.network.hidden = 16;
  c.network.num_cosines = 8;
  c.num_quantiles = 6;
  c.target_quantiles = fractions == "proposed" ? 6 : 5;
  c.eval_quantiles = fractions == "proposed" ? 6 : 4;
  c.proposal.num_fractions = 6;
  c.proposal.hidden = 8;
  c.train.batch_size = 8;
  c.train.learning_starts = 10;
  c.train.replay.capacity = 200;
  c.train.replay.prioritized = true;
  c.train.target_action = "gpi";
  c.train.target_every = 20;
  c.train.seed = 7;
  return c;
}

// --------------------------------------------------------------------------
// The checks.

TEST(CheckTorchDevice, AcceptsTheCpuForBothEnginesAndCudaSpellings) {
  for (const char* engine : {"torch", "native"}) {
    EXPECT_TRUE(CheckTorchDevice("learner.sfdqn", "cpu", engine).ok());
  }
  EXPECT_EQ(TorchDevice("cpu"), torch::Device(torch::kCPU));
  EXPECT_EQ(TorchDevice("cuda"), torch::Device(torch::kCUDA));
  EXPECT_EQ(TorchDevice("cuda:0"), torch::Device(torch::kCUDA, 0));
  EXPECT_EQ(TorchDevice("cuda:12"), torch::Device(torch::kCUDA, 12));
}

TEST(CheckTorchDevice, RefusesAnUnknownValueNamingTheKeyAndTheAllowedValues) {
  const Status s = CheckTorchDevice("learner.sfdqn", "gpu", "torch");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), kUnknownGpu);
  // other spellings are no device either, on either engine
  for (const char* bad : {"", "CPU", "CUDA", "cuda:", "cuda:x", "cuda:01",
                          "cuda:-1", "cuda0", "cuda:12345", "mps"}) {
    for (const char* engine : {"torch", "native"}) {
      const Status b = CheckTorchDevice("learner.dsfdqn", bad, engine);
      EXPECT_EQ(b.message(), "learner.dsfdqn.device = \"" + std::string(bad) +
                                 "\" is not an allowed value; choose one of: "
                                 "cpu, cuda, cuda:N (N = 0, 1, ...: a CUDA "
                                 "device index)")
          << bad << " " << engine;
    }
  }
}

TEST(CheckTorchDevice, RefusesCudaWithTheNativeEngine) {
  const Status s = CheckTorchDevice("learner.sfdqn", "cuda", "native");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), kNativeCuda);
  EXPECT_EQ(CheckTorchDevice("learner.dsfdqn", "cuda:1", "native").message(),
            "learner.dsfdqn.device = \"cuda:1\" needs learner.dsfdqn.engine = "
            "\"torch\": the native engine runs on the CPU only (the engine is "
            "\"native\"); set engine = \"torch\", or device = \"cpu\"");
}

TEST(CheckTorchDevice, RefusesCudaWithoutAUsableDeviceNamingTheDocs) {
  if (torch::cuda::is_available()) GTEST_SKIP() << kNoCuda;
  const Status s = CheckTorchDevice("learner.sfdqn", "cuda", "torch");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), kUnavailableCuda);
  EXPECT_NE(CheckTorchDevice("learner.dsfdqn", "cuda:0", "torch")
                .message()
                .find("learner.dsfdqn.device = \"cuda:0\", but this libtorch "
                      "build has no usable CUDA device"),
            std::string::npos);
}

// The registry refuses a bad device of the kind it makes, before making
// anything (ValidateLearner, as `dsf train` and `dsf config` run it).
TEST(CheckTorchDevice, MakeLearnerRefusesABadDeviceOfEitherDeepKind) {
  for (const char* kind : {"sfdqn", "dsfdqn"}) {
    LearnerConfig c;
    c.kind = kind;
    std::string& device = c.kind == "sfdqn" ? c.sfdqn.device : c.dsfdqn.device;
    std::string& engine = c.kind == "sfdqn" ? c.sfdqn.engine : c.dsfdqn.engine;
    const std::string key = std::string("learner.") + kind + ".device";
    device = "gpu";
    auto made = MakeLearner(c, Spec(), nullptr, Risk("neutral"));
    ASSERT_FALSE(made.ok()) << kind;
    EXPECT_EQ(made.status().message(),
              "learner config: " + key +
                  " = \"gpu\" is not an allowed value; choose one of: cpu, "
                  "cuda, cuda:N (N = 0, 1, ...: a CUDA device index)");
    device = "cuda";
    engine = "native";
    made = MakeLearner(c, Spec(), nullptr, Risk("neutral"));
    ASSERT_FALSE(made.ok()) << kind;
    EXPECT_NE(
        made.status().message().find(
            key + " = \"cuda\" needs learner." + kind +
            ".engine = \"torch\": the native engine runs on the CPU only"),
        std::string::npos)
        << made.status().message();
    if (!torch::cuda::is_available()) {
      engine = "torch";
      made = MakeLearner(c, Spec(), nullptr, Risk("neutral"));
      ASSERT_FALSE(made.ok()) << kind;
      EXPECT_NE(made.status().message().find(
                    key + " = \"cuda\", but this libtorch build has no usable "
                          "CUDA device"),
                std::string::npos)
          << made.status().message();
    }
    device = "cpu";
    for (const char* e : {"torch", "native"}) {
      engine = e;
      made = MakeLearner(c, Spec(), nullptr, Risk("neutral"));
      EXPECT_TRUE(made.ok())
          << kind << " " << e << ": " << made.status().message();
    }
  }
}

TEST(CheckTorchDevice, TheConfigsDefaultToTheCpu) {
  EXPECT_EQ(SfdqnConfig{}.device, "cpu");
  EXPECT_EQ(DsfdqnConfig{}.device, "cpu");
}

// --------------------------------------------------------------------------
// The archives.

std::string ModuleSaveBytes(const torch::nn::Module& m) {
  torch::serialize::OutputArchive archive;
  m.save(archive);
  std::ostringstream out;
  archive.save_to(out);
  return out.str();
}

std::string WriteModuleBytes(const torch::nn::Module& m) {
  std::ostringstream out;
  EXPECT_TRUE(WriteModule(m, out).ok());
  return out.str().substr(sizeof(uint64_t));  // the archive after its length
}

// WriteModule writes CPU copies, and on the CPU that is Module::save's
// bytes: policy files and states of every network kind are as before.
TEST(DeviceArchives, WriteModuleOnTheCpuIsModuleSaveByteForByte) {
  SfNetwork sf(3, 4, 2, SfNetworkConfig{.hidden = 8, .hidden_layers = 2});
  DsfNetwork dsf(3, 4, 2, DsfNetworkConfig{.hidden = 8, .num_cosines = 4});
  FractionProposalNet proposal(8, FractionProposalConfig{.hidden = 8});
  for (torch::nn::Module* m : std::vector<torch::nn::Module*>{
           sf.ptr().get(), dsf.ptr().get(), proposal.ptr().get()}) {
    const std::string want = ModuleSaveBytes(*m);
    EXPECT_GT(want.size(), 100u);
    EXPECT_EQ(FirstDifference(WriteModuleBytes(*m), want), "");
  }
}

// --------------------------------------------------------------------------
// device = "cpu" is the default.

// The same state and policy bytes, byte for byte, from the default and
// from device = "cpu". Two learners of one config give the same state
// bytes at all: WriteOptimizer keys Adam's moments by position, not by
// address.
TEST(SfdqnDevice, ExplicitCpuGivesTheDefaultsStateAndPolicyBytes) {
  SfdqnConfig config = SfConfig();
  std::string state_default, policies_default, state_cpu, policies_cpu;
  {
    SfdqnLearner learner(config, Spec());
    Train(learner, &state_default, &policies_default);
    EXPECT_EQ(learner.updates(), 50);
  }
  config.device = "cpu";
  {
    SfdqnLearner learner(config, Spec());
    Train(learner, &state_cpu, &policies_cpu);
  }
  EXPECT_GT(state_default.size(), 10000u);
  EXPECT_EQ(FirstDifference(state_default, state_cpu), "") << "the states";
  EXPECT_EQ(FirstDifference(policies_default, policies_cpu), "")
      << "the policy files";

  // and the state restores into either learner, which then saves the same
  // bytes (not the state's own: a restored finished network is written
  // with requires_grad false)
  std::string resaved[2];
  for (int i = 0; i < 2; ++i) {
    SfdqnConfig c = SfConfig();
    if (i == 1) c.device = "cpu";
    SfdqnLearner restored(c, Spec());
    std::istringstream in(state_cpu);
    ASSERT_TRUE(restored.RestoreState(in).ok());
    std::ostringstream again;
    ASSERT_TRUE(restored.SaveState(again).ok());
    resaved[i] = again.str();
  }
  EXPECT_EQ(resaved[0].size(), state_cpu.size());
  EXPECT_EQ(FirstDifference(resaved[0], resaved[1]), "")
      << "the restored states";
}

// Each fraction kind, and each way to the target action's values: the
// scalarized head (neutral at midpoints), bin weights (CVaR), the operator
// itself on the CPU (mean-variance), the proposal's fractions (FQF).
TEST(DsfdqnDevice, ExplicitCpuGivesTheDefaultsStateAndPolicyBytes) {
  const std::pair<const char*, const char*> cases[] = {
      {"fixed", "neutral"},
      {"sampled", "mean_variance(0.1)"},
      {"proposed", "cvar(0.25)"}};
  for (const auto& [fractions, risk] : cases) {
    SCOPED_TRACE(std::string(fractions) + " " + risk);
    DsfdqnConfig config = DsfConfig(fractions);
    std::string state_default, policies_default, state_cpu, policies_cpu;
    {
      DsfdqnLearner learner(config, Spec(), Risk(risk));
      Train(learner, &state_default, &policies_default);
      EXPECT_EQ(learner.updates(), 50);
    }
    config.device = "cpu";
    {
      DsfdqnLearner learner(config, Spec(), Risk(risk));
      Train(learner, &state_cpu, &policies_cpu);
    }
    EXPECT_GT(state_default.size(), 10000u);
    EXPECT_EQ(FirstDifference(state_default, state_cpu), "") << "the states";
    EXPECT_EQ(FirstDifference(policies_default, policies_cpu), "")
        << "the policy files";
  }
}

// --------------------------------------------------------------------------
// CUDA against the CPU (where libtorch has a CUDA device).

// ψ or the quantiles of `policy` at a few observations.
std::vector<double> Values(const Policy& policy) {
  std::vector<double> out;
  const Data& d = RandomData();
  for (int k = 0; k < 5; ++k) {
    const int n = policy.NumActions() * policy.FeatureDim() *
                  std::max(1, policy.NumQuantiles());
    std::vector<double> v(n);
    if (policy.NumQuantiles() > 0) {
      policy.Quantiles(d.obs[k], v);
    } else {
      policy.Psi(d.obs[k], v);
    }
    out.insert(out.end(), v.begin(), v.end());
  }
  return out;
}

void ExpectClose(const std::vector<double>& a, const std::vector<double>& b,
                 double tol) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i], b[i], tol * (1.0 + std::abs(b[i]))) << "entry " << i;
  }
}

// Trains on cuda and on the CPU from the same draws: the policies agree to
// float rounding (GPU kernels sum in other orders; 50 updates, tolerance
// 1e-3 relative); the CUDA learner's state is CPU bytes that restore into a
// CPU learner, which then holds the same policy; its policy files read back
// on the CPU.
template <typename Learner, typename Config, typename... Risk>
void CheckCudaTrainsAsTheCpu(Config config, const Risk&... risk) {
  std::string state_cpu, policies_cpu, state_cuda, policies_cuda;
  config.device = "cpu";
  Learner cpu(config, Spec(), risk...);
  Train(cpu, &state_cpu, &policies_cpu);
  config.device = "cuda";
  Learner cuda(config, Spec(), risk...);
  Train(cuda, &state_cuda, &policies_cuda);
  ExpectClose(Values(cuda.Current()), Values(cpu.Current()), 1e-3);

  config.device = "cpu";
  Learner restored(config, Spec(), risk...);
  std::istringstream in(state_cuda);
  const Status s = restored.RestoreState(in);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectClose(Values(restored.Current()), Values(cuda.Current()), 1e-6);

  std::istringstream files(policies_cuda);
  for (int i = 0; i < 2; ++i) {
    auto read = ReadPolicy(files);
    ASSERT_TRUE(read.ok()) << read.status().message();
    if (i == 1) ExpectClose(Values(**read), Values(cuda.Current()), 1e-6);
  }

  // and a CPU state restores into a CUDA learner
  config.device = "cuda";
  Learner onto_cuda(config, Spec(), risk...);
  std::istringstream cpu_in(state_cpu);
  ASSERT_TRUE(onto_cuda.RestoreState(cpu_in).ok());
  ExpectClose(Values(onto_cuda.Current()), Values(cpu.Current()), 1e-6);
}

TEST(SfdqnDevice, CudaTrainsAsTheCpuDoes) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << kNeedsCuda;
  CheckCudaTrainsAsTheCpu<SfdqnLearner>(SfConfig());
}

TEST(DsfdqnDevice, CudaTrainsAsTheCpuDoes) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << kNeedsCuda;
  for (const char* fractions : {"fixed", "sampled", "proposed"}) {
    for (const char* risk : {"neutral", "cvar(0.25)"}) {
      SCOPED_TRACE(std::string(fractions) + " " + risk);
      CheckCudaTrainsAsTheCpu<DsfdqnLearner>(DsfConfig(fractions), Risk(risk));
    }
  }
}

}  // namespace
}  // namespace dsf
