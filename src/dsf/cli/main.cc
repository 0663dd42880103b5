// The `dsf` command line (docs/design.md §3, §9): the options of every
// command and the dispatch to its function (commands.h); the experiment
// layer does the work and writes the text printed.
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
//   dsf transfer RUN_DIR --w W [--risk SPEC] [--episodes E] [--seed S]
//                                  zero-shot (D)GPI of a saved library on w
//   dsf eval RUN_DIR [--episodes E] [--out FILE.csv]
//                                  the run's evaluation protocol, again
//   dsf plot DIR... --out FILE.png [--kind return|bias|risk|fractions|front]
//                                  figures (tools/dsf_plot.py, matplotlib)
//   dsf sweep FILE [--jobs N] [--out DIR] [--progress ...] [--list]
//                                  every run of a grid not yet finished;
//                                  under mpirun the ranks share the runs
//   dsf --version                  version, git commit, compiler, BLAS
//
// Exit codes (exit_status.h): 0 success, 2 any user error (bad arguments,
// config, name or file; the message on stderr starts with "error: "), 1 an
// internal failure or, for sweep, any of its runs failed.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <exception>
#include <iostream>
#include <limits>
#include <new>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dsf/cli/commands.h"
#include "dsf/cli/exit_status.h"
#include "dsf/cli/option_checks.h"
#include "dsf/experiments/provenance.h"
#include "dsf/experiments/rollout.h"
#include "dsf/experiments/run_options.h"
#include "dsf/risk/risk_operator.h"

namespace dsf::cli {
namespace {

// "auto" | "tty" | "plain" | "none", as the --progress options check.
ProgressStyle ParseProgress(const std::string& text) {
  if (text == "tty") return ProgressStyle::kTty;
  if (text == "plain") return ProgressStyle::kPlain;
  if (text == "none") return ProgressStyle::kNone;
  return ProgressStyle::kAuto;
}

int Main(int argc, char** argv) {
  CLI::App app{
      "dsf: distributional successor features. Train learners on tasks w, "
      "act with (D)GPI under risk operators, measure the underestimation "
      "bias of the predicted values."};
  app.require_subcommand(1);
  // version, commit and build (experiments/provenance.h)
  app.set_version_flag("--version", VersionText(),
                       "Print dsf's version, git commit, compiler and BLAS");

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
  CLI::Option* config_out =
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
  CLI::Option* train_out = train->add_option("-o,--out", out_dir,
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
      ->check(IntegerText<int64_t>())
      ->capture_default_str();
  rollout
      ->add_option("--seed", rollout_options.seed,
                   "Seed of the resets and of the random policy")
      ->check(IntegerText<int64_t>())
      ->check(CLI::Range(int64_t{0}, std::numeric_limits<int64_t>::max()))
      ->capture_default_str();
  rollout
      ->add_option("--policy", rollout_options.policy,
                   "random (uniform), zero (the action whose control vector "
                   "is all zeros) or an action index")
      ->capture_default_str();
  CLI::Option* rollout_out_option =
      rollout->add_option("-o,--out", rollout_out,
                   "CSV file to write (replaced); stdout without it")
      ->type_name("FILE.csv");

  std::string sweep_path, sweep_out, sweep_progress = "auto";
  int sweep_jobs = 0;  // 0: the sweep file's jobs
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
  sweep->add_option("-j,--jobs", sweep_jobs,
                    "Runs at a time (per MPI rank); default: the sweep "
                    "file's jobs, else 1")
      ->check(IntegerText<int>())
      ->check(CLI::Range(1, std::numeric_limits<int>::max()));
  CLI::Option* sweep_out_option = sweep->add_option("-o,--out", sweep_out,
                    "Folder that holds the sweep directory (sets out_dir)");
  sweep
      ->add_option("--progress", sweep_progress,
                   "auto, tty or plain: a line per run start and finish; "
                   "none: only failures and the final line")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}));
  std::string sweep_plot, sweep_plot_kind = "return";
  sweep->add_option("--plot", sweep_plot,
                    "After the sweep, draw its figure (as `dsf plot`) into "
                    "this PNG file")
      ->type_name("FILE.png");
  sweep->add_option("--plot-kind", sweep_plot_kind,
                    "Figure of --plot: return, bias, risk, fractions or front")
      ->check(CLI::IsMember({"return", "bias", "risk", "fractions", "front"}))
      ->capture_default_str();
  sweep->add_flag("--list", sweep_list,
                  "Print the run names of the expanded grid and exit");

  std::string transfer_dir, transfer_w, transfer_risk;
  int transfer_episodes = 0;
  int64_t transfer_seed = 0;
  CLI::App* transfer = app.add_subcommand(
      "transfer",
      "Zero-shot transfer: load the library of an outer-loop run (its last "
      "checkpoint) and act with (D)GPI on a new task w; prints the realised "
      "return, the predicted value v̂(s0), the bias and, for tabular "
      "environments, the exact optimum");
  transfer->add_option("RUN_DIR", transfer_dir, "Run directory of dsf train")
      ->required();
  transfer
      ->add_option("--w", transfer_w,
                   "The new task, e.g. 0.2,0.3,0.5: one weight per feature, "
                   "non-negative, summing to 1")
      ->required();
  transfer->add_option("--risk", transfer_risk,
                       "Risk operator, e.g. cvar(0.25) (see `dsf risks`); "
                       "default: the run's");
  transfer
      ->add_option("--episodes", transfer_episodes,
                   "Greedy episodes; 0 = the run's eval.episodes")
      ->check(IntegerText<int>())
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  CLI::Option* transfer_seed_option =
      transfer
          ->add_option("--seed", transfer_seed,
                       "Seed of the episodes' resets; default: the run's")
          ->check(IntegerText<int64_t>());

  std::string eval_dir, eval_out;
  int eval_episodes = 0;
  CLI::App* eval = app.add_subcommand(
      "eval",
      "Re-run the evaluation protocol of an outer-loop run (its test tasks, "
      "episodes and seed) on its saved library: expected return and bias "
      "statistics; with the run's episodes the rows equal the last "
      "iteration's rows of its eval.csv");
  eval->add_option("RUN_DIR", eval_dir, "Run directory of dsf train")
      ->required();
  eval->add_option("--episodes", eval_episodes,
                   "Episodes per test task; 0 = the run's eval.episodes")
      ->check(IntegerText<int>())
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  CLI::Option* eval_out_option = eval->add_option("-o,--out", eval_out,
                   "CSV file to write, with eval.csv's columns (replaced)")
      ->type_name("FILE.csv");

  std::vector<std::string> plot_dirs;
  std::string plot_out, plot_kind = "return", plot_title;
  CLI::App* plot = app.add_subcommand(
      "plot",
      "Figures from run directories or folders of them (a sweep), one "
      "subplot per environment: expected return per iteration, mean ± std "
      "over seeds, one line per algorithm (return), risk operator (risk) or "
      "fraction kind (fractions); or the bias per iteration, SF against DSF "
      "learners (bias); or each run's CCS value vectors with the true front "
      "where it is known (front). Runs tools/dsf_plot.py with matplotlib");
  plot->add_option("DIR", plot_dirs, "Run directories or folders of them")
      ->required();
  CLI::Option* plot_out_option =
      plot->add_option("-o,--out", plot_out, "Image to write, e.g. fig2.png")
      ->required()
      ->type_name("FILE.png");
  plot->add_option("--kind", plot_kind,
                   "return, bias, risk, fractions or front")
      ->check(CLI::IsMember({"return", "bias", "risk", "fractions", "front"}))
      ->capture_default_str();
  plot->add_option("--title", plot_title, "Figure title (default per kind)");

  // An unknown first word: name it and list the commands (CLI11 would say
  // only that a subcommand is required).
  if (argc >= 2 && argv[1][0] != '-') {
    const std::string word = argv[1];
    std::string names;
    bool known = false;
    for (const CLI::App* command :
         {envs, risks, learners, config, train, rollout, sweep, transfer, eval,
          plot}) {
      known = known || command->get_name() == word;
      names += (names.empty() ? "" : ", ") + command->get_name();
    }
    if (!known) {
      std::cerr << "error: unknown command '" << Capped(word)
                << "'; the commands are " << names
                << "\nRun 'dsf --help' or 'dsf <command> --help' for usage.\n";
      return kExitUser;
    }
  }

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

  for (const auto& [option, value] :
       {std::pair{config_out, &out_dir}, std::pair{train_out, &out_dir},
        std::pair{sweep_out_option, &sweep_out}}) {
    const Status given = NotEmpty(option, *value,
                                  "the folder for runs (\".\" for this one)");
    if (!given.ok()) return Fail(given);
  }
  for (const auto& [option, value] :
       {std::pair{rollout_out_option, &rollout_out},
        std::pair{eval_out_option, &eval_out},
        std::pair{plot_out_option, &plot_out}}) {
    const Status given = NotEmpty(option, *value, "a file name");
    if (!given.ok()) return Fail(given);
  }

  if (envs->parsed()) return ListEnvs();
  if (risks->parsed()) return ListRisks();
  if (learners->parsed()) return ListLearnerKinds();
  if (config->parsed()) return ShowConfig(config_path, sets, out_dir);
  if (rollout->parsed()) return Rollout(rollout_options, rollout_out);
  if (sweep->parsed()) {
    // a sweep prints a line per run start and finish in every style but none
    return Sweep({.path = sweep_path,
                  .out_dir = sweep_out,
                  .jobs = sweep_jobs,
                  .progress = sweep_progress == "none" ? ProgressStyle::kNone
                                                       : ProgressStyle::kAuto,
                  .list = sweep_list,
                  .plot = sweep_plot,
                  .plot_kind = sweep_plot_kind});
  }
  if (transfer->parsed()) {
    std::optional<int64_t> seed;
    if (transfer_seed_option->count() > 0) seed = transfer_seed;
    return Transfer(transfer_dir, transfer_w, transfer_risk,
                    transfer_episodes, seed);
  }
  if (eval->parsed()) return Eval(eval_dir, eval_episodes, eval_out);
  if (plot->parsed()) return Plot(plot_dirs, plot_out, plot_kind, plot_title);
  return Train(config_path, sets, out_dir, overwrite, ParseProgress(progress),
               resume);
}

}  // namespace
}  // namespace dsf::cli

int main(int argc, char** argv) {
  try {
    return dsf::cli::Main(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory; use a smaller environment, fewer "
                 "quantiles or a smaller budget\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: internal error: " << e.what() << "\n";
    return 1;
  }
}
