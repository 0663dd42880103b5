#include "dsf/experiments/outer_run.h"

#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "dsf/algorithms/corner_weights.h"
#include "dsf/algorithms/evaluate.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/morl_metrics.h"
#include "dsf/core/check.h"
#include "dsf/core/weights.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/console.h"
#include "dsf/experiments/outer_eval.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/provenance.h"
#include "dsf/experiments/run_setup.h"
#include "dsf/experiments/task_loop.h"
#include "dsf/experiments/true_front.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The iteration named by DSF_TEST_KILL_IN_ITERATION, or 0.
int KillIteration() {
  const char* text = std::getenv("DSF_TEST_KILL_IN_ITERATION");
  return text == nullptr ? 0 : std::atoi(text);
}

// The appended files of an outer run.
struct OuterFiles {
  static StatusOr<OuterFiles> Open(const std::string& dir, int d) {
    const std::string header = EvalCsvHeader("iteration,task", d);
    DSF_ASSIGN_OR_RETURN(MetricsWriter metrics,
                         MetricsWriter::Open(dir + "/metrics.csv"));
    DSF_ASSIGN_OR_RETURN(LineAppender eval,
                         LineAppender::Open(dir + "/eval.csv", header));
    DSF_ASSIGN_OR_RETURN(LineAppender log,
                         LineAppender::Open(dir + "/log.txt"));
    return OuterFiles{dir, std::move(metrics), std::move(eval), std::move(log)};
  }

  // Cuts the files back to their sizes at a checkpoint.
  static Status Truncate(const std::string& dir, const OuterCheckpoint& c) {
    const std::pair<const char*, int64_t> sizes[] = {
        {"eval.csv", c.eval_bytes},
        {"metrics.csv", c.metrics_bytes},
        {"log.txt", c.log_bytes}};
    for (const auto& [name, bytes] : sizes) {
      const std::string path = dir + "/" + name;
      std::error_code ec;
      const auto size = fs::file_size(path, ec);
      if (ec || static_cast<int64_t>(size) < bytes) {
        return Status::FailedPrecondition(
            "'" + path + "' is shorter than at the checkpoint (" +
            std::to_string(bytes) +
            " bytes); the run directory was changed "
            "after the run, so it cannot be resumed");
      }
      fs::resize_file(path, static_cast<uintmax_t>(bytes), ec);
      if (ec) {
        return Status::IoError("cannot truncate '" + path +
                               "': " + ec.message());
      }
    }
    return Status::Ok();
  }

  // The sizes of the three files now, into the checkpoint.
  void Sizes(OuterCheckpoint* c) const {
    std::error_code ec;
    c->eval_bytes = static_cast<int64_t>(fs::file_size(dir + "/eval.csv", ec));
    c->metrics_bytes =
        static_cast<int64_t>(fs::file_size(dir + "/metrics.csv", ec));
    c->log_bytes = static_cast<int64_t>(fs::file_size(dir + "/log.txt", ec));
  }

  void Metric(int64_t iteration, int64_t step, std::string_view key,
              double value) {
    if (status.ok()) status = metrics.Write(iteration, step, key, value);
  }

  std::string dir;
  MetricsWriter metrics;
  LineAppender eval;
  LineAppender log;
  Status status;
};

// Everything an outer run holds between iterations.
struct OuterRun {
  RunConfig rc;  // resolved
  Components c;
  std::string run_dir, name;
  std::unique_ptr<FeatureRangeEnv> train_env;  // φ range for the OLS box
  std::vector<std::vector<double>> tests;      // [test_tasks][D]
  std::unique_ptr<TaskLoop> loop;
  Library library;
  OuterCheckpoint done;  // as of the last completed iteration
  RunResult result;
  // the known front the MORL metrics compare with (true_front.h)
  std::optional<TrueFront> true_front;
  // the box of a model's φ, computed once (a scan of every outcome)
  mutable std::optional<FeatureBox> model_box;
};

// The OLS box: from the model when there is one, else from φ seen so far.
FeatureBox Box(const OuterRun& run) {
  const Environment& env = *run.c.env;
  if (const TabularModel* model = env.Model()) {
    if (!run.model_box) {
      run.model_box = FeatureBoxFromModel(*model, run.rc.gamma);
    }
    return *run.model_box;
  }
  const int d = env.Spec().feature_dim;
  if (!run.train_env->seen())
    return {std::vector<double>(d, 0.0), std::vector<double>(d, 0.0)};
  return FeatureBoxFromRange(run.train_env->phi_min(), run.train_env->phi_max(),
                             run.rc.gamma);
}

// The value vector of a new policy trained for w (docs/design.md §7).
MonteCarloValue ValueVector(OuterRun& run, const Policy& policy,
                            std::span<const double> w, int k) {
  Rng rng = StreamRng(static_cast<uint64_t>(run.rc.seed), Stream::kValue, k);
  if (run.rc.value_source == "predicted") {
    return {PredictedValueVector(*run.c.eval_env, policy, w, *run.c.risk,
                                 run.rc.eval.episodes, rng),
            false};
  }
  const std::vector<const Policy*> members = run.library.Members();
  return MonteCarloValueVector(
      *run.c.eval_env, members, policy, w, *run.c.risk, run.rc.eval.episodes,
      run.rc.value_source == "monte_carlo_best", rng);
}

// The evaluation protocol after iteration k (docs/design.md §8): one eval.csv
// row per test task, the summary into metrics.csv. Returns the expected
// return and the bias summary.
struct IterationEval {
  double expected_return = 0;
  double smp_value = 0;  // mean over the test tasks: EUM
  SampleSummary bias;
};
IterationEval EvaluateLibrary(OuterRun& run, OuterFiles& files, int k,
                              int kill_iteration) {
  const RunConfig& rc = run.rc;
  const std::vector<const Policy*> members = run.library.Members();
  double expected = 0, undiscounted = 0, predicted = 0, smp = 0;
  std::vector<double> biases;
  for (size_t j = 0; j < run.tests.size(); ++j) {
    const std::vector<double>& w = run.tests[j];
    Rng rng = StreamRng(static_cast<uint64_t>(rc.seed), Stream::kEvaluation, j);
    const TaskEvaluation e = EvaluateTask(*run.c.eval_env, members, w,
                                          *run.c.risk, rc.eval.episodes, rng);
    const double u = Dot(w, e.undiscounted_return);
    expected += e.scalar_return;
    undiscounted += u;
    predicted += e.predicted;
    smp += SmpValue(run.loop->vectors(), w);
    biases.push_back(e.bias);
    std::string row = std::to_string(k) + "," + std::to_string(j);
    for (double x : w) row += "," + FormatCsvNumber(x);
    for (double x : {e.scalar_return, u, e.predicted, e.bias}) {
      row += "," + FormatCsvNumber(x);
    }
    row += "," + std::to_string(e.episodes);
    if (files.status.ok()) files.status = files.eval.Append(row);
    // the resume test's kill: rows of a partial iteration are on disk
    if (k == kill_iteration && 2 * (j + 1) >= run.tests.size()) {
      ::raise(SIGKILL);
    }
  }
  const double n = static_cast<double>(run.tests.size());
  IterationEval out;
  out.expected_return = expected / n;
  out.smp_value = smp / n;
  out.bias = Summarize(biases);
  const int64_t step = run.done.total_steps;
  files.Metric(k, step, "eval/expected_return", out.expected_return);
  files.Metric(k, step, "eval/undiscounted_return", undiscounted / n);
  files.Metric(k, step, "eval/smp_value", smp / n);
  files.Metric(k, step, "eval/predicted", predicted / n);
  files.Metric(k, step, "eval/bias_mean", out.bias.mean);
  files.Metric(k, step, "eval/bias_median", out.bias.median);
  files.Metric(k, step, "eval/bias_p10", out.bias.p10);
  files.Metric(k, step, "eval/bias_p90", out.bias.p90);
  files.Metric(k, step, "eval/bias_max", out.bias.max);
  return out;
}

// The standard MORL metrics of the CCS after iteration k (docs/design.md
// §8), after the iteration's other metrics: EUM (the SMP value's alias),
// hypervolume above eval.hv_reference (default: the OLS box's lower
// corner), sparsity, and against a known front IGD and the maximum utility
// loss over the simplex (at the CCS's corner weights). A metric that
// cannot be computed is left out and the log says why.
void MorlMetrics(OuterRun& run, OuterFiles& files, Console& console, int k,
                 const IterationEval& eval) {
  const int64_t step = run.done.total_steps;
  const std::vector<std::vector<double>>& ccs = run.loop->vectors();
  const int d = run.c.env->Spec().feature_dim;
  files.Metric(k, step, "eval/eum", eval.smp_value);
  const std::vector<double> ref = run.rc.eval.hv_reference.empty()
                                      ? Box(run).lo
                                      : run.rc.eval.hv_reference;
  const StatusOr<double> hv = Hypervolume(ccs, ref);
  if (hv.ok()) {
    files.Metric(k, step, "morl/hypervolume", *hv);
  } else {
    console.Line("iteration " + std::to_string(k) +
                 ": morl/hypervolume left out: " + hv.status().message());
  }
  files.Metric(k, step, "morl/sparsity", Sparsity(ccs));
  if (!run.true_front || ccs.empty()) return;
  files.Metric(k, step, "morl/igd", Igd(ccs, run.true_front->vectors));
  StatusOr<std::vector<std::vector<double>>> corners =
      d >= 2 ? CornerWeights(ccs, d)
             : StatusOr<std::vector<std::vector<double>>>(
                   std::vector<std::vector<double>>{{1.0}});
  if (corners.ok()) {
    files.Metric(k, step, "morl/max_utility_loss",
                 MaxUtilityLoss(ccs, run.true_front->vectors, *corners));
  } else {
    console.Line("iteration " + std::to_string(k) +
                 ": morl/max_utility_loss left out: " +
                 corners.status().message());
  }
}

// One iteration (the outline in outer_run.h). Returns false when the loop
// has no task left.
StatusOr<bool> RunIteration(OuterRun& run, OuterFiles& files, Console& console,
                            Clock::time_point session_start,
                            int session_iterations, int kill_iteration) {
  const RunConfig& rc = run.rc;
  const auto iteration_start = Clock::now();
  run.loop->SetBox(Box(run));
  const int k = run.done.iteration + 1;
  if (!run.library.empty()) {
    // GPI-LS: the library's (D)GPI value vector at each queued weight
    Rng rng = StreamRng(static_cast<uint64_t>(rc.seed), Stream::kGpiPriority,
                        static_cast<uint64_t>(k));
    const std::vector<const Policy*> members = run.library.Members();
    DSF_RETURN_IF_ERROR(
        run.loop->Reprioritize([&](std::span<const double> w) {
          return EvaluateTask(*run.c.eval_env, members, w, *run.c.risk,
                              rc.eval.episodes, rng)
              .discounted_return;
        }));
  }
  const std::optional<std::vector<double>> next = run.loop->NextWeight();
  if (!next) return false;
  const std::vector<double>& w = *next;
  const std::string of =
      std::to_string(k) + "/" + std::to_string(run.loop->max_iterations());
  console.Line("iteration " + of + "  w = " + ShortWeights(w));

  // Algorithm 1 for w, acting with (D)GPI over the library.
  Rng train_rng = StreamRng(static_cast<uint64_t>(rc.seed), Stream::kTrain, k);
  const auto on_progress = [&](const TrainProgress& p) {
    console.Progress("iteration " + of + "  " + ProgressLine(p));
  };
  const TrainTaskResult trained =
      TrainTask(*run.train_env, *run.c.learner, run.library, w, *run.c.risk,
                rc.train, train_rng, on_progress);
  console.EndProgress();
  // Members the learner updated while it trained (the tabular
  // update_library) get new policy files, under new names so that the
  // previous state.json and its files stay intact until the new one is in
  // place; the old files go after it.
  std::vector<std::string> replaced_files;
  for (const int i : run.c.learner->ChangedLibraryMembers()) {
    std::string& file = run.done.policy_files[i];
    if (file.empty()) continue;  // an exact member: solved again on resume
    replaced_files.push_back(file);
    file = "policy_" + std::to_string(i) + "_" + std::to_string(k) + ".bin";
    DSF_RETURN_IF_ERROR(WritePolicyFile(CheckpointDir(run.run_dir) + "/" + file,
                                        run.library.at(i),
                                        &run.done.policy_checksums[i]));
  }
  std::unique_ptr<Policy> policy = run.c.learner->FinishTask();

  // Its value vector goes to the loop; the policy joins the library when
  // the loop keeps it (Algorithm 2, line 12).
  const MonteCarloValue valued = ValueVector(run, *policy, w, k);
  const std::vector<double>& value = valued.vector;
  DSF_ASSIGN_OR_RETURN(const bool joined, run.loop->AddPolicy(w, value));
  if (joined) {
    // an exact policy is solved again on resume rather than stored
    std::string file, checksum;
    if (run.c.learner->LearnsFromExperience()) {
      file = "policy_" + std::to_string(run.library.size()) + ".bin";
      DSF_RETURN_IF_ERROR(WritePolicyFile(
          CheckpointDir(run.run_dir) + "/" + file, *policy, &checksum));
    }
    run.done.policy_files.push_back(file);
    run.done.policy_checksums.push_back(checksum);
    run.done.policy_tasks.emplace_back(w.begin(), w.end());
    run.library.Add(std::move(policy));
  }
  run.done.total_steps += trained.steps;

  // The evaluation protocol on the library after iteration k.
  DSF_CHECK_MSG(!run.library.empty(), "the first policy always joins");
  const IterationEval eval = EvaluateLibrary(run, files, k, kill_iteration);
  const int64_t step = run.done.total_steps;
  for (const auto& [key, x] : run.loop->Metrics())
    files.Metric(k, step, key, x);
  files.Metric(k, step, "outer/library_size", run.library.size());
  files.Metric(k, step, "outer/joined", joined ? 1.0 : 0.0);
  if (rc.value_source == "monte_carlo_best") {
    // 1 where the new policy's own episodes beat the (D)GPI ones
    files.Metric(k, step, "outer/value_from_own", valued.own ? 1.0 : 0.0);
  }
  for (size_t i = 0; i < w.size(); ++i) {
    files.Metric(k, step, "outer/w_" + std::to_string(i), w[i]);
    files.Metric(k, step, "outer/value_" + std::to_string(i), value[i]);
  }
  files.Metric(k, step, "train/steps", static_cast<double>(trained.steps));
  files.Metric(k, step, "train/episodes",
               static_cast<double>(trained.episodes));
  files.Metric(k, step, "train/mean_episode_return",
               trained.mean_episode_return);
  files.Metric(k, step, "train/seconds", trained.seconds);
  files.Metric(k, step, "train/steps_per_second",
               trained.seconds > 0 ? trained.steps / trained.seconds : 0.0);
  const double wall = run.done.wall_seconds + SecondsSince(iteration_start);
  files.Metric(k, step, "time/wall_seconds", wall);
  MorlMetrics(run, files, console, k, eval);

  // Progress: what changed, and how long the rest may take (an upper bound:
  // OLS may stop before max_iterations).
  const double per_iteration =
      SecondsSince(session_start) / (session_iterations + 1);
  console.Line(
      "iteration " + of + "  value " + ShortWeights(value) +
      (joined ? "  joined" : "  not kept") + "  ccs " +
      std::to_string(run.loop->vectors().size()) + "  " +
      run.loop->ProgressText() + "  expected return " +
      Printf("%.4f", eval.expected_return) + "  bias mean " +
      Printf("%+.4g", eval.bias.mean) + " max " +
      Printf("%+.4g", eval.bias.max) + "  ETA ≤ " +
      FormatDuration(per_iteration * (run.loop->max_iterations() - k)));
  DSF_RETURN_IF_ERROR(files.status);
  DSF_RETURN_IF_ERROR(console.status());

  // ccs.json, then the checkpoint (state.json last).
  DSF_RETURN_IF_ERROR(
      WriteFileAtomic(run.run_dir + "/ccs.json",
                      CcsJson(run.loop->vectors(), run.loop->weights())));
  run.done.iteration = k;
  run.done.wall_seconds = wall;
  run.done.expected_return = eval.expected_return;
  run.loop->Save(&run.done);
  if (run.train_env->seen()) {
    run.done.phi_seen = true;
    run.done.phi_min = run.train_env->phi_min();
    run.done.phi_max = run.train_env->phi_max();
  }
  files.Sizes(&run.done);
  // The learner's own state (deep learners: replay buffer, counters), then
  // state.json naming it, then the previous iteration's state file.
  const std::string previous_learner_file = run.done.learner_file;
  const std::string learner_file = "learner_" + std::to_string(k) + ".bin";
  bool learner_written = false;
  DSF_RETURN_IF_ERROR(WriteLearnerFile(
      CheckpointDir(run.run_dir) + "/" + learner_file, *run.c.learner,
      &learner_written, &run.done.learner_checksum));
  run.done.learner_file = learner_written ? learner_file : "";
  DSF_RETURN_IF_ERROR(WriteCheckpoint(run.run_dir, run.done));
  if (!previous_learner_file.empty() &&
      previous_learner_file != run.done.learner_file) {
    std::error_code ignored;
    fs::remove(CheckpointDir(run.run_dir) + "/" + previous_learner_file,
               ignored);
  }
  for (const std::string& file : replaced_files) {
    std::error_code ignored;
    fs::remove(CheckpointDir(run.run_dir) + "/" + file, ignored);
  }
  run.result.expected_return = eval.expected_return;
  run.result.train = trained;
  return true;
}

// Deep Sea Treasure has a known front (DeepSeaTreasureFront): how many of
// its ten points the CCS holds within 1% and within 2% in both components.
struct FrontRecovery {
  int within_1pct = 0;
  int within_2pct = 0;
  int points = 0;
};
std::optional<FrontRecovery> KnownFrontRecovery(const OuterRun& run) {
  if (!run.c.env->Spec().name.starts_with("deep_sea_treasure")) {
    return std::nullopt;
  }
  const std::vector<std::vector<double>>& ccs = run.loop->vectors();
  return FrontRecovery{
      .within_1pct = DeepSeaTreasureFrontPointsWithin(ccs, run.rc.gamma, 0.01),
      .within_2pct = DeepSeaTreasureFrontPointsWithin(ccs, run.rc.gamma, 0.02),
      .points = static_cast<int>(kDeepSeaTreasures.size())};
}

nlohmann::json SummaryJson(const OuterRun& run) {
  const RunConfig& c = run.rc;
  nlohmann::json summary = {{"name", run.name},
                           {"run_dir", run.run_dir},
                           {"env", c.env},
                           {"algorithm", c.algorithm},
                           {"learner", c.learner.kind},
                           {"risk", c.risk},
                           {"value_source", c.value_source},
                           {"seed", c.seed},
                           {"gamma", c.gamma},
                           {"iterations", run.done.iteration},
                           {"total_train_steps", run.done.total_steps},
                           {"expected_return", run.result.expected_return},
                           {"ccs_size", run.loop->vectors().size()},
                           {"wall_seconds", run.done.wall_seconds}};
  if (const auto front = KnownFrontRecovery(run)) {
    summary["front_points"] = front->points;
    summary["front_points_within_1pct"] = front->within_1pct;
    summary["front_points_within_2pct"] = front->within_2pct;
  }
  summary["provenance"] = ProvenanceJson(CurrentProvenance(), c.threads);
  return summary;
}

// Runs iterations until the loop is done, then writes the summary.
StatusOr<RunResult> Continue(OuterRun& run, OuterFiles& files,
                             Console& console) {
  const auto session_start = Clock::now();
  const int kill_iteration = KillIteration();
  int session_iterations = 0;
  while (true) {
    DSF_ASSIGN_OR_RETURN(const bool ran,
                         RunIteration(run, files, console, session_start,
                                      session_iterations, kill_iteration));
    if (!ran) break;
    ++session_iterations;
  }
  console.Line("run " + run.name + ": " + std::to_string(run.done.iteration) +
               " iterations, " + std::to_string(run.loop->vectors().size()) +
               " value vectors (ccs.json), expected return " +
               Printf("%.4f", run.result.expected_return) + " over " +
               std::to_string(run.tests.size()) + " test tasks, " +
               Printf("%.1f", run.done.wall_seconds) + " s; outputs in " +
               run.run_dir);
  if (const auto front = KnownFrontRecovery(run)) {
    console.Line("known front: " + std::to_string(front->within_1pct) + "/" +
                 std::to_string(front->points) + " points within 1%, " +
                 std::to_string(front->within_2pct) + "/" +
                 std::to_string(front->points) +
                 " within 2% (ccs.json against DeepSeaTreasureFront, γ = " +
                 Printf("%g", run.rc.gamma) + ")");
  }
  DSF_RETURN_IF_ERROR(console.status());
  DSF_RETURN_IF_ERROR(WriteFileAtomic(run.run_dir + "/summary.json",
                                      SummaryJson(run).dump(2) + "\n"));
  // the run is complete: a resume from now on changes nothing
  run.done.finished = true;
  DSF_RETURN_IF_ERROR(WriteCheckpoint(run.run_dir, run.done));
  run.result.run_dir = run.run_dir;
  run.result.resolved = run.rc;
  run.result.iterations = run.done.iteration;
  run.result.ccs_vectors = run.loop->vectors();
  run.result.ccs_weights = run.loop->weights();
  run.result.wall_seconds = run.done.wall_seconds;
  return std::move(run.result);
}

// The parts every outer run has, fresh or resumed.
StatusOr<std::unique_ptr<OuterRun>> Prepare(const RunConfig& config,
                                            std::string run_dir) {
  auto run = std::make_unique<OuterRun>();
  DSF_ASSIGN_OR_RETURN(run->c, MakeComponents(config));
  run->rc = run->c.resolved;
  run->name = RunName(run->rc);
  run->run_dir = run_dir.empty()
                     ? (fs::path(run->rc.out_dir) / run->name).string()
                     : std::move(run_dir);
  run->train_env = std::make_unique<FeatureRangeEnv>(*run->c.env);
  run->tests =
      TestTasks(run->c.env->Spec().feature_dim, run->rc.eval.test_tasks,
                static_cast<uint64_t>(run->rc.eval.test_seed));
  return run;
}

// The known front the MORL metrics compare with (true_front.h) into
// run.true_front, and true_front.json. An exact CCS is solved with a
// progress line at most every second and a log line at the end; on resume
// the one in true_front.json, found for this environment and γ, is read
// back instead. No known front is not an error of the run: its metrics are
// left out and the log says why.
Status FindTrueFront(OuterRun& run, Console& console, bool resume) {
  const std::string path = run.run_dir + "/true_front.json";
  std::optional<TrueFront> previous;
  if (resume) {
    if (const StatusOr<std::string> text = ReadFile(path); text.ok()) {
      StatusOr<TrueFront> parsed = ParseTrueFrontJson(*text);
      if (parsed.ok()) previous = std::move(parsed).value();
    }
  }
  const std::string& env = run.c.env->Spec().name;
  const auto start = Clock::now();
  auto last_progress = start;
  int solves = 0;
  const auto on_solve = [&](int done, int vectors) {
    solves = done;
    if (done > 1 && SecondsSince(last_progress) < 1.0) return;
    last_progress = Clock::now();
    console.Progress("true front: exact CCS of " + env + ", " +
                     std::to_string(done) + " value-iteration solves, " +
                     std::to_string(vectors) + " vectors, " +
                     FormatDuration(SecondsSince(start)));
  };
  StatusOr<std::optional<TrueFront>> front = KnownTrueFront(
      run.rc, *run.c.env, previous ? &*previous : nullptr, on_solve);
  console.EndProgress();
  if (!front.ok()) {
    console.Line("no true front: " + front.status().message());
    return Status::Ok();
  }
  run.true_front = std::move(front).value();
  if (!run.true_front) return Status::Ok();
  if (run.true_front->source == "exact_ccs") {
    const std::string vectors =
        std::to_string(run.true_front->vectors.size()) + " vectors";
    if (solves == 0) {
      console.Line("true front: the exact CCS of " + env + " in " + path +
                   " (" + vectors + ")");
      return Status::Ok();
    }
    console.Line("true front: exact CCS of " + env + ", " + vectors + " from " +
                 std::to_string(solves) + " value-iteration solves in " +
                 FormatDuration(SecondsSince(start)) + " (" + path + ")");
  }
  return WriteFileAtomic(path, TrueFrontJson(*run.true_front));
}

// `--resume` of a complete run: says so and touches nothing (not even
// log.txt).
StatusOr<RunResult> Finished(const std::string& run_dir,
                             const RunConfig& config,
                             const OuterCheckpoint& checkpoint,
                             const RunOptions& options) {
  RunResult result;
  result.run_dir = run_dir;
  result.resolved = config;
  result.iterations = checkpoint.iteration;
  result.expected_return = checkpoint.expected_return;
  result.wall_seconds = checkpoint.wall_seconds;
  if (checkpoint.ols) {
    result.ccs_vectors = checkpoint.ols->vectors;
    result.ccs_weights = checkpoint.ols->weights;
  } else if (checkpoint.wcpi) {
    result.ccs_vectors = checkpoint.wcpi->vectors;
    result.ccs_weights = checkpoint.wcpi->weights;
  }
  std::ostream& out = options.console ? *options.console : std::cout;
  out << "run " << RunName(config) << " is complete (" << checkpoint.iteration
      << " iterations"
      << (checkpoint.version >= 2
              ? ", expected return " +
                    Printf("%.4f", checkpoint.expected_return)
              : std::string())
      << "; summary.json, ccs.json and eval.csv in " << run_dir
      << "); nothing to resume, nothing changed\n";
  return result;
}

std::string StartLine(const OuterRun& run) {
  const RunConfig& rc = run.rc;
  return "run " + run.name + ": " + rc.algorithm + " with " + rc.learner.kind +
         " on " + rc.env + " (γ = " + Printf("%g", rc.gamma) + "), risk " +
         rc.risk + ", value " + rc.value_source + ", " +
         std::to_string(rc.train.steps) + " steps per task, " +
         std::to_string(run.tests.size()) + " test tasks";
}

}  // namespace

StatusOr<RunResult> RunOuter(const RunConfig& config,
                             const RunOptions& options) {
  DSF_CHECK_MSG(config.algorithm != kAlgorithmSingle,
                "RunOuter of a single run");
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<OuterRun> run, Prepare(config, ""));

  // The run directory, its resolved config and its appended files.
  DSF_ASSIGN_OR_RETURN(
      const RunLock lock,
      PrepareRunDir(run->run_dir, options.overwrite));
  RunConfig written = run->rc;
  DSF_RETURN_IF_ERROR(WriteFileAtomic(
      run->run_dir + "/config.toml",
      WriteToml(FieldsOf(written),
                "Resolved config of run " + run->name +
                    ", written by `dsf train`.\nContinue a killed run with: "
                    "dsf train --resume " +
                    run->run_dir + "\n\n" +
                    ProvenanceComment(CurrentProvenance(), run->rc.threads))));
  const int d = run->c.env->Spec().feature_dim;
  DSF_ASSIGN_OR_RETURN(OuterFiles files, OuterFiles::Open(run->run_dir, d));
  std::ostream& out = options.console ? *options.console : std::cout;
  Console console(out, ResolveStyle(options), &files.log);
  console.Line(StartLine(*run));
  DSF_RETURN_IF_ERROR(FindTrueFront(*run, console, /*resume=*/false));

  // The loop, and the checkpoint of iteration 0 (so that a kill in the
  // first iteration is resumable too), with the config a resume must keep.
  DSF_ASSIGN_OR_RETURN(run->loop, MakeTaskLoop(run->rc, d, Box(*run), nullptr));
  run->loop->Save(&run->done);
  run->done.config = WriteToml(FieldsOf(written));
  files.Sizes(&run->done);
  DSF_RETURN_IF_ERROR(WriteCheckpoint(run->run_dir, run->done));
  return Continue(*run, files, console);
}

StatusOr<RunResult> ResumeRun(const std::string& run_dir,
                              const RunOptions& options) {
  // The run's own resolved config and its last checkpoint.
  const std::string config_path = run_dir + "/config.toml";
  std::error_code ec;
  if (!fs::exists(config_path, ec)) {
    return Status::NotFound(
        "'" + run_dir +
        "' is not a run directory (no config.toml); "
        "--resume takes the directory a run wrote, e.g. "
        "runs/deep_sea_treasure__sfols__exact_neutral__seed0");
  }
  // one process at a time: a second resume would append every row twice
  DSF_ASSIGN_OR_RETURN(const RunLock lock,
                       RunLock::Acquire(run_dir, "run directory"));
  DSF_ASSIGN_OR_RETURN(RunConfig config, LoadRunConfig(config_path, {}));
  if (config.algorithm == kAlgorithmSingle) {
    return Status::InvalidArgument(
        "'" + run_dir +
        "' is a single-task run (algorithm = \"single\"), "
        "which has no checkpoints; --resume continues outer-loop runs");
  }
  DSF_ASSIGN_OR_RETURN(OuterCheckpoint checkpoint, ReadCheckpoint(run_dir));
  // A complete run stays as it is (version 1 checkpoints have no flag:
  // their summary.json is written only when the loop has ended).
  if (checkpoint.finished ||
      (checkpoint.version == 1 && fs::exists(run_dir + "/summary.json", ec))) {
    return Finished(run_dir, config, checkpoint, options);
  }
  DSF_ASSIGN_OR_RETURN(std::unique_ptr<OuterRun> run, Prepare(config, run_dir));
  // The config it started with (version 2): an edited config.toml would
  // mix iterations of two configs in one directory.
  DSF_RETURN_IF_ERROR(CheckConfigUnchanged(config_path, checkpoint, run->rc));

  // The library, the loop and the φ range as they were.
  DSF_ASSIGN_OR_RETURN(
      run->library,
      RestoreLibrary(run_dir, checkpoint, *run->c.learner, run->c.env->Spec(),
                     PolicyQuantiles(run->rc.learner)));
  // the learner's own state (deep learners: replay buffer, task counter)
  if (!checkpoint.learner_file.empty()) {
    DSF_RETURN_IF_ERROR(ReadLearnerFile(
        CheckpointDir(run_dir) + "/" + checkpoint.learner_file,
        *run->c.learner, checkpoint.learner_checksum));
  }
  run->result.expected_return = checkpoint.expected_return;
  if (checkpoint.phi_seen) {
    run->train_env->Include(checkpoint.phi_min, checkpoint.phi_max);
  }
  const int d = run->c.env->Spec().feature_dim;
  DSF_ASSIGN_OR_RETURN(run->loop,
                       MakeTaskLoop(run->rc, d, Box(*run), &checkpoint));
  run->done = std::move(checkpoint);

  // The appended files without the rows of the interrupted iteration.
  DSF_RETURN_IF_ERROR(OuterFiles::Truncate(run_dir, run->done));
  DSF_ASSIGN_OR_RETURN(OuterFiles files, OuterFiles::Open(run_dir, d));
  std::ostream& out = options.console ? *options.console : std::cout;
  Console console(out, ResolveStyle(options), &files.log);
  console.Line(StartLine(*run));
  console.Line("resumed after iteration " +
               std::to_string(run->done.iteration) + " from " +
               CheckpointDir(run_dir));
  DSF_RETURN_IF_ERROR(FindTrueFront(*run, console, /*resume=*/true));
  return Continue(*run, files, console);
}

}  // namespace dsf
