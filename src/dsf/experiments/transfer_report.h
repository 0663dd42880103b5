// The text `dsf transfer` and `dsf eval` print for a saved run
// (transfer.h; docs/design.md §7-8): a first line naming the run and its
// library, then one "  key    value   meaning" row per quantity.
#ifndef DSF_EXPERIMENTS_TRANSFER_REPORT_H_
#define DSF_EXPERIMENTS_TRANSFER_REPORT_H_

#include <string>

#include "dsf/experiments/transfer.h"

namespace dsf {

// One row of a report: two blanks, key padded to 22 characters (at least
// one blank after it), value, line break.
std::string ReportRow(const std::string& key, const std::string& value);

// "transfer of <run>", then the task w, the realised return, the exact
// optimum and the regret (tabular runs), the undiscounted return, the
// predicted value and the bias of t.
std::string TransferReport(const SavedRun& run, const TransferResult& t);

// "eval of <run>", then the test tasks, expected and undiscounted return,
// predicted value and the bias statistics of e.
std::string EvalReport(const SavedRun& run, const SavedRunEvaluation& e);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_TRANSFER_REPORT_H_
