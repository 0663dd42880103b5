// TaskLoop: the one face the experiment driver sees of OLS (sfols,
// rdsfols) and WCPI (wcpi, dgpi_wcpi): which task to train next, what a new
// value vector does to the loop, the vectors found so far, and the loop's
// state for checkpoints. Internal to experiments/.
#ifndef DSF_EXPERIMENTS_TASK_LOOP_H_
#define DSF_EXPERIMENTS_TASK_LOOP_H_

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/status.h"
#include "dsf/experiments/checkpoint.h"
#include "dsf/experiments/config/run_config.h"
#include "dsf/experiments/outer_eval.h"

namespace dsf {

class TaskLoop {
 public:
  virtual ~TaskLoop() = default;

  // The next task, or nullopt when the loop is done.
  virtual std::optional<std::vector<double>> NextWeight() = 0;

  // Reports the value vector [D] of the policy trained for the last popped
  // weight; returns whether the policy joins the library (OLS: it joined
  // the CCS, Algorithm 2 line 12; WCPI: always).
  virtual StatusOr<bool> AddPolicy(std::span<const double> w,
                                   std::span<const double> value) = 0;

  // The value vectors found so far and the weight each was found for (the
  // CCS under OLS, every policy's under WCPI).
  virtual const std::vector<std::vector<double>>& vectors() const = 0;
  virtual const std::vector<std::vector<double>>& weights() const = 0;

  // The most iterations the loop runs.
  virtual int max_iterations() const = 0;

  // Loop metrics after an iteration: (key, value) pairs, keys "outer/...".
  virtual std::vector<std::pair<std::string, double>> Metrics() const = 0;
  // One phrase for the progress line: "queue 3" or "worst case 1.25".
  virtual std::string ProgressText() const = 0;

  // GPI-LS (ols.priority = "gpi"): sets the queued weights' priorities from
  // gpi_value(w), the value vector [D] of the library's (D)GPI policy for
  // task w, called once per queued weight in queue order. A no-op for the
  // optimistic priority and for WCPI.
  virtual Status Reprioritize(
      const std::function<std::vector<double>(std::span<const double>)>&
          gpi_value) {
    return Status::Ok();
  }

  // Replaces the box bounding value vectors (OLS; a no-op for WCPI).
  virtual void SetBox(const FeatureBox& box) = 0;

  // Writes the loop's state into the checkpoint.
  virtual void Save(OuterCheckpoint* checkpoint) const = 0;
};

// A loop for config.algorithm (not "single"), fresh or from a checkpoint
// (which must hold the state of the same kind of loop). d = features.
// config.seed seeds WCPI's first weight (Stream::kWcpiStart).
StatusOr<std::unique_ptr<TaskLoop>> MakeTaskLoop(
    const RunConfig& config, int d, const FeatureBox& box,
    const OuterCheckpoint* checkpoint);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_TASK_LOOP_H_
