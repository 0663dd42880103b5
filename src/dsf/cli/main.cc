// The `dsf` command line (DESIGN.md §3, §9).
//
//   dsf envs                       environments: dims, γ, limits, parameters
//   dsf risks                      risk operators and their parameters
//   dsf learners                   learner kinds
//   dsf config [CONFIG] [--set k=v]...
//                                  every config key, or a resolved config
//   dsf train CONFIG [--set k=v]... [--out DIR] [--overwrite]
//   dsf train --resume RUN_DIR     continue a killed outer-loop run
//   dsf rollout ENV [--steps N] [--seed S] [--policy random|zero|ACTION]
//               [--out FILE.csv]   one CSV row per step of an environment
//   dsf sweep FILE [--jobs N] [--out DIR] [--progress ...] [--list]
//                                  every run of a grid not yet finished;
//                                  under mpirun the ranks share the runs
//
// Exit codes: 0 success, 2 any user error (bad arguments, config, name or
// file; the message on stderr starts with "error: "), 1 an internal failure
// or, for sweep, any of its runs failed.
// This is the only place a Status becomes an exit code.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "dsf/agents/learners.h"
#include "dsf/core/status.h"
#include "dsf/envs/registry.h"
#include "dsf/experiments/config_io.h"
#include "dsf/experiments/outer_run.h"
#include "dsf/experiments/rollout.h"
#include "dsf/experiments/run.h"
#include "dsf/experiments/run_config.h"
#include "dsf/experiments/sweep.h"
#include "dsf/risk/risk_operator.h"

namespace dsf {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitUser = 2;

int Fail(const Status& status) {
  std::cerr << "error: " << status.message() << "\n";
  return status.code() == StatusCode::kInternal ? kExitInternal : kExitUser;
}

// Left-aligned columns, two blanks apart; the last column is not padded.
std::string Table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  for (const auto& row : rows) {
    width.resize(std::max(width.size(), row.size()), 0);
    for (size_t c = 0; c + 1 < row.size(); ++c) {
      width[c] = std::max(width[c], row[c].size());
    }
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line = " ";
    for (size_t c = 0; c < row.size(); ++c) {
      line += " " + row[c];
      if (c + 1 < row.size())
        line += std::string(width[c] - row[c].size() + 1, ' ');
    }
    out += line + "\n";
  }
  return out;
}

std::string Number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", x);
  return buf;
}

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
                    Number(s.gamma), std::to_string(s.max_steps),
                    info.parameters.empty() ? "-" : info.parameters});
    help += "  " + info.name + ": " + info.help + "\n";
  }
  std::cout << Table(rows) << "\n"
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
  std::cout << Table(rows)
            << "\nUse in a config as [learner] kind = \"...\"; each kind's "
               "settings are in [learner.<kind>] (see `dsf config`).\n";
  return kExitOk;
}

std::string ConfigKeysHelp() {
  RunConfig defaults;
  return "Config keys (in the file, or --set section.key=value):\n" +
         DescribeFields(FieldsOf(defaults));
}

// The config file with overrides and --out applied, validated.
StatusOr<RunConfig> Load(const std::string& path,
                         const std::vector<std::string>& sets,
                         const std::string& out_dir) {
  std::vector<std::string> all = sets;
  if (!out_dir.empty()) all.push_back("out_dir=" + out_dir);
  return LoadRunConfig(path, all);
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
  auto config = Load(path, sets, out_dir);
  if (!config.ok()) return Fail(config.status());
  auto resolved = ResolveRunConfig(*config);
  if (!resolved.ok()) return Fail(resolved.status().WithContext(path));
  std::cout << WriteToml(
      FieldsOf(*resolved),
      "Resolved config of " + path + " (run " + RunName(*resolved) + ")");
  return kExitOk;
}

int Train(const std::string& path, const std::vector<std::string>& sets,
          const std::string& out_dir, bool overwrite,
          const std::string& progress, const std::string& resume) {
  RunOptions options;
  options.overwrite = overwrite;
  if (progress == "tty") options.progress = ProgressStyle::kTty;
  if (progress == "plain") options.progress = ProgressStyle::kPlain;
  if (progress == "none") options.progress = ProgressStyle::kNone;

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
  auto config = Load(path, sets, out_dir);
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

// `dsf sweep`: the plan (validated whole before anything runs), then the
// runs not yet finished; exit 1 when any run failed on any rank.
int Sweep(const std::string& path, const std::string& out_dir, int jobs,
          const std::string& progress, bool list) {
  auto plan = LoadSweep(path, out_dir);
  if (!plan.ok()) return Fail(plan.status());
  if (list) {
    for (const SweepRun& run : plan->runs) {
      std::cout << run.name << "\n";
    }
    std::cout << plan->runs.size() << " runs in " << plan->dir << "\n";
    return kExitOk;
  }
  SweepOptions options;
  options.jobs = jobs;
  if (progress == "none") options.progress = ProgressStyle::kNone;
  auto outcome = RunSweep(*plan, options);
  if (!outcome.ok()) return Fail(outcome.status().WithContext(path));
  if (outcome->failed_all_ranks > 0) {
    std::cerr << "error: " << outcome->failed_all_ranks
              << " run(s) of the sweep failed (reported above); run the "
                 "same command again to retry only the unfinished runs\n";
    return kExitInternal;
  }
  return kExitOk;
}

int Main(int argc, char** argv) {
  CLI::App app{
      "dsf: distributional successor features. Train learners on tasks w, "
      "act with (D)GPI under risk operators, measure the underestimation "
      "bias of the predicted values."};
  app.require_subcommand(1);

  CLI::App* envs = app.add_subcommand("envs", "List the environments");
  CLI::App* risks = app.add_subcommand("risks", "List the risk operators");
  CLI::App* learners = app.add_subcommand("learners", "List the learner kinds");

  std::string config_path;
  std::vector<std::string> sets;
  std::string out_dir;
  bool overwrite = false;
  std::string progress = "auto";
  std::string resume;

  CLI::App* config = app.add_subcommand(
      "config",
      "Without CONFIG: every config key with its type, default and meaning. "
      "With CONFIG: the resolved config (overrides applied, everything "
      "validated, environment made) as TOML, without running");
  config->add_option("CONFIG", config_path, "TOML config file");
  config->add_option("-s,--set", sets, "Override one key: section.key=value")
      ->allow_extra_args(false);
  config->add_option("-o,--out", out_dir, "Folder for the run directory");

  CLI::App* train = app.add_subcommand(
      "train",
      "Run a config: algorithm = single trains one learner on one task w; "
      "sfols, rdsfols, wcpi and dgpi_wcpi run an outer loop over tasks, "
      "evaluate the library on the test tasks after every iteration and "
      "checkpoint it (ccs.json, eval.csv, metrics.csv, checkpoint/)");
  train->add_option("CONFIG", config_path, "TOML config file (see configs/)");
  train->add_option(
      "--resume", resume,
      "Continue the outer-loop run in RUN_DIR from its last completed "
      "iteration (its config.toml and checkpoint/). ccs.json, eval.csv and "
      "the metrics end as in an uninterrupted run with the same seed; only "
      "timings (train/steps_per_second, train/seconds, time/wall_seconds) "
      "differ")
      ->type_name("RUN_DIR");
  train
      ->add_option("-s,--set", sets,
                   "Override one key, e.g. --set train.steps=2000 "
                   "(repeatable)")
      ->allow_extra_args(false);
  train->add_option("-o,--out", out_dir,
                    "Folder that holds the run directory (sets out_dir)");
  train->add_flag("--overwrite", overwrite,
                  "Replace an earlier run in the same run directory");
  train
      ->add_option("--progress", progress,
                   "Progress lines: auto (rewritten line on a terminal, "
                   "plain lines otherwise), tty, plain or none")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}));
  train->footer("\n" + ConfigKeysHelp() + "\nRisk operators (risk = ...):\n" +
                RiskOperatorHelp());

  RolloutOptions rollout_options;
  std::string rollout_out;
  CLI::App* rollout = app.add_subcommand(
      "rollout",
      "Run an environment without a learner and write one CSV row per step: "
      "episode, t, action, its control vector (ctrl_*, for environments "
      "whose actions are control vectors), observation (obs_*), phi_*, "
      "terminated, truncated. Each episode starts with a reset row (t = 0, "
      "action and phi empty); episodes reset when they end");
  rollout
      ->add_option("ENV", rollout_options.env,
                   "Environment spec, e.g. deep_sea_treasure or "
                   "\"hopper(levels=5)\" (see `dsf envs`)")
      ->required();
  rollout
      ->add_option("--steps", rollout_options.steps,
                   "Environment steps in total, over all episodes")
      ->capture_default_str();
  rollout
      ->add_option("--seed", rollout_options.seed,
                   "Seed of the resets and of the random policy")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  rollout
      ->add_option("--policy", rollout_options.policy,
                   "random (uniform), zero (the action whose control vector "
                   "is all zeros) or an action index")
      ->capture_default_str();
  rollout
      ->add_option("-o,--out", rollout_out,
                   "CSV file to write (replaced); stdout without it")
      ->type_name("FILE.csv");

  std::string sweep_path, sweep_out, sweep_progress = "auto";
  int sweep_jobs = 1;
  bool sweep_list = false;
  CLI::App* sweep = app.add_subcommand(
      "sweep",
      "Run a sweep file: a [grid] of config keys and value lists over a base "
      "config, expanded into one run per combination (configs/sweeps/). "
      "Runs already finished are skipped, a killed outer-loop run resumes "
      "from its checkpoint; each run is a child `dsf train` process whose "
      "output goes to <run dir>/console.log. Under `mpirun -np R` rank r "
      "takes runs r, r+R, ...; the sweep directory gets summary.csv");
  sweep->add_option("FILE", sweep_path, "Sweep file (TOML)")->required();
  sweep->add_option("-j,--jobs", sweep_jobs, "Runs at a time (per MPI rank)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sweep->add_option("-o,--out", sweep_out,
                    "Folder that holds the sweep directory (sets out_dir)");
  sweep
      ->add_option("--progress", sweep_progress,
                   "auto, tty or plain: a line per run start and finish; "
                   "none: only failures and the final line")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}));
  sweep->add_flag("--list", sweep_list,
                  "Print the run names of the expanded grid and exit");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      return app.exit(e);
    }
    std::cerr << "error: " << e.what() << "\nRun 'dsf --help' or 'dsf "
              << "<command> --help' for usage.\n";
    return kExitUser;
  }

  if (envs->parsed()) return ListEnvs();
  if (risks->parsed()) return ListRisks();
  if (learners->parsed()) return ListLearnerKinds();
  if (config->parsed()) return ShowConfig(config_path, sets, out_dir);
  if (rollout->parsed()) return Rollout(rollout_options, rollout_out);
  if (sweep->parsed()) {
    return Sweep(sweep_path, sweep_out, sweep_jobs, sweep_progress, sweep_list);
  }
  return Train(config_path, sets, out_dir, overwrite, progress, resume);
}

}  // namespace
}  // namespace dsf

int main(int argc, char** argv) {
  try {
    return dsf::Main(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory; use a smaller environment, fewer "
                 "quantiles or a smaller budget\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: internal error: " << e.what() << "\n";
    return 1;
  }
}
