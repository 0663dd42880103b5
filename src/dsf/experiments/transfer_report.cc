#include "dsf/experiments/transfer_report.h"

#include <algorithm>
#include <cstdio>
#include <vector>

#include "dsf/core/text_table.h"
#include "dsf/core/weights.h"

namespace dsf {
namespace {

std::string Fixed(const char* format, double x) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, x);
  return buf;
}

// "1 episode", "5 episodes".
std::string Count(int n, const std::string& noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

// "[0.2, 0.3, 0.5]".
std::string Weights(const std::vector<double>& w) {
  std::string out = "[";
  for (size_t i = 0; i < w.size(); ++i) {
    out += (i > 0 ? ", " : "") + ShortNumber(w[i]);
  }
  return out + "]";
}

std::string LibraryLine(const SavedRun& run) {
  return run.run_dir + ": " + run.config.algorithm + " with " +
         run.config.learner.kind + " on " + run.config.env + ", library of " +
         std::to_string(run.library.size()) + " policies after iteration " +
         std::to_string(run.iteration);
}

}  // namespace

std::string ReportRow(const std::string& key, const std::string& value) {
  std::string line = "  " + key;
  line.resize(std::max<size_t>(line.size() + 1, 24), ' ');
  return line + value + "\n";
}

std::string TransferReport(const SavedRun& run, const TransferResult& t) {
  const TaskEvaluation& e = t.eval;
  std::string out = "transfer of " + LibraryLine(run) + "\n";
  out += ReportRow("task w", Weights(t.w));
  out += ReportRow(
      "return", Fixed("%.4f", e.scalar_return) +
                    "   wᵀG discounted (γ = " + ShortNumber(run.config.gamma) +
                    "), mean of " + Count(e.episodes, "greedy (D)GPI episode") +
                    ", seed " + std::to_string(t.seed));
  if (t.optimal_return) {
    out += ReportRow("exact optimum",
                     Fixed("%.4f", *t.optimal_return) +
                         "   V*(s0) of w by value iteration on the model");
    out +=
        ReportRow("regret", Fixed("%.4f", *t.optimal_return - e.scalar_return) +
                                "   exact optimum − return");
  }
  out += ReportRow("undiscounted return",
                   Fixed("%.4f", Dot(t.w, e.undiscounted_return)));
  out += ReportRow("predicted", Fixed("%.4f", e.predicted) +
                                    "   v̂(s0) = max_a max_i φ[D_i(s0,a)ᵀw] (" +
                                    t.risk + ")");
  out += ReportRow("bias", Fixed("%+.4f", e.bias) +
                               "   predicted − return; negative = "
                               "underestimation");
  return out;
}

std::string EvalReport(const SavedRun& run, const SavedRunEvaluation& e) {
  std::string out = "eval of " + LibraryLine(run) + "\n";
  out +=
      ReportRow("test tasks",
                std::to_string(e.tasks.size()) + " (Dirichlet(1), " +
                    "test_seed " + std::to_string(run.config.eval.test_seed) +
                    "), " + Count(e.episodes, "episode") + " each, seed " +
                    std::to_string(run.config.seed));
  out += ReportRow("expected return",
                   Fixed("%.4f", e.expected_return) +
                       "   mean over test tasks of wᵀG discounted (γ = " +
                       ShortNumber(run.config.gamma) + ")");
  out += ReportRow("undiscounted return", Fixed("%.4f", e.undiscounted_return));
  out += ReportRow("predicted", Fixed("%.4f", e.predicted) + "   mean v̂(s0) (" +
                                    run.config.risk + ")");
  out += ReportRow("bias mean", Fixed("%+.4f", e.bias.mean) +
                                    "   predicted − return; negative = "
                                    "underestimation");
  out += ReportRow("bias median", Fixed("%+.4f", e.bias.median));
  out += ReportRow("bias p10 / p90", Fixed("%+.4f", e.bias.p10) + " / " +
                                         Fixed("%+.4f", e.bias.p90));
  out += ReportRow("bias max", Fixed("%+.4f", e.bias.max));
  return out;
}

}  // namespace dsf
