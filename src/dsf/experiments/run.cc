#include "dsf/experiments/run.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <utility>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/core/rng.h"
#include "dsf/core/weights.h"
#include "dsf/envs/registry.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/envs/tabular/tabular_model.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/console.h"
#include "dsf/experiments/outer_run.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/provenance.h"
#include "dsf/experiments/run_setup.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// The run directory's appended files and the first write error.
class RunFiles {
 public:
  static StatusOr<RunFiles> Open(const std::string& dir, int d) {
    const std::string eval_header =
        EvalCsvHeader("iteration,step", d);
    DSF_ASSIGN_OR_RETURN(MetricsWriter metrics,
                         MetricsWriter::Open(dir + "/metrics.csv"));
    DSF_ASSIGN_OR_RETURN(LineAppender eval,
                         LineAppender::Open(dir + "/eval.csv", eval_header));
    DSF_ASSIGN_OR_RETURN(LineAppender log,
                         LineAppender::Open(dir + "/log.txt"));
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

std::string EvalLine(int64_t step, std::span<const double> w,
                     const TaskEvaluation& e) {
  return "eval  step " + std::to_string(step) + "  return " +
         Printf("%.4f", e.scalar_return) + "  undiscounted " +
         Printf("%.4f", Dot(w, e.undiscounted_return)) + "  predicted " +
         Printf("%.4f", e.predicted) + "  bias " + Printf("%+.4f", e.bias);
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
  summary["provenance"] = ProvenanceJson(CurrentProvenance(), c.threads);
  return summary;
}

void PrintSummary(const RunResult& r, const std::string& name,
                  Console& console) {
  const TaskEvaluation& e = r.final_eval;
  const double rate = r.train.seconds > 0 ? r.train.steps / r.train.seconds : 0;
  const auto row = [&console](const std::string& key,
                              const std::string& value) {
    std::string line = "  " + key;
    line.resize(std::max<size_t>(line.size() + 1, 24), ' ');
    console.Line(line + value);
  };
  console.Line("");
  console.Line("run " + name);
  row("task w", ShortWeights(r.resolved.w));
  row("return", Printf("%.4f", e.scalar_return) + "   wᵀG discounted (γ = " +
                    Printf("%g", r.resolved.gamma) + "), mean of " +
                    std::to_string(e.episodes) + " greedy episodes");
  if (r.optimal_return) {
    row("exact optimum", Printf("%.4f", *r.optimal_return) +
                             "   V*(s0) of w by value iteration on the model");
  }
  row("undiscounted return",
      Printf("%.4f", Dot(r.resolved.w, e.undiscounted_return)));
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
  DSF_ASSIGN_OR_RETURN(Components c,
                       MakeComponents(config, /*make_learner=*/false));
  return c.resolved;
}

StatusOr<RunResult> RunOne(const RunConfig& config, const RunOptions& options) {
  if (config.algorithm != kAlgorithmSingle) return RunOuter(config, options);
  const auto start = std::chrono::steady_clock::now();
  DSF_ASSIGN_OR_RETURN(Components c, MakeComponents(config));
  const RunConfig& rc = c.resolved;
  const std::string name = RunName(rc);
  RunResult result;
  result.run_dir = (fs::path(rc.out_dir) / name).string();
  result.resolved = rc;

  // The run directory, its resolved config and its appended files.
  DSF_ASSIGN_OR_RETURN(const RunLock lock,
                       PrepareRunDir(result.run_dir, options.overwrite));
  RunConfig written = rc;
  DSF_RETURN_IF_ERROR(WriteFileAtomic(
      result.run_dir + "/config.toml",
      WriteToml(FieldsOf(written),
                "Resolved config of run " + name +
                    ", written by `dsf train`.\nRe-run it with: dsf train " +
                    result.run_dir + "/config.toml --overwrite\n\n" +
                    ProvenanceComment(CurrentProvenance(), rc.threads))));
  const EnvSpec& spec = c.env->Spec();
  DSF_ASSIGN_OR_RETURN(RunFiles files,
                       RunFiles::Open(result.run_dir, spec.feature_dim));
  std::ostream& out = options.console ? *options.console : std::cout;
  Console console(out, ResolveStyle(options), files.log());
  console.Line("run " + name + ": " + rc.learner.kind + " on " + rc.env +
               " (γ = " + Printf("%g", spec.gamma) +
               "), w = " + ShortWeights(rc.w) + ", risk " + rc.risk + ", " +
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
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  files.Metric(final_step, "time/wall_seconds", result.wall_seconds);
  PrintSummary(result, name, console);
  DSF_RETURN_IF_ERROR(files.status());
  DSF_RETURN_IF_ERROR(console.status());
  DSF_RETURN_IF_ERROR(
      WriteFileAtomic(result.run_dir + "/summary.json",
                      SummaryJson(result, name).dump(2) + "\n"));
  return result;
}

}  // namespace dsf
