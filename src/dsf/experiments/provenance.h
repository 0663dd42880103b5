// What built and ran a run (docs/design.md §9): dsf's version and git
// commit, the compiler, the BLAS library and the kernel core it picked, the
// CPU, the thread settings and the host. `dsf --version` prints the build
// part; every run's summary.json records all of it under "provenance", and
// its config.toml in the comment block at the top (comments, so the file
// still loads as a config).
#ifndef DSF_EXPERIMENTS_PROVENANCE_H_
#define DSF_EXPERIMENTS_PROVENANCE_H_

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "dsf/nn/threads.h"

namespace dsf {

struct Provenance {
  std::string version;     // project(dsf VERSION ...) in CMakeLists.txt
  std::string git_commit;  // `git rev-parse HEAD` at configure time, or
                           // "unknown" (no git, or not a git checkout)
  std::optional<bool> git_dirty;  // tracked files changed at configure
                                  // time; unset when the commit is unknown
  std::string compiler;           // e.g. "GCC 12.2.0"
  std::string blas;       // openblas_get_config(), e.g. "OpenBLAS 0.3.21 ..."
  std::string blas_core;  // openblas_get_corename(), e.g. "SkylakeX"
  std::string cpu_model;  // /proc/cpuinfo "model name", or "unknown"
  int cpu_count = 0;      // std::thread::hardware_concurrency()
  std::string host_name;  // gethostname(), or "unknown"
};

// The provenance of this process (reads /proc/cpuinfo and the host name on
// every call).
Provenance CurrentProvenance();

// `dsf --version`: "dsf 0.1.0" and the commit, compiler and BLAS lines,
// without a final newline (CLI11 adds one when it prints it).
std::string VersionText();

// summary.json's "provenance" object: every field of `p`, and "threads":
// the run's [threads] settings, the OpenBLAS pool size in effect
// (openblas_get_num_threads) and the OMP_NUM_THREADS / OPENBLAS_NUM_THREADS
// environment variables ("" when unset).
nlohmann::json ProvenanceJson(const Provenance& p,
                              const TorchThreadsConfig& threads);

// The same as comment text for config.toml's header (one "key: value" per
// line, no leading "#").
std::string ProvenanceComment(const Provenance& p,
                              const TorchThreadsConfig& threads);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_PROVENANCE_H_
