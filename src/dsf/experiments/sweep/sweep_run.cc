// Running a sweep (sweep.h): run states, child processes, the MPI share of
// each rank, and summary.csv. The only file of the project that includes
// MPI (docs/design.md §3); the single-run path never sees it.
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <utility>

#include "dsf/core/check.h"
#include "dsf/core/text_table.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/console.h"
#include "dsf/experiments/outputs.h"
#include "dsf/experiments/run_lock.h"
#include "dsf/experiments/sweep/seed_comparison.h"
#include "dsf/experiments/sweep/sweep.h"

#ifdef DSF_HAVE_MPI
// the C API only: OpenMPI's and MPICH's C++ bindings need libmpi_cxx
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

extern char** environ;

namespace dsf {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Lines of a failed run's console.log shown in its report.
constexpr int kTailLines = 12;
// How often running children are polled.
constexpr auto kPollInterval = std::chrono::milliseconds(20);

std::string RunDir(const SweepRun& run) {
  return (fs::path(run.config.out_dir) / run.name).string();
}

std::string ConfigPath(const SweepPlan& plan, const SweepRun& run) {
  return plan.dir + "/configs/" + run.name + ".toml";
}

int EnvInt(const char* name, int fallback) {
  const char* text = std::getenv(name);
  return text == nullptr || *text == '\0' ? fallback : std::atoi(text);
}

// The world size an MPI launcher (mpirun, srun) announces, or 0.
int LauncherWorldSize() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE",
                           "MV2_COMM_WORLD_SIZE"}) {
    if (const int n = EnvInt(name, 0); n > 0) return n;
  }
  return std::getenv("PMIX_RANK") != nullptr ? 1 : 0;
}

// MPI for the lifetime of one RunSweep, when the process was launched by
// an MPI launcher; otherwise rank 0 of 1 without touching MPI.
class MpiSession {
 public:
  MpiSession() {
#ifdef DSF_HAVE_MPI
    if (LauncherWorldSize() == 0) return;
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      MPI_Init(nullptr, nullptr);
      owned_ = true;
    }
    active_ = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
#endif
  }
  ~MpiSession() {
#ifdef DSF_HAVE_MPI
    if (owned_) MPI_Finalize();
#endif
  }
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }

  // The sum of x over every rank, after every rank got here.
  int SumAtBarrier(int x) {
#ifdef DSF_HAVE_MPI
    if (active_) {
      int sum = 0;
      MPI_Allreduce(&x, &sum, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
      return sum;
    }
#endif
    return x;
  }

 private:
  bool active_ = false, owned_ = false;
  int rank_ = 0, size_ = 1;
};

// A run directory's config.toml against the sweep's config of that run.
Status CheckSameConfig(const SweepRun& run, const std::string& dir) {
  DSF_ASSIGN_OR_RETURN(RunConfig existing,
                       LoadRunConfig(dir + "/config.toml", {}));
  RunConfig wanted = run.config;
  existing.out_dir = wanted.out_dir;  // the sweep folder may have moved
  // `dsf train` of the same config without the name the sweep sets
  if (RunName(existing) == wanted.name) existing.name = wanted.name;
  const std::vector<std::string> changed = ChangedKeys(
      WriteToml(FieldsOf(existing)), WriteToml(FieldsOf(wanted)));
  if (changed.empty()) return Status::Ok();
  std::string keys;
  for (const std::string& k : changed) keys += (keys.empty() ? "" : ", ") + k;
  return Status::FailedPrecondition(
      "run directory '" + dir + "' holds a run of a different config (run "
      "directory -> sweep: " + keys +
      "): the sweep file changed since it ran; remove that directory to "
      "run it again, or give the sweep another name");
}

// Why a child ended, in words.
std::string ExitText(int status) {
  if (WIFEXITED(status)) {
    return "exit code " + std::to_string(WEXITSTATUS(status));
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return "killed by signal " + std::to_string(sig) + " (" + strsignal(sig) +
           ")";
  }
  return "ended with status " + std::to_string(status);
}

// The last n lines of a file, each indented.
std::string Tail(const std::string& path, int n) {
  auto text = ReadFile(path);
  if (!text.ok()) return "    (no " + path + ")\n";
  std::vector<std::string> lines;
  std::istringstream in(*text);
  for (std::string line; std::getline(in, line);) {
    // progress lines rewritten with '\r' show their last state
    const size_t cr = line.find_last_of('\r');
    lines.push_back(cr == std::string::npos ? line : line.substr(cr + 1));
  }
  std::string out;
  for (size_t i = lines.size() > static_cast<size_t>(n) ? lines.size() - n : 0;
       i < lines.size(); ++i) {
    out += "    " + lines[i] + "\n";
  }
  return out;
}

// Starts argv[0] with argv, the environment plus `extra` ("NAME=value"),
// stdout and stderr appended to log_path; the child dies with its parent.
StatusOr<pid_t> Spawn(const std::vector<std::string>& argv,
                      const std::vector<std::string>& extra,
                      const std::string& log_path) {
  const int fd =
      ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::IoError("cannot open '" + log_path +
                           "': " + std::strerror(errno));
  }
  std::string header = "[sweep] launch:";
  for (const std::string& a : argv) header += " " + a;
  for (const std::string& e : extra) header += " (" + e + ")";
  header += "\n";
  if (::write(fd, header.data(), header.size()) < 0) {
    ::close(fd);
    return Status::IoError("cannot write '" + log_path + "'");
  }

  // Everything the child needs, built before fork.
  std::vector<std::string> env_text;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('='));
    bool replaced = false;
    for (const std::string& x : extra) {
      replaced |= x.substr(0, x.find('=')) == name;
    }
    if (!replaced) env_text.push_back(entry);
  }
  env_text.insert(env_text.end(), extra.begin(), extra.end());
  std::vector<char*> args, envp;
  for (const std::string& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  for (const std::string& e : env_text) {
    envp.push_back(const_cast<char*>(e.c_str()));
  }
  args.push_back(nullptr);
  envp.push_back(nullptr);
  static constexpr char kExecFailed[] = "[sweep] exec failed\n";

  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    return Status::Internal(std::string("fork failed: ") +
                            std::strerror(errno));
  }
  if (pid == 0) {
    // only async-signal-safe calls between fork and exec
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::execve(args[0], args.data(), envp.data());
    [[maybe_unused]] const ssize_t n =
        ::write(STDERR_FILENO, kExecFailed, sizeof(kExecFailed) - 1);
    ::_exit(127);
  }
  ::close(fd);
  return pid;
}

struct Running {
  pid_t pid;
  const SweepRun* run;
  Clock::time_point start;
};

// The sweep's console lines, with the rank in front under MPI.
class SweepConsole {
 public:
  SweepConsole(std::ostream& out, bool quiet, int rank, int ranks)
      : out_(out),
        quiet_(quiet),
        prefix_(ranks > 1 ? "[sweep rank " + std::to_string(rank) + "/" +
                                std::to_string(ranks) + "] "
                          : "[sweep] ") {}
  void Progress(const std::string& line) {
    if (!quiet_) Line(line);
  }
  void Line(const std::string& line) { out_ << prefix_ << line << std::endl; }
  void Raw(const std::string& text) { out_ << text << std::flush; }

 private:
  std::ostream& out_;
  bool quiet_;
  std::string prefix_;
};

}  // namespace

StatusOr<SweepRunState> InspectSweepRun(const SweepRun& run) {
  const std::string dir = RunDir(run);
  std::error_code ec;
  if (!fs::exists(dir + "/config.toml", ec)) return SweepRunState::kFresh;
  DSF_RETURN_IF_ERROR(CheckSameConfig(run, dir));
  if (auto summary = ReadFile(dir + "/summary.json"); summary.ok()) {
    const auto json = nlohmann::json::parse(*summary, nullptr, false);
    if (!json.is_discarded() && json.is_object() && json.contains("name")) {
      return SweepRunState::kFinished;
    }
  }
  if (run.config.algorithm != kAlgorithmSingle &&
      fs::exists(CheckpointDir(dir) + "/state.json", ec)) {
    return SweepRunState::kResumable;
  }
  return SweepRunState::kFresh;
}

StatusOr<SweepOutcome> RunSweep(const SweepPlan& plan,
                                const SweepOptions& options) {
  DSF_CHECK_MSG(options.jobs >= 1, "jobs must be at least 1");
  MpiSession mpi;
#ifndef DSF_HAVE_MPI
  if (LauncherWorldSize() > 1) {
    return Status::FailedPrecondition(
        "this dsf was built without MPI, so its " +
        std::to_string(LauncherWorldSize()) +
        " ranks would each run the whole sweep; install libopenmpi-dev, "
        "rebuild (tools/setup.sh), or run `dsf sweep` without mpirun");
  }
#endif
  // the binary by its real path, so that console.log's command re-runs
  std::string binary = options.binary;
  if (binary == "/proc/self/exe") {
    std::error_code link_ec;
    const fs::path real = fs::read_symlink(binary, link_ec);
    if (!link_ec) binary = real.string();
  }
  SweepOutcome outcome;
  outcome.rank = mpi.rank();
  outcome.ranks = mpi.size();
  std::ostream& out = options.console ? *options.console : std::cout;
  SweepConsole console(out, options.progress == ProgressStyle::kNone,
                       outcome.rank, outcome.ranks);

  // This rank's share, each run's state, and its resolved config on disk.
  // Every rank inspects every run, so that a run directory of another
  // config stops all ranks alike; the ranks agree before anything runs
  // (an error on one rank alone would leave the others at a collective).
  std::vector<const SweepRun*> queue;
  std::map<const SweepRun*, SweepRunState> state;
  // One sweep process (one MPI launch: its rank 0) per sweep directory; a
  // second would start every run again beside the first. Each run's child
  // also locks its run directory.
  std::optional<RunLock> sweep_lock;
  const auto prepare = [&]() -> Status {
    std::error_code ec;
    fs::create_directories(plan.dir + "/configs", ec);
    if (ec) {
      return Status::IoError("cannot create sweep directory '" + plan.dir +
                             "': " + ec.message());
    }
    if (outcome.rank == 0) {
      DSF_ASSIGN_OR_RETURN(RunLock lock,
                           RunLock::Acquire(plan.dir, "sweep directory"));
      sweep_lock.emplace(std::move(lock));
    }
    for (const SweepRun& run : plan.runs) {
      DSF_ASSIGN_OR_RETURN(const SweepRunState s, InspectSweepRun(run));
      if (run.index % outcome.ranks != outcome.rank) continue;
      ++outcome.total;
      state[&run] = s;
      if (s == SweepRunState::kFinished) {
        ++outcome.skipped;
      } else {
        queue.push_back(&run);
      }
    }
    for (const SweepRun* run : queue) {
      RunConfig written = run->config;
      DSF_RETURN_IF_ERROR(WriteFileAtomic(
          ConfigPath(plan, *run),
          WriteToml(FieldsOf(written), "Run " + run->name + " of sweep " +
                                           plan.source +
                                           ", written by `dsf sweep`.")));
    }
    return Status::Ok();
  };
  const Status prepared = prepare();
  if (mpi.SumAtBarrier(prepared.ok() ? 0 : 1) > 0) {
    if (!prepared.ok()) return prepared;
    return Status::FailedPrecondition(
        "another MPI rank could not prepare the sweep (its error is "
        "printed too); nothing was run");
  }
  console.Line("sweep " + plan.name + ": " + std::to_string(outcome.total) +
               " runs" + (outcome.ranks > 1 ? " on this rank" : "") + " in " +
               plan.dir + ", " + std::to_string(outcome.skipped) +
               " finished before, " + std::to_string(queue.size()) +
               " to run, " + std::to_string(options.jobs) + " at a time");

  // Children, at most `jobs` at a time, in plan order.
  const int stop_after = EnvInt("DSF_TEST_SWEEP_STOP_AFTER", 0);
  const char* kill_run = std::getenv("DSF_TEST_SWEEP_KILL_RUN");
  const auto session_start = Clock::now();
  std::vector<Running> running;
  size_t next = 0;
  int ended = 0;
  double cpu_total = 0.0;  // CPU seconds of the children that ended
  const auto counts = [&] {
    return std::to_string(outcome.skipped + outcome.finished) + "/" +
           std::to_string(outcome.total) + " done" +
           (outcome.failed.empty()
                ? ""
                : ", " + std::to_string(outcome.failed.size()) + " failed");
  };
  while (next < queue.size() || !running.empty()) {
    while (next < queue.size() &&
           static_cast<int>(running.size()) < options.jobs) {
      const SweepRun& run = *queue[next++];
      const std::string dir = RunDir(run);
      // finished since the plan was made (by `dsf train` by hand, say)
      if (const auto now = InspectSweepRun(run);
          now.ok() && *now == SweepRunState::kFinished) {
        ++outcome.skipped;
        console.Progress("skip   " + run.name + ": finished meanwhile  (" +
                         counts() + ")");
        continue;
      }
      std::error_code ec;
      fs::create_directories(dir, ec);
      std::vector<std::string> argv = {binary, "train"};
      if (state[&run] == SweepRunState::kResumable) {
        argv.insert(argv.end(), {"--resume", dir});
      } else {
        argv.insert(argv.end(), {ConfigPath(plan, run), "--overwrite"});
      }
      argv.insert(argv.end(), {"--progress", "plain"});
      std::vector<std::string> extra;
      if (kill_run != nullptr && run.name == kill_run) {
        extra.push_back("DSF_TEST_KILL_IN_ITERATION=1");
      }
      // a child that cannot start is a failed run, not the sweep's end
      const StatusOr<pid_t> pid = Spawn(argv, extra, dir + "/console.log");
      if (!pid.ok()) {
        outcome.failed.push_back(run.name);
        console.Line("FAILED " + run.name + ": cannot start `" + binary +
                     " train`: " + pid.status().message());
        continue;
      }
      running.push_back({*pid, &run, Clock::now()});
      console.Progress(std::string(state[&run] == SweepRunState::kResumable
                                       ? "resume "
                                       : "start  ") +
                       run.name + "  (" + counts() + ", " +
                       std::to_string(running.size()) + " running)");
    }
    std::this_thread::sleep_for(kPollInterval);
    for (size_t i = 0; i < running.size();) {
      int status = 0;
      struct rusage usage {};
      if (::wait4(running[i].pid, &status, WNOHANG, &usage) !=
          running[i].pid) {
        ++i;
        continue;
      }
      const SweepRun& run = *running[i].run;
      const double seconds =
          std::chrono::duration<double>(Clock::now() - running[i].start)
              .count();
      // the child's CPU time, user + system: on a loaded machine the
      // measure of its work that wall time is not
      const double cpu_seconds =
          usage.ru_utime.tv_sec + usage.ru_stime.tv_sec +
          1e-6 * (usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
      cpu_total += cpu_seconds;
      running.erase(running.begin() + i);
      ++ended;
      auto finished = InspectSweepRun(run);
      if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && finished.ok() &&
          *finished == SweepRunState::kFinished) {
        ++outcome.finished;
        const double per_run =
            std::chrono::duration<double>(Clock::now() - session_start)
                .count() /
            ended;
        const size_t left = queue.size() - next + running.size();
        console.Progress("done   " + run.name + " in " +
                         Printf("%.1f", seconds) + " s, CPU " +
                         Printf("%.1f", cpu_seconds) + " s  (" + counts() +
                         ", ETA " +
                         FormatDuration(per_run * left / options.jobs) + ")");
      } else {
        outcome.failed.push_back(run.name);
        const std::string why = WIFEXITED(status) && WEXITSTATUS(status) == 0
                                    ? "exit code 0 but no summary.json"
                                    : ExitText(status);
        console.Line("FAILED " + run.name + ": " + why + " after " +
                     Printf("%.1f", seconds) + " s (" + counts() +
                     "); last lines of " + RunDir(run) + "/console.log:");
        console.Raw(Tail(RunDir(run) + "/console.log", kTailLines));
      }
      if (stop_after > 0 && outcome.finished >= stop_after) ::raise(SIGKILL);
    }
  }

  // Every rank's failures; rank 0 writes the table of every finished run.
  outcome.failed_all_ranks =
      mpi.SumAtBarrier(static_cast<int>(outcome.failed.size()));
  if (outcome.rank == 0) {
    DSF_ASSIGN_OR_RETURN(const std::string csv, SweepSummaryCsv(plan));
    outcome.summary_csv = plan.dir + "/summary.csv";
    DSF_RETURN_IF_ERROR(WriteFileAtomic(outcome.summary_csv, csv));
    // the numbers over seeds beside it (seed_comparison.h)
    if (HasSeedKey(plan.grid)) {
      DSF_ASSIGN_OR_RETURN(const SeedComparison comparison,
                           CompareSeeds(outcome.summary_csv, plan.grid));
      outcome.comparison_json = plan.dir + "/comparison.json";
      DSF_RETURN_IF_ERROR(WriteFileAtomic(outcome.comparison_json,
                                          SeedComparisonJson(comparison)));
    }
  }
  console.Line("sweep " + plan.name + ": " + std::to_string(outcome.finished) +
               " finished now, " + std::to_string(outcome.skipped) +
               " before, " + std::to_string(outcome.failed.size()) + " failed" +
               (ended > 0 ? " in " +
                                FormatDuration(std::chrono::duration<double>(
                                                   Clock::now() - session_start)
                                                   .count()) +
                                " wall, the runs' CPU " +
                                Printf("%.0f", cpu_total) + " s"
                          : "") +
               (outcome.ranks > 1
                    ? " on this rank (" +
                          std::to_string(outcome.failed_all_ranks) +
                          " on all ranks)"
                    : "") +
               (outcome.summary_csv.empty() ? "" : "; " + outcome.summary_csv));
  return outcome;
}

namespace {

// A CSV field, quoted when it holds a comma, a quote or a line break.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// metrics.csv as iteration → key → (step, value text), the last step of a
// key kept (a single run evaluates at several steps).
using Metrics =
    std::map<int64_t, std::map<std::string, std::pair<int64_t, std::string>>>;
StatusOr<Metrics> ReadMetrics(const std::string& path) {
  DSF_ASSIGN_OR_RETURN(const std::string text, ReadFile(path));
  Metrics metrics;
  std::istringstream in(text);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    if (++number == 1) continue;  // header
    if (line.empty()) continue;
    const size_t a = line.find(','), b = line.find(',', a + 1),
                 c = line.find(',', b + 1);
    if (c == std::string::npos) {
      return Status::InvalidArgument(path + ":" + std::to_string(number) +
                                     ": expected iteration,step,key,value");
    }
    const int64_t iteration = std::atoll(line.substr(0, a).c_str());
    const int64_t step = std::atoll(line.substr(a + 1, b - a - 1).c_str());
    auto& slot = metrics[iteration][line.substr(b + 1, c - b - 1)];
    if (slot.second.empty() || step >= slot.first) {
      slot = {step, line.substr(c + 1)};
    }
  }
  return metrics;
}

// The MORL metrics of an outer-loop iteration (algorithms/morl_metrics.h,
// outer_run.cc) and their summary.csv columns, in the same order.
constexpr const char* kSummaryMorlKeys[] = {"eval/eum", "morl/hypervolume",
                                            "morl/sparsity", "morl/igd",
                                            "morl/max_utility_loss"};
constexpr const char* kSummaryMorlColumns =
    "eum,hypervolume,sparsity,igd,max_utility_loss";

}  // namespace

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"') {
      if (quoted && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else {
        quoted = !quoted;
      }
    } else if (c == ',' && !quoted) {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

StatusOr<std::string> SweepSummaryCsv(const SweepPlan& plan) {
  std::string csv = "run";
  for (const SweepGridKey& key : plan.grid) csv += "," + CsvField(key.key);
  csv +=
      ",iteration,expected_return,smp_value,bias_mean,bias_median,bias_p10,"
      "bias_p90,bias_max," +
      std::string(kSummaryMorlColumns) + ",steps,wall_seconds\n";
  for (const SweepRun& run : plan.runs) {
    const std::string dir = RunDir(run);
    std::error_code ec;
    if (!fs::exists(dir + "/summary.json", ec)) continue;
    DSF_ASSIGN_OR_RETURN(const Metrics metrics,
                         ReadMetrics(dir + "/metrics.csv"));
    const bool single = run.config.algorithm == kAlgorithmSingle;
    for (const auto& [iteration, keys] : metrics) {
      const auto value = [&keys](const std::string& key) -> std::string {
        const auto it = keys.find(key);
        return it == keys.end() ? "" : it->second.second;
      };
      const std::string ret_key =
          single ? "eval/return" : "eval/expected_return";
      const auto ret = keys.find(ret_key);
      if (ret == keys.end()) continue;
      std::string row = CsvField(run.name);
      for (const std::string& v : run.values) row += "," + CsvField(v);
      row += "," + std::to_string(iteration) + "," + ret->second.second;
      if (single) {
        const std::string bias = value("eval/bias");
        row += ",";  // no CCS, no SMP value
        for (int i = 0; i < 5; ++i) row += "," + bias;
        row += ",,,,,";  // nor MORL metrics
      } else {
        row += "," + value("eval/smp_value");
        for (const char* stat : {"mean", "median", "p10", "p90", "max"}) {
          row += "," + value(std::string("eval/bias_") + stat);
        }
        // empty where the iteration has none (morl/igd and
        // morl/max_utility_loss without a known front)
        for (const char* key : kSummaryMorlKeys) row += "," + value(key);
      }
      row += "," + std::to_string(ret->second.first) + "," +
             value("time/wall_seconds") + "\n";
      csv += row;
    }
  }
  return csv;
}

StatusOr<std::string> SweepResultsTable(const std::string& summary_csv,
                                        const std::vector<SweepGridKey>& grid) {
  DSF_ASSIGN_OR_RETURN(const std::string text, ReadFile(summary_csv));
  std::istringstream lines(text);
  std::string line;
  if (!std::getline(lines, line)) return std::string();

  // the columns shown, found by name in the header
  const std::vector<std::string> header = SplitCsvLine(line);
  std::vector<std::string> wanted;
  for (const SweepGridKey& k : grid) wanted.push_back(k.key);
  for (const char* k :
       {"iteration", "expected_return", "smp_value", "bias_mean"}) {
    wanted.push_back(k);
  }
  std::vector<int> column;
  for (const std::string& key : wanted) {
    const auto it = std::find(header.begin(), header.end(), key);
    if (it == header.end()) {
      return Status::Internal(summary_csv + " has no column '" + key + "'");
    }
    column.push_back(static_cast<int>(it - header.begin()));
  }
  std::vector<std::vector<std::string>> rows = {wanted};
  rows[0][rows[0].size() - 3] = "expected return";
  rows[0][rows[0].size() - 2] = "SMP value";
  rows[0][rows[0].size() - 1] = "mean bias";

  // one row per run × iteration, the three numbers shortened
  while (std::getline(lines, line)) {
    const std::vector<std::string> f = SplitCsvLine(line);
    std::vector<std::string> row;
    for (const int c : column) {
      row.push_back(c < static_cast<int>(f.size()) ? f[c] : "");
    }
    for (size_t c = row.size() - 3; c < row.size(); ++c) {
      if (!row[c].empty()) row[c] = ShortNumber(std::stod(row[c]));
    }
    rows.push_back(std::move(row));
  }
  // a run without a mean bias keeps its padding, as the table always has
  return TextTable(rows, /*trim_trailing_blanks=*/false);
}

}  // namespace dsf
