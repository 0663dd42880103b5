// One run: one learner trained on one task w, evaluated periodically and at
// the end, with its outputs in a run directory (docs/design.md §8-9). Configs
// with an outer-loop algorithm go to RunOuter (outer_run.h).
//
// The run reads top to bottom (RunOne): make the environment, the risk
// operator and the learner from the config; create the run directory and
// write the resolved config; train with Algorithm 1 (TrainTask), evaluating
// the greedy (D)GPI policy of the current learner every eval.eval_every
// steps; finish the task; evaluate once more; write the summary.
#ifndef DSF_EXPERIMENTS_RUN_H_
#define DSF_EXPERIMENTS_RUN_H_

#include "dsf/core/status.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/run_options.h"

namespace dsf {

// Validates everything a run needs without running it (nothing large is
// allocated: the learner is validated, not made): the config's fields,
// the environment spec, w against the environment, the risk operator and
// the learner config. Returns the resolved config (γ = the value used).
StatusOr<RunConfig> ResolveRunConfig(const RunConfig& config);

// Runs the config. Errors: any invalid config value or name (as
// ResolveRunConfig), an existing run without options.overwrite, a file that
// cannot be written.
StatusOr<RunResult> RunOne(const RunConfig& config,
                           const RunOptions& options = {});

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_RUN_H_
