#include "dsf/experiments/transfer.h"

#include <filesystem>
#include <utility>

#include "dsf/core/weights.h"
#include "dsf/envs/tabular/oracles.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/console.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run_setup.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

constexpr const char* kExample =
    "runs/deep_sea_treasure__sfols__exact_neutral__seed0";

}  // namespace

StatusOr<SavedRun> LoadSavedRun(const std::string& run_dir) {
  // a run directory of an outer loop, with a checkpoint
  std::error_code ec;
  if (!fs::is_directory(run_dir, ec)) {
    return Status::NotFound("'" + run_dir +
                            "' is not a directory; pass the run directory "
                            "that `dsf train` wrote, e.g. " +
                            kExample);
  }
  const std::string config_path = run_dir + "/config.toml";
  if (!fs::exists(config_path, ec)) {
    return Status::NotFound("'" + run_dir +
                            "' is not a run directory (no config.toml); "
                            "pass the directory that `dsf train` wrote, e.g. " +
                            kExample);
  }
  DSF_ASSIGN_OR_RETURN(RunConfig config, LoadRunConfig(config_path, {}));
  if (config.algorithm == kAlgorithmSingle) {
    return Status::InvalidArgument(
        "'" + run_dir +
        "' is a single-task run (algorithm = \"single\"), which saves no "
        "library; train an outer loop (sfols, rdsfols, wcpi, dgpi_wcpi)");
  }
  if (!fs::exists(CheckpointDir(run_dir) + "/state.json", ec)) {
    return Status::NotFound(
        "'" + run_dir +
        "' holds no checkpoint (checkpoint/state.json), so no library to "
        "load; it was not written by `dsf train` of an outer-loop config, or "
        "the checkpoint was removed");
  }
  DSF_ASSIGN_OR_RETURN(OuterCheckpoint checkpoint, ReadCheckpoint(run_dir));

  // the run's parts, and its library as of the checkpoint
  DSF_ASSIGN_OR_RETURN(Components c,
                       MakeComponents(config));
  DSF_RETURN_IF_ERROR(CheckConfigUnchanged(config_path, checkpoint, c.resolved));
  SavedRun run;
  run.run_dir = run_dir;
  run.config = c.resolved;
  run.iteration = checkpoint.iteration;
  run.env = std::move(c.env);
  run.risk = std::move(c.risk);
  run.learner = std::move(c.learner);
  DSF_ASSIGN_OR_RETURN(run.library,
                       RestoreLibrary(run_dir, checkpoint, *run.learner,
                                      run.env->Spec(),
                                      PolicyQuantiles(run.config.learner)));
  if (run.library.empty()) {
    return Status::FailedPrecondition(
        "'" + run_dir + "' has no policy yet (checkpoint after iteration " +
        std::to_string(checkpoint.iteration) +
        "); continue it with `dsf train --resume " + run_dir + "`");
  }
  return run;
}

StatusOr<TransferResult> Transfer(SavedRun& run,
                                  const TransferOptions& options) {
  // the task, the risk operator and the episodes, checked
  const int d = run.env->Spec().feature_dim;
  DSF_RETURN_IF_ERROR(ValidateWeights(options.w, d).WithContext("--w"));
  std::unique_ptr<RiskOperator> own_risk;
  const RiskOperator* risk = run.risk.get();
  if (!options.risk.empty()) {
    auto made = MakeRiskOperator(options.risk);
    if (!made.ok()) return made.status().WithContext("--risk");
    own_risk = std::move(made).value();
    risk = own_risk.get();
  }
  if (risk->Name() != "neutral" && run.library.at(0).NumQuantiles() == 0) {
    return Status::InvalidArgument(
        "--risk " + risk->Name() + ": the library of '" + run.run_dir +
        "' holds SF policies (learner \"" + run.config.learner.kind +
        "\"), which have no distribution to take a risk of; use --risk "
        "neutral or a distributional run (rdsfols, dgpi_wcpi)");
  }
  if (options.episodes < 0) {
    return Status::InvalidArgument("--episodes " +
                                   std::to_string(options.episodes) +
                                   ": must be >= 1 (0 = the run's)");
  }
  const int episodes =
      options.episodes > 0 ? options.episodes : run.config.eval.episodes;

  // (D)GPI of the library on w (Eq. 2, Definition 2)
  TransferResult result;
  result.w = options.w;
  result.risk = risk->Name();
  result.seed = options.seed.value_or(run.config.seed);
  Rng rng(static_cast<uint64_t>(result.seed));
  const std::vector<const Policy*> members = run.library.Members();
  result.eval =
      EvaluateTask(*run.env, members, options.w, *risk, episodes, rng);

  // the exact answer, where the environment has a model to solve
  if (const TabularModel* model = run.env->Model()) {
    const OptimalSolution best =
        SolveOptimal(*model, options.w, run.config.gamma);
    const std::vector<double> psi0 = InitialPsi(
        *model, TabularPolicy::Deterministic(best.policy, model->num_actions),
        best.psi);
    result.optimal_return = Dot(options.w, psi0);
  }
  return result;
}

StatusOr<SavedRunEvaluation> EvaluateSavedRun(SavedRun& run, int episodes) {
  if (episodes < 0) {
    return Status::InvalidArgument("--episodes " + std::to_string(episodes) +
                                   ": must be >= 1 (0 = the run's)");
  }
  const RunConfig& rc = run.config;
  SavedRunEvaluation out;
  out.iteration = run.iteration;
  out.episodes = episodes > 0 ? episodes : rc.eval.episodes;
  out.tasks = TestTasks(run.env->Spec().feature_dim, rc.eval.test_tasks,
                        static_cast<uint64_t>(rc.eval.test_seed));

  // each test task from its own stream, as the run evaluates it
  const std::vector<const Policy*> members = run.library.Members();
  std::vector<double> biases;
  for (size_t j = 0; j < out.tasks.size(); ++j) {
    const std::vector<double>& w = out.tasks[j];
    Rng rng = StreamRng(static_cast<uint64_t>(rc.seed), Stream::kEvaluation, j);
    TaskEvaluation e =
        EvaluateTask(*run.env, members, w, *run.risk, out.episodes, rng);
    out.expected_return += e.scalar_return;
    out.undiscounted_return += Dot(w, e.undiscounted_return);
    out.predicted += e.predicted;
    biases.push_back(e.bias);
    out.evals.push_back(std::move(e));
  }
  const double n = static_cast<double>(out.tasks.size());
  out.expected_return /= n;
  out.undiscounted_return /= n;
  out.predicted /= n;
  out.bias = Summarize(std::move(biases));
  return out;
}

std::string EvaluationCsv(const SavedRunEvaluation& e) {
  const int d = e.tasks.empty() ? 0 : static_cast<int>(e.tasks[0].size());
  std::string text = EvalCsvHeader("iteration,task", d) + "\n";
  for (size_t j = 0; j < e.tasks.size(); ++j) {
    const TaskEvaluation& t = e.evals[j];
    std::string row = std::to_string(e.iteration) + "," + std::to_string(j);
    for (double x : e.tasks[j]) row += "," + FormatCsvNumber(x);
    for (double x : {t.scalar_return, Dot(e.tasks[j], t.undiscounted_return),
                     t.predicted, t.bias}) {
      row += "," + FormatCsvNumber(x);
    }
    text += row + "," + std::to_string(t.episodes) + "\n";
  }
  return text;
}

}  // namespace dsf
