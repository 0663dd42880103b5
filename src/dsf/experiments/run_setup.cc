#include "dsf/experiments/run_setup.h"

#include <filesystem>
#include <utility>

#include "dsf/agents/learners.h"
#include "dsf/envs/registry.h"
#include "dsf/nn/threads.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// An environment run under another discount: everything but Spec().gamma is
// the wrapped environment's.
class DiscountOverride final : public Environment {
 public:
  DiscountOverride(std::unique_ptr<Environment> inner, double gamma)
      : inner_(std::move(inner)), spec_(inner_->Spec()) {
    spec_.gamma = gamma;
  }
  const EnvSpec& Spec() const override { return spec_; }
  void Reset(Rng& rng, TimeStep* out) override { inner_->Reset(rng, out); }
  void Step(int action, TimeStep* out) override { inner_->Step(action, out); }
  const TabularModel* Model() const override { return inner_->Model(); }

 private:
  std::unique_ptr<Environment> inner_;
  EnvSpec spec_;
};

}  // namespace

StatusOr<std::unique_ptr<Environment>> MakeEnv(const RunConfig& config) {
  auto made = MakeEnvironment(config.env);
  if (!made.ok()) {
    return made.status().WithContext("env = \"" + config.env + "\"");
  }
  std::unique_ptr<Environment> env = std::move(made).value();
  if (config.gamma == kEnvGamma) return env;
  return std::unique_ptr<Environment>(
      std::make_unique<DiscountOverride>(std::move(env), config.gamma));
}

StatusOr<Components> MakeComponents(const RunConfig& config,
                                    bool make_learner) {
  DSF_RETURN_IF_ERROR(ValidateRunConfig(config));
  Components c;
  c.resolved = config;
  DSF_ASSIGN_OR_RETURN(c.env, MakeEnv(config));
  if (config.algorithm != kAlgorithmSingle ||
      (config.eval.eval_every > 0 &&
       config.eval.eval_every < config.train.steps)) {
    DSF_ASSIGN_OR_RETURN(c.eval_env, MakeEnv(config));
  }
  const EnvSpec& spec = c.env->Spec();
  c.resolved.gamma = spec.gamma;
  c.resolved.learner.kind =
      ResolvedLearnerKind(config.algorithm, config.learner.kind);
  if (config.algorithm != kAlgorithmSingle) {
    c.resolved.value_source =
        ResolvedValueSource(config.algorithm, config.value_source);
  }
  DSF_RETURN_IF_ERROR(ValidateTask(config, spec));
  auto risk = MakeRiskOperator(config.risk);
  if (!risk.ok()) {
    return risk.status().WithContext("risk = \"" + config.risk + "\"");
  }
  c.risk = std::move(risk).value();
  const double max_bytes = config.memory_limit_gib * (1 << 30);
  const std::string context =
      "learner.kind = \"" + c.resolved.learner.kind + "\"";
  if (!make_learner) {
    DSF_RETURN_IF_ERROR(
        ValidateLearner(c.resolved.learner, spec, c.env->Model(), max_bytes)
            .WithContext(context));
    return c;
  }
  SetTorchThreads(config.threads);
  auto learner = MakeLearner(c.resolved.learner, spec, c.env->Model(),
                             *c.risk, max_bytes);
  if (!learner.ok()) return learner.status().WithContext(context);
  c.learner = std::move(learner).value();
  return c;
}

StatusOr<RunLock> PrepareRunDir(const std::string& dir, bool overwrite) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    return Status::IoError("cannot create run directory '" + dir +
                           "': " + ec.message());
  }
  DSF_ASSIGN_OR_RETURN(RunLock lock, RunLock::Acquire(dir, "run directory"));
  if (fs::exists(dir + "/metrics.csv", ec) && !overwrite) {
    return Status::FailedPrecondition(
        "run directory '" + dir +
        "' already holds a run (metrics.csv); pass --overwrite to replace "
        "it, --resume to continue it, or choose another directory with "
        "--out or name");
  }
  const char* kOutputs[] = {"metrics.csv",  "eval.csv",    "log.txt",
                            "summary.json", "config.toml", "ccs.json",
                            "true_front.json", "checkpoint"};
  for (const char* name : kOutputs) {
    fs::remove_all(dir + "/" + name, ec);
    if (ec) {
      return Status::IoError("cannot remove '" + dir + "/" + name +
                             "': " + ec.message());
    }
  }
  return lock;
}

}  // namespace dsf
