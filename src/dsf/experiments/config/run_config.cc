#include "dsf/experiments/config/run_config.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "dsf/core/check.h"
#include "dsf/core/weights.h"
#include "dsf/experiments/config/config_io.h"

// FieldInfo is written with designated initializers that leave the other
// members at their defaults; GCC 12 warns about that under -Wextra.
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace dsf {

void EvalConfig::Fields(FieldVisitor& v) {
  v.Field("episodes", episodes,
          {.help = "greedy (D)GPI episodes per evaluation; returns are their "
                   "mean (paper: 5)",
           .min = 1.0});
  v.Field("eval_every", eval_every,
          {.help = "single: training steps between evaluations of the "
                   "current policy (rounded to train.log_every); 0 = only at "
                   "the end",
           .min = 0.0});
  v.Field("test_tasks", test_tasks,
          {.help = "outer loops: test weights drawn from Dirichlet(1), each "
                   "evaluated after every iteration (paper: 60)",
           .min = 1.0});
  v.Field("test_seed", test_seed,
          {.help = "outer loops: seed of the test weights only (not of "
                   "training), so every algorithm of an experiment is "
                   "evaluated on the same tasks",
           .min = 0.0});
  v.Field("hv_reference", hv_reference,
          {.help = "outer loops: reference point of the hypervolume metric "
                   "(morl/hypervolume in metrics.csv), one value per feature; "
                   "[] = the lower corner of the OLS feature box (min(0, min "
                   "phi) / (1 - gamma) per feature)"});
}

std::vector<std::string> AlgorithmNames() {
  return {kAlgorithmSingle, "sfols", "rdsfols", "wcpi", "dgpi_wcpi"};
}

bool IsOlsAlgorithm(std::string_view algorithm) {
  return algorithm == "sfols" || algorithm == "rdsfols";
}

std::string ResolvedValueSource(const std::string& algorithm,
                                const std::string& value_source) {
  if (value_source != "auto") return value_source;
  return algorithm == "rdsfols" || algorithm == "dgpi_wcpi" ? "predicted"
                                                            : "monte_carlo";
}

void RunConfig::Fields(FieldVisitor& v) {
  v.Field("name", name,
          {.help = "run directory name; empty = "
                   "<env>__<learner kind>__<risk>__seed<k> (single) or "
                   "<env>__<algorithm>__<learner kind>_<risk>__seed<k>"});
  v.Field("seed", seed,
          {.help = "seed of every random stream (training, evaluation)",
           .min = 0.0});
  v.Field("out_dir", out_dir,
          {.help = "folder that holds the run directory (--out overrides)"});
  v.Field("env", env,
          {.help = "environment spec, e.g. \"four_room\" or "
                   "\"random_mdp(states=20,seed=7)\" (see `dsf envs`)"});
  v.Field("algorithm", algorithm,
          {.help = "single: one policy for the task w; sfols / rdsfols: OLS "
                   "over tasks with (D)GPI (Algorithm 2); wcpi / dgpi_wcpi: "
                   "worst-case policy iteration (Algorithm 5)",
           .choices = AlgorithmNames()});
  v.Field("w", w,
          {.help = "algorithm = single: task weights w, one per feature, >= 0 "
                   "and summing to 1; the reward is φᵀw. Outer loops choose "
                   "their tasks: leave empty",
           .min = 0.0});
  v.Field("gamma", gamma,
          {.help = "discount γ in [0, 1); -1 = the environment's own γ "
                   "(the resolved config records the value used)",
           .min = kEnvGamma,
           .max = 1.0,
           .max_exclusive = true});
  v.Field("risk", risk,
          {.help = "risk operator spec for acting and predicted values, e.g. "
                   "\"neutral\", \"cvar(0.25)\" (see `dsf risks`)"});
  v.Field("value_source", value_source,
          {.help = "outer loops: value vector of a new policy; monte_carlo = "
                   "mean discounted vector return of eval.episodes (D)GPI "
                   "episodes, monte_carlo_best = that or the mean return "
                   "of the new policy's own greedy episodes, whichever has "
                   "the higher wᵀv, predicted = the policy's own "
                   "risk-adjusted vector at the start state; auto = "
                   "monte_carlo for sfols and wcpi, predicted for rdsfols "
                   "and dgpi_wcpi",
           .choices = {"auto", "monte_carlo", "monte_carlo_best",
                       "predicted"}});
  v.Field("memory_limit_gib", memory_limit_gib,
          {.help = "largest memory the learner may allocate (tables, replay "
                   "buffer, networks with optimizer state), in GiB; a "
                   "config above it is refused before anything is allocated",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1048576.0});
  v.BeginSection("learner", "the learner: its kind and one section per kind");
  learner.Fields(v);
  v.EndSection();
  v.BeginSection("train", "Algorithm 1: the training loop for the task w");
  train.Fields(v);
  v.EndSection();
  v.BeginSection("ols", "OLS loop of sfols and rdsfols (Algorithm 2)");
  ols.Fields(v);
  v.EndSection();
  v.BeginSection("wcpi", "WCPI loop of wcpi and dgpi_wcpi (Algorithm 5)");
  wcpi.Fields(v);
  v.EndSection();
  v.BeginSection("eval",
                 "evaluation of the greedy (D)GPI policy: on w (single), on "
                 "the test tasks after every iteration (outer loops)");
  eval.Fields(v);
  v.EndSection();
  v.BeginSection("threads",
                 "thread pools of the deep learners' linear algebra (set "
                 "once per run, for the whole process; docs/design.md §10)");
  threads.Fields(v);
  v.EndSection();
}

namespace {

bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
         (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '_';
}

}  // namespace

Status ValidateRunConfig(const RunConfig& config) {
  RunConfig copy = config;
  DSF_RETURN_IF_ERROR(ValidateFields(FieldsOf(copy)));

  DSF_RETURN_IF_ERROR(config.train.Validate());

  // Required keys.
  if (config.env.empty()) {
    return Status::InvalidArgument(
        "env is required: the environment spec, e.g. env = \"four_room\" "
        "(`dsf envs` lists them)");
  }
  const bool single = config.algorithm == kAlgorithmSingle;
  if (single && config.w.empty()) {
    return Status::InvalidArgument(
        "w is required: the task weights, one per feature, e.g. "
        "w = [0.6, 0.3, 0.1]");
  }
  if (!single && !config.w.empty()) {
    return Status::InvalidArgument("w = " + FormatWeights(config.w) +
                                   " applies only to algorithm = "
                                   "\"single\"; algorithm = \"" +
                                   config.algorithm +
                                   "\" chooses its own tasks: remove w");
  }
  if (config.risk.empty()) {
    return Status::InvalidArgument(
        "risk must not be empty; use \"neutral\" for the mean");
  }
  if (single && config.learner.kind == kAutoLearnerKind) {
    return Status::InvalidArgument(
        "learner.kind = \"auto\" picks the learner of an outer-loop "
        "algorithm (sfdqn for sfols and wcpi, dsfdqn for rdsfols and "
        "dgpi_wcpi); algorithm = \"single\" has none: name the kind, e.g. "
        "learner.kind = \"dsfdqn\"");
  }
  if ((config.algorithm == "sfols" || config.algorithm == "wcpi") &&
      config.risk != "neutral") {
    const std::string dist =
        config.algorithm == "sfols" ? "rdsfols" : "dgpi_wcpi";
    return Status::InvalidArgument(
        "algorithm = \"" + config.algorithm +
        "\" works with expected SF "
        "values, so risk must be \"neutral\" (got \"" +
        config.risk +
        "\"); a risk operator applies to rdsfols and dgpi_wcpi: use "
        "algorithm = \"" +
        dist + "\"");
  }

  // γ: [0, 1), or the sentinel for the environment's own.
  if (config.gamma != kEnvGamma && config.gamma < 0.0) {
    std::ostringstream m;
    m << "gamma = " << config.gamma
      << " is out of range; allowed: [0, 1), or -1 for the environment's γ";
    return Status::InvalidArgument(m.str());
  }

  // Names that become paths.
  if (!config.name.empty() &&
      (!std::all_of(config.name.begin(), config.name.end(), IsNameChar) ||
       config.name == "." || config.name == "..")) {
    return Status::InvalidArgument(
        "name = \"" + config.name +
        "\" is not a usable directory name; use only letters, digits, '.', "
        "'_' and '-' (e.g. \"" +
        SanitizeName(config.name) + "\")");
  }
  if (config.out_dir.empty()) {
    return Status::InvalidArgument(
        "out_dir must not be empty; use \".\" for the current folder");
  }
  return Status::Ok();
}

std::string ResolvedLearnerKind(const std::string& algorithm,
                                const std::string& kind) {
  if (kind != kAutoLearnerKind) return kind;
  DSF_CHECK_MSG(algorithm != kAlgorithmSingle,
                "learner.kind = auto needs an outer-loop algorithm");
  return algorithm == "sfols" || algorithm == "wcpi" ? "sfdqn" : "dsfdqn";
}

Status ValidateTask(const RunConfig& config, const EnvSpec& spec) {
  const std::vector<double>& ref = config.eval.hv_reference;
  if (!ref.empty()) {
    const std::string context = "eval.hv_reference = " + FormatWeights(ref) +
                                " for environment \"" + spec.name + "\"";
    if (static_cast<int>(ref.size()) != spec.feature_dim) {
      return Status::InvalidArgument(
          context + ": it has " + std::to_string(ref.size()) +
          " values, the environment " + std::to_string(spec.feature_dim) +
          " features; give one value per feature, or [] for the OLS box's "
          "lower corner");
    }
    for (const double x : ref) {
      if (!std::isfinite(x)) {
        return Status::InvalidArgument(context +
                                       ": every value must be finite");
      }
    }
  }
  if (config.algorithm != kAlgorithmSingle) return Status::Ok();
  return ValidateWeights(config.w, spec.feature_dim)
      .WithContext("w = " + FormatWeights(config.w) + " for environment \"" +
                   spec.name + "\"");
}

StatusOr<RunConfig> LoadRunConfig(const std::string& path,
                                  std::span<const std::string> overrides) {
  RunConfig config;
  DSF_RETURN_IF_ERROR(ReadTomlFile(path, FieldsOf(config)));
  DSF_RETURN_IF_ERROR(ApplyOverrides(overrides, FieldsOf(config)));
  DSF_RETURN_IF_ERROR(ValidateRunConfig(config).WithContext(path));
  return config;
}

std::string SanitizeName(std::string_view text) {
  std::string out;
  bool in_bad_run = false;
  for (const char c : text) {
    if (IsNameChar(c)) {
      out += c;
      in_bad_run = false;
    } else if (!in_bad_run) {
      out += '_';
      in_bad_run = true;
    }
  }
  const size_t a = out.find_first_not_of('_');
  if (a == std::string::npos) return "";
  return out.substr(a, out.find_last_not_of('_') - a + 1);
}

std::string RunName(const RunConfig& config) {
  if (!config.name.empty()) return config.name;
  if (config.algorithm != kAlgorithmSingle) {
    return SanitizeName(config.env) + "__" + SanitizeName(config.algorithm) +
           "__" + SanitizeName(config.learner.kind) + "_" +
           SanitizeName(config.risk) + "__seed" + std::to_string(config.seed);
  }
  return SanitizeName(config.env) + "__" + SanitizeName(config.learner.kind) +
         "__" + SanitizeName(config.risk) + "__seed" +
         std::to_string(config.seed);
}

}  // namespace dsf
