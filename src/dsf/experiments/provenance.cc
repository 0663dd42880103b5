#include "dsf/experiments/provenance.h"

#include <unistd.h>

#include <climits>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "dsf/experiments/config/value_text.h"

// DSF_VERSION is set for this file alone by src/dsf/experiments/
// CMakeLists.txt; the git state is written at every build.
#ifndef DSF_VERSION
#error "DSF_VERSION is defined by CMake"
#endif
#include "dsf_git_state.h"  // DSF_GIT_COMMIT, DSF_GIT_DIRTY

// OpenBLAS's public queries (cblas.h of libopenblas-dev), declared here so
// that no BLAS header is needed; dsf links libopenblas (nn/CMakeLists.txt).
extern "C" char* openblas_get_config();
extern "C" char* openblas_get_corename();
extern "C" int openblas_get_num_threads();

namespace dsf {
namespace {

using value_text::Trim;

std::string CompilerName() {
#if defined(__clang__)
  return std::string("Clang ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("GCC ") + __VERSION__;
#else
  return "unknown";
#endif
}

// The first "model name" of /proc/cpuinfo (x86; other architectures name
// it differently: "Processor", "cpu model", "uarch").
std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = Trim(line.substr(0, colon));
    if (key == "model name" || key == "Processor" || key == "cpu model" ||
        key == "uarch") {
      const std::string value = Trim(line.substr(colon + 1));
      if (!value.empty()) return value;
    }
  }
  return "unknown";
}

std::string HostName() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof(name) - 1) != 0 || name[0] == '\0') {
    return "unknown";
  }
  return name;
}

std::string OrUnknown(const char* text) {
  const std::string s = text ? Trim(text) : "";
  return s.empty() ? "unknown" : s;
}

std::string EnvOrEmpty(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

std::string CommitText(const Provenance& p) {
  if (!p.git_dirty.has_value()) return p.git_commit;
  return p.git_commit + (*p.git_dirty ? " (dirty)" : " (clean)");
}

}  // namespace

Provenance CurrentProvenance() {
  Provenance p;
  p.version = DSF_VERSION;
  p.git_commit = DSF_GIT_COMMIT;
  if (p.git_commit.empty()) p.git_commit = "unknown";
  if (p.git_commit != "unknown" && DSF_GIT_DIRTY >= 0) {
    p.git_dirty = DSF_GIT_DIRTY == 1;
  }
  p.compiler = CompilerName();
  p.blas = OrUnknown(openblas_get_config());
  p.blas_core = OrUnknown(openblas_get_corename());
  p.cpu_model = CpuModel();
  p.cpu_count = static_cast<int>(std::thread::hardware_concurrency());
  p.host_name = HostName();
  return p;
}

std::string VersionText() {
  const Provenance p = CurrentProvenance();
  return "dsf " + p.version + "\ncommit " + CommitText(p) + "\ncompiler " +
         p.compiler + "\nblas " + p.blas + " (core " + p.blas_core + ")";
}

nlohmann::json ProvenanceJson(const Provenance& p,
                              const TorchThreadsConfig& threads) {
  nlohmann::json j = {
      {"version", p.version},
      {"git_commit", p.git_commit},
      {"git_dirty", nullptr},
      {"compiler", p.compiler},
      {"blas", p.blas},
      {"blas_core", p.blas_core},
      {"cpu_model", p.cpu_model},
      {"cpu_count", p.cpu_count},
      {"host_name", p.host_name},
      {"threads",
       {{"intra_op", threads.intra_op},
        {"openblas", threads.openblas},
        {"openblas_in_effect", openblas_get_num_threads()},
        {"OMP_NUM_THREADS", EnvOrEmpty("OMP_NUM_THREADS")},
        {"OPENBLAS_NUM_THREADS", EnvOrEmpty("OPENBLAS_NUM_THREADS")}}}};
  if (p.git_dirty.has_value()) j["git_dirty"] = *p.git_dirty;
  return j;
}

std::string ProvenanceComment(const Provenance& p,
                              const TorchThreadsConfig& threads) {
  return "dsf " + p.version + ", commit " + CommitText(p) + "\ncompiler: " +
         p.compiler + "\nblas: " + p.blas + " (core " + p.blas_core +
         ")\ncpu: " + p.cpu_model + " (" + std::to_string(p.cpu_count) +
         " logical)\nhost: " + p.host_name +
         "\nthreads: intra_op " + std::to_string(threads.intra_op) +
         ", openblas " + std::to_string(threads.openblas);
}

}  // namespace dsf
