#include "dsf/cli/commands.h"

#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/cli/exit_status.h"
#include "dsf/core/status.h"
#include "dsf/core/text_table.h"
#include "dsf/core/weights.h"
#include "dsf/envs/registry.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outer_run.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/plot_launcher.h"
#include "dsf/experiments/run.h"
#include "dsf/experiments/sweep/seed_comparison.h"
#include "dsf/experiments/sweep/sweep.h"
#include "dsf/experiments/transfer.h"
#include "dsf/experiments/transfer_report.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::cli {

int ListEnvs() {
  std::vector<std::vector<std::string>> rows = {
      {"name", "obs", "actions", "features", "states", "gamma", "max steps",
       "parameters (defaults)"}};
  std::string help;
  for (const EnvInfo& info : ListEnvironments()) {
    auto env = MakeEnvironment(info.name);
    if (!env.ok()) return Fail(env.status().WithContext(info.name));
    const EnvSpec& s = (*env)->Spec();
    rows.push_back({info.name, std::to_string(s.obs_dim),
                    std::to_string(s.num_actions),
                    std::to_string(s.feature_dim),
                    s.num_states > 0 ? std::to_string(s.num_states) : "-",
                    ShortNumber(s.gamma), std::to_string(s.max_steps),
                    info.parameters.empty() ? "-" : info.parameters});
    help += "  " + info.name + ": " + info.help + "\n";
  }
  std::cout << TextTable(rows) << "\n"
            << help
            << "\nUse in a config as env = \"name\" or "
               "env = \"name(key=value,...)\".\n";
  return kExitOk;
}

int ListRisks() {
  std::cout
      << RiskOperatorHelp()
      << "\nUse in a config as risk = \"name\" or risk = \"name(beta)\".\n";
  return kExitOk;
}

int ListLearnerKinds() {
  std::vector<std::vector<std::string>> rows = {
      {"kind", "distributional", "meaning"}};
  for (const LearnerInfo& info : ListLearners()) {
    rows.push_back({info.kind, info.distributional ? "yes" : "no", info.help});
  }
  std::cout << TextTable(rows)
            << "\nUse in a config as [learner] kind = \"...\"; each kind's "
               "settings are in [learner.<kind>] (see `dsf config`).\n";
  return kExitOk;
}

std::string ConfigKeysHelp() {
  RunConfig defaults;
  return "Config keys (in the file, or --set section.key=value):\n" +
         DescribeFields(FieldsOf(defaults));
}


int ShowConfig(const std::string& path, const std::vector<std::string>& sets,
               const std::string& out_dir) {
  if (path.empty()) {
    if (!sets.empty() || !out_dir.empty()) {
      return Fail(Status::InvalidArgument(
          "--set and --out need a CONFIG file to apply to"));
    }
    std::cout << ConfigKeysHelp();
    return kExitOk;
  }
  auto config = LoadConfigOfOneRun(path, sets, out_dir);
  if (!config.ok()) return Fail(config.status());
  auto resolved = ResolveRunConfig(*config);
  if (!resolved.ok()) return Fail(resolved.status().WithContext(path));
  std::cout << WriteToml(
      FieldsOf(*resolved),
      "Resolved config of " + path + " (run " + RunName(*resolved) + ")");
  return kExitOk;
}

int Train(const std::string& path, const std::vector<std::string>& sets,
          const std::string& out_dir, bool overwrite, ProgressStyle progress,
          const std::string& resume) {
  RunOptions options;
  options.overwrite = overwrite;
  options.progress = progress;

  // --resume: the run directory's own config and checkpoint, nothing else.
  if (!resume.empty()) {
    if (!path.empty() || !sets.empty() || !out_dir.empty() || overwrite) {
      return Fail(Status::InvalidArgument(
          "--resume RUN_DIR takes no CONFIG, --set, --out or --overwrite: "
          "the run continues with the config.toml in RUN_DIR"));
    }
    auto result = ResumeRun(resume, options);
    if (!result.ok()) return Fail(result.status().WithContext(resume));
    return kExitOk;
  }
  if (path.empty()) {
    return Fail(Status::InvalidArgument(
        "train needs a CONFIG file (see configs/), or --resume RUN_DIR"));
  }
  auto config = LoadConfigOfOneRun(path, sets, out_dir);
  if (!config.ok()) return Fail(config.status());
  auto result = RunOne(*config, options);
  if (!result.ok()) return Fail(result.status().WithContext(path));
  return kExitOk;
}

int Rollout(const RolloutOptions& options, const std::string& out_path) {
  const Status status = out_path.empty() ? WriteRollout(options, std::cout)
                                         : WriteRolloutFile(options, out_path);
  if (!status.ok()) return Fail(status.WithContext("rollout " + options.env));
  return kExitOk;
}

int Plot(const std::vector<std::string>& dirs, const std::string& out,
         const std::string& kind, const std::string& title) {
  const Status writable = CheckWritablePath(out);
  if (!writable.ok()) return Fail(writable.WithContext("--out"));
  auto exit_code = RunPlotScript(dirs, out, kind, title);
  if (!exit_code.ok()) return Fail(exit_code.status());
  return *exit_code;
}

int Sweep(const SweepCommand& command) {
  auto plan = LoadSweep(command.path, command.out_dir);
  if (!plan.ok()) return Fail(plan.status());
  if (command.list) {
    for (const SweepRun& run : plan->runs) {
      std::cout << run.name << "\n";
    }
    std::cout << plan->runs.size() << " runs in " << plan->dir << "\n";
    return kExitOk;
  }
  SweepOptions options;
  options.jobs = command.jobs > 0 ? command.jobs : plan->jobs;
  options.progress = command.progress;
  auto outcome = RunSweep(*plan, options);
  if (!outcome.ok()) return Fail(outcome.status().WithContext(command.path));
  if (outcome->failed_all_ranks > 0) {
    std::cerr << "error: " << outcome->failed_all_ranks
              << " run(s) of the sweep failed (reported above); run the "
                 "same command again to retry only the unfinished runs\n";
    return kExitInternal;
  }
  if (outcome->summary_csv.empty()) return kExitOk;  // not rank 0
  auto table = SweepResultsTable(outcome->summary_csv, plan->grid);
  if (!table.ok()) return Fail(table.status());
  if (!table->empty()) std::cout << "\n" << *table;
  if (!outcome->comparison_json.empty()) {
    auto comparison = CompareSeeds(outcome->summary_csv, plan->grid);
    if (!comparison.ok()) return Fail(comparison.status());
    std::cout << "\n" << SeedComparisonText(*comparison);
  }
  std::cout << "\n  summary    " << outcome->summary_csv << "\n";
  if (!outcome->comparison_json.empty()) {
    std::cout << "  seeds      " << outcome->comparison_json << "\n";
  }
  if (!command.plot.empty()) {
    const int drawn = Plot({plan->dir}, command.plot, command.plot_kind, "");
    if (drawn != kExitOk) return drawn;
    std::cout << "  figure     " << command.plot << "\n";
  }
  return kExitOk;
}

int Transfer(const std::string& run_dir, const std::string& w_text,
             const std::string& risk, int episodes,
             const std::optional<int64_t>& seed) {
  auto w = ParseWeights(w_text);
  if (!w.ok()) return Fail(w.status().WithContext("--w"));
  auto run = LoadSavedRun(run_dir);
  if (!run.ok()) return Fail(run.status());
  TransferOptions options;
  options.w = *w;
  options.risk = risk;
  options.episodes = episodes;
  options.seed = seed;
  auto t = dsf::Transfer(*run, options);
  if (!t.ok()) return Fail(t.status().WithContext(run_dir));
  std::cout << TransferReport(*run, *t);
  return kExitOk;
}

int Eval(const std::string& run_dir, int episodes,
         const std::string& out_path) {
  // a bad --out is refused before the evaluation, not after it
  if (!out_path.empty()) {
    const Status writable = CheckWritablePath(out_path);
    if (!writable.ok()) return Fail(writable.WithContext("--out"));
  }
  auto run = LoadSavedRun(run_dir);
  if (!run.ok()) return Fail(run.status());
  auto e = EvaluateSavedRun(*run, episodes);
  if (!e.ok()) return Fail(e.status().WithContext(run_dir));
  std::cout << EvalReport(*run, *e);
  if (!out_path.empty()) {
    const Status written = WriteFileAtomic(out_path, EvaluationCsv(*e));
    if (!written.ok()) return Fail(written);
    std::cout << ReportRow("rows", out_path + " (eval.csv's columns)");
  }
  return kExitOk;
}

}  // namespace dsf::cli
