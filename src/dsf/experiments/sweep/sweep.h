// Sweeps (docs/design.md §9): a grid over config keys expanded into independent
// runs with deterministic run-directory names, run one after another, N at
// a time, or shared among MPI ranks, and summarised in one table.
//
// A sweep file (TOML):
//
//   base = "../dst_sfols.toml"   # optional; relative to the sweep file
//   name = "dst_tabular"         # optional; default: the file name's stem
//   out_dir = "runs"             # optional; the sweep dir is out_dir/name
//   jobs = 2                     # optional; runs at a time (`--jobs` wins)
//   [train]                      # any other key: inline base keys, applied
//   steps = 300                  #   after base (as `--set` would)
//   [grid]                       # config key (dotted, as `--set` takes it)
//   algorithm = ["sfols", "wcpi"]            # -> list of values
//   seed = [0, 1]
//   "learner.tabular_sf.lr" = [0.5, 1.0]     # quoted or as a nested table
//
// Expansion: the Cartesian product of the grid lists, the first grid key
// (in file order) varying slowest and the last fastest. Each point is base
// + inline keys + its grid values, validated and resolved (ResolveRunConfig)
// before anything runs. Its run name is RunName of the resolved config;
// points whose names would collide get "__<key>_<value>" appended for each
// grid key whose value differs among them, in grid order.
//
// The sweep directory:
//   <dir>/configs/<run>.toml   resolved config of each run (name, out_dir set)
//   <dir>/<run>/               each run's directory, as `dsf train` writes it,
//                              plus console.log (the child's stdout + stderr)
//   <dir>/summary.csv          one row per finished run × iteration
//   <dir>/comparison.json      where the grid has a seed key: the metrics
//                              over seeds and the paired differences
//                              between algorithms (seed_comparison.h)
//
// Running (RunSweep): every run whose summary.json is missing is started as
// a child process `<binary> train <dir>/configs/<run>.toml --overwrite`, or
// `<binary> train --resume <dir>/<run>` when an outer-loop run left a
// checkpoint, at most `jobs` at a time, each in its own process (no shared
// libtorch thread pools). A child killed or exiting non-zero is reported
// (name, exit code or signal, the last lines of its console.log) and the
// others still run. Killing the sweep kills its children (PR_SET_PDEATHSIG);
// running it again starts only what had not finished.
//
// MPI (built with DSF_HAVE_MPI, launched by mpirun or srun): rank r of R
// takes runs i with i % R == r, skips those finished, waits at a barrier,
// and rank 0 writes summary.csv. The sweep directory must be on a file
// system every rank sees. Without MPI the one process takes every run.
//
// Test hooks (environment variables, read by RunSweep):
//   DSF_TEST_SWEEP_KILL_RUN=<run>   that run's child gets
//                                   DSF_TEST_KILL_IN_ITERATION=1 (it dies in
//                                   iteration 1, leaving a checkpoint)
//   DSF_TEST_SWEEP_STOP_AFTER=<n>   the sweep process sends itself SIGKILL
//                                   once n of its runs have finished
#ifndef DSF_EXPERIMENTS_SWEEP_SWEEP_H_
#define DSF_EXPERIMENTS_SWEEP_SWEEP_H_

#include <iosfwd>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/run.h"

namespace dsf {

// One grid key and its values, as override text ("sfols", "0.5",
// "[0.5, 0.5]").
struct SweepGridKey {
  std::string key;
  std::vector<std::string> values;
};

struct SweepRun {
  int index = 0;                    // position in the expansion order
  std::string name;                 // run directory name, unique in the sweep
  std::vector<std::string> values;  // this point's value of each grid key
  RunConfig config;                 // resolved; name and out_dir = the sweep
                                    // dir set, so RunName(config) == name
};

struct SweepPlan {
  std::string source;  // the sweep file
  std::string name;    // the sweep's name
  std::string dir;     // out_dir/name: configs/, run directories, summary.csv
  int jobs = 1;        // the file's jobs: runs at a time without --jobs
  std::vector<SweepGridKey> grid;
  std::vector<SweepRun> runs;  // in expansion order
};

// Reads and expands a sweep file; `out_dir`, when not empty, replaces the
// file's out_dir (--out). Errors: the file or its base cannot be read, a
// TOML syntax error, a grid that is missing or empty, a grid key that is not
// a config key or is name / out_dir, an empty or non-list value list, a
// repeated value, any value or combination a run would reject (the message
// names the grid key and value, or the grid point), run names that stay
// equal after the suffixes.
StatusOr<SweepPlan> LoadSweep(const std::string& path,
                              const std::string& out_dir = "");

// The config of one run for `dsf train` / `dsf config` and the Python
// package's dsf.train: the file with `sets` and, when not empty, out_dir
// applied (LoadRunConfig). A sweep file given instead (the main job's file
// is one) is refused as such, with the command that runs it.
StatusOr<RunConfig> LoadConfigOfOneRun(const std::string& path,
                                       std::span<const std::string> sets,
                                       const std::string& out_dir);

// The same for sweep text; `path` names it in messages and base is relative
// to its folder.
StatusOr<SweepPlan> ParseSweep(std::string_view text, const std::string& path,
                               const std::string& out_dir = "");

// Where a run stands in its directory.
enum class SweepRunState {
  kFresh,      // nothing usable: start from the beginning
  kResumable,  // an outer-loop run with a checkpoint but no summary
  kFinished,   // summary.json exists and parses
};

// The state of run's directory. Errors: the directory holds a run made
// with a different config (the message names the first differing key), so
// the sweep file changed since; remove the directory or rename the sweep.
StatusOr<SweepRunState> InspectSweepRun(const SweepRun& run);

struct SweepOptions {
  int jobs = 1;  // child processes at a time (per MPI rank)
  ProgressStyle progress = ProgressStyle::kAuto;  // kNone: only failures
                                                  // and the final line
  std::string binary = "/proc/self/exe";          // the `dsf` binary to run
  std::ostream* console = nullptr;                // nullptr = stdout
};

struct SweepOutcome {
  int rank = 0, ranks = 1;          // this process among the MPI ranks
  int total = 0;                    // runs of this rank
  int skipped = 0;                  // already finished before this call
  int finished = 0;                 // finished by this call
  std::vector<std::string> failed;  // this rank's failed runs
  int failed_all_ranks = 0;         // failures summed over every rank
  std::string summary_csv;          // path; written by rank 0 only
  std::string comparison_json;      // path, where the grid has a seed key
                                    // (seed_comparison.h); rank 0 only
};

// Runs what the plan still needs (the header's "Running"); the sweep dir
// and configs/ are written first. Errors, before any run starts and on
// every MPI rank alike: a run directory from another config
// (InspectSweepRun), a file that cannot be written; after the runs, on
// rank 0: summary.csv cannot be read or written. Failed runs, a child that
// cannot start included, are not errors: see SweepOutcome::failed.
StatusOr<SweepOutcome> RunSweep(const SweepPlan& plan,
                                const SweepOptions& options = {});

// summary.csv of the plan's finished runs, in plan order, one row per
// iteration: run, one column per grid key, iteration, expected_return,
// smp_value, bias_mean, bias_median, bias_p10, bias_p90, bias_max, eum,
// hypervolume, sparsity, igd, max_utility_loss (empty where the iteration
// has none), steps (training steps so far), wall_seconds — copied from each
// metrics.csv. A single-task run has one row (iteration 0, its final
// evaluation): return as expected_return, no smp_value and no MORL
// metrics, its one bias in every bias column. Errors: an unreadable or
// malformed metrics.csv.
StatusOr<std::string> SweepSummaryCsv(const SweepPlan& plan);

// One line of summary.csv split into its fields, undoing the quoting of
// fields that hold a comma, a quote or a line break.
std::vector<std::string> SplitCsvLine(const std::string& line);

// The results table `dsf sweep` prints from the summary.csv that
// SweepSummaryCsv wrote (TextTable): the grid keys' values, then
// iteration, expected return, SMP value and mean bias (as ShortNumber) of
// every run × iteration; "" for an empty file. Errors: those of ReadFile;
// Internal when the file lacks one of those columns.
StatusOr<std::string> SweepResultsTable(const std::string& summary_csv,
                                        const std::vector<SweepGridKey>& grid);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_SWEEP_SWEEP_H_
