#include "dsf/experiments/run.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numeric>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "dsf/agents/learners.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/rng.h"
#include "dsf/core/weights.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/experiments/config_io.h"
#include "dsf/experiments/outputs.h"
#include "dsf/risk/risk_operator.h"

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

// The parts of one run, made and checked from its config.
struct Components {
  RunConfig resolved;
  std::unique_ptr<Environment> env;       // training episodes
  // Periodic evaluations during training need their own environment, so as
  // not to break into a training episode; after training, env serves.
  std::unique_ptr<Environment> eval_env;
  std::unique_ptr<RiskOperator> risk;
  std::unique_ptr<Learner> learner;
};

StatusOr<Components> MakeComponents(const RunConfig& config) {
  DSF_RETURN_IF_ERROR(ValidateRunConfig(config));
  Components c;
  c.resolved = config;
  DSF_ASSIGN_OR_RETURN(c.env, MakeEnv(config));
  if (config.eval.eval_every > 0 &&
      config.eval.eval_every < config.train.steps) {
    DSF_ASSIGN_OR_RETURN(c.eval_env, MakeEnv(config));
  }
  const EnvSpec& spec = c.env->Spec();
  c.resolved.gamma = spec.gamma;
  DSF_RETURN_IF_ERROR(ValidateTask(config, spec));
  auto risk = MakeRiskOperator(config.risk);
  if (!risk.ok()) {
    return risk.status().WithContext("risk = \"" + config.risk + "\"");
  }
  c.risk = std::move(risk).value();
  auto learner = MakeLearner(config.learner, spec, c.env->Model(), *c.risk);
  if (!learner.ok()) {
    return learner.status().WithContext("learner.kind = \"" +
                                        config.learner.kind + "\"");
  }
  c.learner = std::move(learner).value();
  return c;
}

// "1:02:03" or "2:03".
std::string FormatDuration(double seconds) {
  if (!(seconds >= 0.0) || seconds > 1e8) return "?";
  const int64_t s = static_cast<int64_t>(seconds + 0.5);
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld:%02lld",
                  static_cast<long long>(s / 3600),
                  static_cast<long long>(s / 60 % 60),
                  static_cast<long long>(s % 60));
  } else {
    std::snprintf(buf, sizeof(buf), "%lld:%02lld",
                  static_cast<long long>(s / 60),
                  static_cast<long long>(s % 60));
  }
  return buf;
}

// "[0.6, 0.3, 0.1]": short, for people (files keep every digit).
std::string ShortWeights(std::span<const double> w) {
  std::string out = "[";
  for (size_t i = 0; i < w.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%s%.6g", i > 0 ? ", " : "", w[i]);
    out += buf;
  }
  return out + "]";
}

std::string Printf(const char* format, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, a);
  return buf;
}

// Console lines, each also appended to log.txt. Progress lines rewrite one
// line in place on a terminal and are plain lines otherwise.
class Console {
 public:
  Console(std::ostream& out, ProgressStyle style, LineAppender* log)
      : out_(out), style_(style), log_(log) {}

  void Line(const std::string& line) {
    EndProgress();
    out_ << line << "\n" << std::flush;
    Log(line);
  }

  void Progress(const std::string& line) {
    Log(line);
    if (style_ == ProgressStyle::kTty) {
      out_ << "\r" << line << "\x1b[K" << std::flush;
      progress_open_ = true;
    } else if (style_ == ProgressStyle::kPlain) {
      out_ << line << "\n" << std::flush;
    }
  }

  void EndProgress() {
    if (progress_open_) out_ << "\n" << std::flush;
    progress_open_ = false;
  }

  const Status& status() const { return status_; }

 private:
  void Log(const std::string& line) {
    if (log_ != nullptr && status_.ok()) status_ = log_->Append(line);
  }

  std::ostream& out_;
  ProgressStyle style_;
  LineAppender* log_;
  bool progress_open_ = false;
  Status status_;
};

// The run directory's appended files and the first write error.
class RunFiles {
 public:
  static StatusOr<RunFiles> Open(const std::string& dir, int d) {
    std::string eval_header = "iteration,step";
    for (int i = 0; i < d; ++i) eval_header += ",w_" + std::to_string(i);
    eval_header += ",return,undiscounted_return,predicted,bias,episodes";
    DSF_ASSIGN_OR_RETURN(MetricsWriter metrics,
                         MetricsWriter::Open(dir + "/metrics.csv"));
    DSF_ASSIGN_OR_RETURN(LineAppender eval,
                         LineAppender::Open(dir + "/eval.csv", eval_header));
    DSF_ASSIGN_OR_RETURN(LineAppender log, LineAppender::Open(dir + "/log.txt"));
    return RunFiles(std::move(metrics), std::move(eval), std::move(log));
  }

  void Metric(int64_t step, std::string_view key, double value) {
    if (status_.ok()) status_ = metrics_.Write(kIteration, step, key, value);
  }

  // One evaluation: metrics rows and one eval.csv row.
  void Evaluation(int64_t step, std::span<const double> w,
                  const TaskEvaluation& e) {
    Metric(step, "eval/return", e.scalar_return);
    Metric(step, "eval/undiscounted_return", Dot(w, e.undiscounted_return));
    Metric(step, "eval/predicted", e.predicted);
    Metric(step, "eval/bias", e.bias);
    for (size_t i = 0; i < e.discounted_return.size(); ++i) {
      Metric(step, "eval/return_" + std::to_string(i), e.discounted_return[i]);
    }
    for (size_t i = 0; i < e.undiscounted_return.size(); ++i) {
      Metric(step, "eval/undiscounted_return_" + std::to_string(i),
             e.undiscounted_return[i]);
    }
    std::string row = std::to_string(kIteration) + "," + std::to_string(step);
    for (double x : w) row += "," + FormatCsvNumber(x);
    for (double x : {e.scalar_return, Dot(w, e.undiscounted_return),
                     e.predicted, e.bias}) {
      row += "," + FormatCsvNumber(x);
    }
    row += "," + std::to_string(e.episodes);
    if (status_.ok()) status_ = eval_.Append(row);
  }

  LineAppender* log() { return &log_; }
  const Status& status() const { return status_; }

 private:
  // A single run trains one task: iteration 0 of the outer loop.
  static constexpr int64_t kIteration = 0;

  RunFiles(MetricsWriter metrics, LineAppender eval, LineAppender log)
      : metrics_(std::move(metrics)),
        eval_(std::move(eval)),
        log_(std::move(log)) {}

  MetricsWriter metrics_;
  LineAppender eval_;
  LineAppender log_;
  Status status_;
};

// Creates the run directory; refuses to mix two runs' outputs.
Status PrepareRunDir(const std::string& dir, bool overwrite) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    return Status::IoError("cannot create run directory '" + dir +
                           "': " + ec.message());
  }
  const char* kOutputs[] = {"metrics.csv", "eval.csv", "log.txt",
                            "summary.json", "config.toml"};
  if (fs::exists(dir + "/metrics.csv", ec) && !overwrite) {
    return Status::FailedPrecondition(
        "run directory '" + dir +
        "' already holds a run (metrics.csv); pass --overwrite to replace "
        "it, or choose another directory with --out or name");
  }
  for (const char* name : kOutputs) {
    fs::remove(dir + "/" + name, ec);
    if (ec) {
      return Status::IoError("cannot remove '" + dir + "/" + name +
                             "': " + ec.message());
    }
  }
  return Status::Ok();
}

std::string EvalLine(int64_t step, std::span<const double> w,
                     const TaskEvaluation& e) {
  return "eval  step " + std::to_string(step) + "  return " +
         Printf("%.4f", e.scalar_return) + "  undiscounted " +
         Printf("%.4f", Dot(w, e.undiscounted_return)) + "  predicted " +
         Printf("%.4f", e.predicted) + "  bias " + Printf("%+.4f", e.bias);
}

std::string ProgressLine(const TrainProgress& p) {
  const double fraction =
      p.total_steps > 0 ? static_cast<double>(p.step) / p.total_steps : 1.0;
  const double eta = p.steps_per_second > 0
                         ? (p.total_steps - p.step) / p.steps_per_second
                         : -1.0;
  std::string line = "train step " + std::to_string(p.step) + "/" +
                     std::to_string(p.total_steps) + " " +
                     Printf("%5.1f%%", 100.0 * fraction) + "  " +
                     Printf("%.0f", p.steps_per_second) + " steps/s  ETA " +
                     FormatDuration(eta) + "  episodes " +
                     std::to_string(p.episodes);
  if (p.episodes > 0) {
    line += "  last return " + Printf("%.4f", p.last_episode_return);
  }
  return line;
}

nlohmann::json SummaryJson(const RunResult& r, const std::string& name) {
  const TaskEvaluation& e = r.final_eval;
  const RunConfig& c = r.resolved;
  nlohmann::json summary = {
      {"name", name},
      {"run_dir", r.run_dir},
      {"env", c.env},
      {"learner", c.learner.kind},
      {"risk", c.risk},
      {"seed", c.seed},
      {"gamma", c.gamma},
      {"w", c.w},
      {"train",
       {{"steps", r.train.steps},
        {"episodes", r.train.episodes},
        {"seconds", r.train.seconds},
        {"steps_per_second",
         r.train.seconds > 0 ? r.train.steps / r.train.seconds : 0.0},
        {"mean_episode_return", r.train.mean_episode_return}}},
      {"eval",
       {{"episodes", e.episodes},
        {"return", e.scalar_return},
        {"undiscounted_return", Dot(c.w, e.undiscounted_return)},
        {"predicted", e.predicted},
        {"bias", e.bias},
        {"discounted_return_vector", e.discounted_return},
        {"undiscounted_return_vector", e.undiscounted_return}}},
      {"wall_seconds", r.wall_seconds},
  };
  if (r.optimal_return) summary["eval"]["optimal_return"] = *r.optimal_return;
  return summary;
}

void PrintSummary(const RunResult& r, const std::string& name,
                  Console& console) {
  const TaskEvaluation& e = r.final_eval;
  const double rate = r.train.seconds > 0 ? r.train.steps / r.train.seconds : 0;
  const auto row = [&console](const std::string& key, const std::string& value) {
    std::string line = "  " + key;
    line.resize(std::max<size_t>(line.size() + 1, 24), ' ');
    console.Line(line + value);
  };
  console.Line("");
  console.Line("run " + name);
  row("task w", ShortWeights(r.resolved.w));
  row("return", Printf("%.4f", e.scalar_return) +
                    "   wᵀG discounted (γ = " + Printf("%g", r.resolved.gamma) +
                    "), mean of " + std::to_string(e.episodes) +
                    " greedy episodes");
  if (r.optimal_return) {
    row("exact optimum", Printf("%.4f", *r.optimal_return) +
                             "   V*(s0) of w by value iteration on the model");
  }
  row("undiscounted return", Printf("%.4f", Dot(r.resolved.w, e.undiscounted_return)));
  row("predicted", Printf("%.4f", e.predicted) +
                       "   v̂(s0) = max_a max_i φ[D_i(s0,a)ᵀw] (" +
                       r.resolved.risk + ")");
  row("bias", Printf("%+.4f", e.bias) +
                  "   predicted − return; negative = underestimation");
  row("train steps", std::to_string(r.train.steps) + " in " +
                         std::to_string(r.train.episodes) + " episodes");
  row("steps/s", Printf("%.0f", rate));
  row("wall time", Printf("%.1f", r.wall_seconds) + " s");
  row("run dir", r.run_dir);
}

}  // namespace

StatusOr<RunConfig> ResolveRunConfig(const RunConfig& config) {
  DSF_ASSIGN_OR_RETURN(Components c, MakeComponents(config));
  return c.resolved;
}

StatusOr<RunResult> RunOne(const RunConfig& config, const RunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  DSF_ASSIGN_OR_RETURN(Components c, MakeComponents(config));
  const RunConfig& rc = c.resolved;
  const std::string name = RunName(rc);
  RunResult result;
  result.run_dir = (fs::path(rc.out_dir) / name).string();
  result.resolved = rc;

  // The run directory, its resolved config and its appended files.
  DSF_RETURN_IF_ERROR(PrepareRunDir(result.run_dir, options.overwrite));
  RunConfig written = rc;
  DSF_RETURN_IF_ERROR(WriteFileAtomic(
      result.run_dir + "/config.toml",
      WriteToml(FieldsOf(written),
                "Resolved config of run " + name +
                    ", written by `dsf train`.\nRe-run it with: dsf train " +
                    result.run_dir + "/config.toml --overwrite")));
  const EnvSpec& spec = c.env->Spec();
  DSF_ASSIGN_OR_RETURN(RunFiles files,
                       RunFiles::Open(result.run_dir, spec.feature_dim));
  std::ostream& out = options.console ? *options.console : std::cout;
  ProgressStyle style = options.progress;
  if (style == ProgressStyle::kAuto) {
    style = options.console == nullptr && ::isatty(STDOUT_FILENO)
                ? ProgressStyle::kTty
                : ProgressStyle::kPlain;
  }
  Console console(out, style, files.log());
  console.Line("run " + name + ": " + rc.learner.kind + " on " + rc.env +
               " (γ = " + Printf("%g", spec.gamma) + "), w = " +
               ShortWeights(rc.w) + ", risk " + rc.risk + ", " +
               std::to_string(rc.train.steps) + " steps");

  // Random streams: training, and one evaluation seed reused by every
  // evaluation so that they differ only by the policy.
  Rng root(static_cast<uint64_t>(rc.seed));
  Rng train_rng = root.Split();
  const uint64_t eval_seed = root.NextU64();
  Library library;
  const auto evaluate = [&](Environment& env,
                            std::span<const Policy* const> policies,
                            int64_t step) {
    Rng eval_rng(eval_seed);
    const TaskEvaluation e =
        EvaluateTask(env, policies, rc.w, *c.risk, rc.eval.episodes, eval_rng);
    files.Evaluation(step, rc.w, e);
    console.Line(EvalLine(step, rc.w, e));
    return e;
  };

  // Algorithm 1, reporting every log_every steps and evaluating the current
  // policy every eval_every steps (the callback fires at their gcd).
  TrainTaskConfig train = rc.train;
  if (rc.eval.eval_every > 0) {
    train.log_every = std::gcd(rc.train.log_every, rc.eval.eval_every);
  }
  int64_t last_report = 0;
  const auto on_progress = [&](const TrainProgress& p) {
    if (p.step % rc.train.log_every == 0 || p.step == p.total_steps) {
      last_report = p.step;
      files.Metric(p.step, "train/episodes", static_cast<double>(p.episodes));
      files.Metric(p.step, "train/steps_per_second", p.steps_per_second);
      if (p.episodes > 0) {
        files.Metric(p.step, "train/episode_return", p.last_episode_return);
      }
      console.Progress(ProgressLine(p));
    }
    if (rc.eval.eval_every > 0 && p.step % rc.eval.eval_every == 0 &&
        p.step < p.total_steps) {
      std::vector<const Policy*> policies = library.Members();
      policies.push_back(&c.learner->Current());
      evaluate(*c.eval_env, policies, p.step);
    }
  };
  result.train = TrainTask(*c.env, *c.learner, library, rc.w, *c.risk, train,
                           train_rng, on_progress);
  console.EndProgress();

  // The finished policy joins the library; the final evaluation is of its
  // (D)GPI policy.
  library.Add(c.learner->FinishTask());
  const int64_t final_step = result.train.steps;
  result.final_eval = evaluate(*c.env, library.Members(), final_step);
  // The exact answer, where the environment has a model to solve.
  if (const TabularModel* model = c.env->Model()) {
    const OptimalSolution best = SolveOptimal(*model, rc.w, rc.gamma);
    const std::vector<double> psi0 = InitialPsi(
        *model, TabularPolicy::Deterministic(best.policy, model->num_actions),
        best.psi);
    result.optimal_return = Dot(rc.w, psi0);
    files.Metric(final_step, "eval/optimal_return", *result.optimal_return);
  }
  files.Metric(final_step, "train/mean_episode_return",
               result.train.mean_episode_return);
  files.Metric(final_step, "train/seconds", result.train.seconds);
  if (result.train.seconds > 0 && last_report != final_step) {
    files.Metric(final_step, "train/steps_per_second",
                 result.train.steps / result.train.seconds);
  }
  result.wall_seconds = std::chrono::duration<double>(
                            std::chrono::steady_clock::now() - start)
                            .count();
  files.Metric(final_step, "time/wall_seconds", result.wall_seconds);
  PrintSummary(result, name, console);
  DSF_RETURN_IF_ERROR(files.status());
  DSF_RETURN_IF_ERROR(console.status());
  DSF_RETURN_IF_ERROR(WriteFileAtomic(result.run_dir + "/summary.json",
                                      SummaryJson(result, name).dump(2) + "\n"));
  return result;
}

}  // namespace dsf
