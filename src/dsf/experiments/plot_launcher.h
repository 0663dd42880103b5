// `dsf plot`'s figures are drawn by tools/dsf_plot.py with matplotlib
// (docs/design.md §9); this finds the script and an interpreter and runs
// it as a child process.
#ifndef DSF_EXPERIMENTS_PLOT_LAUNCHER_H_
#define DSF_EXPERIMENTS_PLOT_LAUNCHER_H_

#include <string>
#include <vector>

#include "dsf/core/status.h"

namespace dsf {

// Runs `python dsf_plot.py DIR... --out out --kind kind [--title title]`
// and waits for it; returns the script's exit status (its own errors are
// on stderr, starting with "error: "). stdout is flushed first, so what
// this process printed comes before the script's output.
//
// The script: <dir of the running program>/../share/dsf/dsf_plot.py (an
// installed dsf: <prefix>/bin/dsf and <prefix>/share/dsf), else
// DSF_PLOT_SCRIPT (the source tree this library was built from), else
// $DSF_SOURCE_DIR/tools/dsf_plot.py. The interpreter:
// $DSF_PYTHON, else /usr/bin/python3, else python3 on PATH.
// Errors: NotFound (no readable script, no interpreter, a DSF_PYTHON that
// is not executable; each says what to install or set); Internal when the
// child cannot start or does not exit normally.
StatusOr<int> RunPlotScript(const std::vector<std::string>& dirs,
                            const std::string& out, const std::string& kind,
                            const std::string& title);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_PLOT_LAUNCHER_H_
