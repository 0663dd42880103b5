#include "dsf/experiments/plot_launcher.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <system_error>

namespace dsf {
namespace {

bool IsExecutable(const std::string& path) {
  return !path.empty() && ::access(path.c_str(), X_OK) == 0;
}

// The plot script, the first readable one of: an installed dsf's
// <prefix>/share/dsf/dsf_plot.py, found from the running binary as
// <dir of /proc/self/exe>/../share/dsf/dsf_plot.py (the layout of
// cmake/install.cmake); the source tree this library was built from
// (DSF_PLOT_SCRIPT, for build/dsf); $DSF_SOURCE_DIR/tools/dsf_plot.py.
StatusOr<std::string> PlotScript() {
  std::vector<std::string> tried;
  std::error_code error;
  const std::filesystem::path exe =
      std::filesystem::read_symlink("/proc/self/exe", error);
  if (!error) {
    tried.push_back(
        (exe.parent_path().parent_path() / "share/dsf/dsf_plot.py").string());
  }
#ifdef DSF_PLOT_SCRIPT
  tried.push_back(DSF_PLOT_SCRIPT);
#endif
  if (const char* dir = std::getenv("DSF_SOURCE_DIR")) {
    tried.push_back(std::string(dir) + "/tools/dsf_plot.py");
  }
  std::string names;
  for (const std::string& path : tried) {
    if (::access(path.c_str(), R_OK) == 0) return path;
    names += (names.empty() ? "" : ", ") + ("'" + path + "'");
  }
  return Status::NotFound(
      "cannot find the plot script dsf_plot.py (tried " +
      (names.empty() ? std::string("nothing") : names) +
      "); install dsf with its share/dsf folder (cmake --install), or set "
      "DSF_SOURCE_DIR to the dsf source tree");
}

// The interpreter: $DSF_PYTHON, else Debian's /usr/bin/python3 (the one
// python3-matplotlib is installed for; a python3 earlier on PATH, e.g. a
// pyenv shim, may lack it), else python3 on PATH.
StatusOr<std::string> Python() {
  if (const char* chosen = std::getenv("DSF_PYTHON")) {
    if (IsExecutable(chosen)) return std::string(chosen);
    return Status::NotFound("DSF_PYTHON = '" + std::string(chosen) +
                            "' is not an executable file");
  }
  if (IsExecutable("/usr/bin/python3")) return std::string("/usr/bin/python3");
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string candidate = dirs.substr(start, end - start) + "/python3";
    if (end > start && IsExecutable(candidate)) return candidate;
    start = end + 1;
  }
  return Status::NotFound(
      "python3 not found (dsf plot draws with matplotlib); install the Debian "
      "packages python3 and python3-matplotlib (tools/setup.sh does), or set "
      "DSF_PYTHON");
}

}  // namespace

StatusOr<int> RunPlotScript(const std::vector<std::string>& dirs,
                            const std::string& out, const std::string& kind,
                            const std::string& title) {
  DSF_ASSIGN_OR_RETURN(const std::string script, PlotScript());
  DSF_ASSIGN_OR_RETURN(const std::string python, Python());

  // python dsf_plot.py DIR... --out FILE --kind KIND [--title TITLE]
  std::vector<std::string> args = {python, script};
  args.insert(args.end(), dirs.begin(), dirs.end());
  for (const std::string& a :
       {std::string("--out"), out, std::string("--kind"), kind}) {
    args.push_back(a);
  }
  if (!title.empty()) {
    args.push_back("--title");
    args.push_back(title);
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  // the child shares stdout: what is buffered here goes first
  std::cout.flush();
  pid_t pid = 0;
  const int spawned = ::posix_spawn(&pid, python.c_str(), nullptr, nullptr,
                                    argv.data(), environ);
  if (spawned != 0) {
    return Status::Internal("cannot start " + python + ": " +
                            std::strerror(spawned));
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) < 0 || !WIFEXITED(status)) {
    return Status::Internal(script + " did not exit normally");
  }
  return WEXITSTATUS(status);
}

}  // namespace dsf
