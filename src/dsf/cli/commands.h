// The `dsf` commands, one function each, called by the option parser in
// main.cc with the values of their options; each returns the exit code
// (exit_status.h). The work and the text printed are the experiment
// layer's; a command checks what only the command line can get wrong
// (options that contradict each other) and prints.
#ifndef DSF_CLI_COMMANDS_H_
#define DSF_CLI_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "dsf/experiments/rollout.h"
#include "dsf/experiments/run_options.h"

namespace dsf::cli {

// `dsf envs`, `dsf risks`, `dsf learners`: the registries as tables.
int ListEnvs();
int ListRisks();
int ListLearnerKinds();

// Every config key with its type, default and meaning (`dsf config`, and
// the footer of `dsf train --help`).
std::string ConfigKeysHelp();

// `dsf config [CONFIG]`: the keys, or the resolved config as TOML.
int ShowConfig(const std::string& path, const std::vector<std::string>& sets,
               const std::string& out_dir);

// `dsf train CONFIG` or `dsf train --resume RUN_DIR` (resume non-empty).
int Train(const std::string& path, const std::vector<std::string>& sets,
          const std::string& out_dir, bool overwrite, ProgressStyle progress,
          const std::string& resume);

// `dsf rollout ENV`: CSV to out_path, or stdout when it is empty.
int Rollout(const RolloutOptions& options, const std::string& out_path);

// `dsf plot`: runs tools/dsf_plot.py, whose exit status it returns (its
// errors are on stderr, starting with "error: ").
int Plot(const std::vector<std::string>& dirs, const std::string& out,
         const std::string& kind, const std::string& title);

// `dsf sweep`: the plan (validated whole before anything runs), then the
// runs not yet finished; exit 1 when any run failed on any rank. Rank 0
// then prints the results table and, with a plot file, draws the figure.
struct SweepCommand {
  std::string path;
  std::string out_dir;
  int jobs = 0;  // runs at a time; 0: the sweep file's jobs (default 1)
  ProgressStyle progress = ProgressStyle::kAuto;
  bool list = false;       // print the run names and exit
  std::string plot;        // figure to draw after the sweep ("" = none)
  std::string plot_kind = "return";
};
int Sweep(const SweepCommand& command);

// `dsf transfer`: the saved library acting on a new task.
int Transfer(const std::string& run_dir, const std::string& w_text,
             const std::string& risk, int episodes,
             const std::optional<int64_t>& seed);

// `dsf eval`: the run's evaluation protocol on its saved library; the rows
// also to out_path (eval.csv's columns) when it is not empty.
int Eval(const std::string& run_dir, int episodes, const std::string& out_path);

}  // namespace dsf::cli

#endif  // DSF_CLI_COMMANDS_H_
