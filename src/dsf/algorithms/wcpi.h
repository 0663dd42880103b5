// Worst Case Policy Iteration (Algorithm 5, Zahavy et al. 2021): the outer
// loop of WCPI and DGPI-WCPI. Like Ols it only chooses tasks and keeps the
// value vectors; the experiment driver trains and reports.
#ifndef DSF_ALGORITHMS_WCPI_H_
#define DSF_ALGORITHMS_WCPI_H_

#include <optional>
#include <span>
#include <vector>

#include "dsf/core/fields.h"
#include "dsf/core/rng.h"
#include "dsf/core/status.h"

namespace dsf {

struct WcpiConfig {
  int max_iterations = 15;        // policies trained at most
  double improvement_tol = 1e-6;  // stop when the worst-case value gains less
  double repeat_tol = 1e-6;       // a w̄ within this (max-norm) of a trained
                                  // weight is a repeat: stop
  void Fields(FieldVisitor& v);
};

struct WcpiState {
  int iteration = 0;
  std::vector<std::vector<double>> vectors;  // value vector of each policy
  std::vector<std::vector<double>> weights;  // the w each was trained for
  std::vector<double> worst_case_values;     // max_j v_jᵀw̄ after each add
  bool done = false;
  std::optional<std::vector<double>> pending;
};

class Wcpi {
 public:
  // The first weight is a Dirichlet(1) draw from rng (Algorithm 5, line 1).
  Wcpi(int d, const WcpiConfig& config, Rng& rng);
  // Continues from a state() exactly. REQUIRES: one weight and one
  // worst-case value per vector, and a pending weight unless done.
  Wcpi(int d, const WcpiConfig& config, WcpiState state);

  // The next task: the random first weight, then w̄ = argmin_w max_j v_jᵀw;
  // nullopt once done (no improvement, a repeated weight, max iterations).
  std::optional<std::vector<double>> NextWeight();

  // Reports the value vector of the policy trained for the popped weight.
  Status AddPolicy(std::span<const double> w, std::span<const double> value);

  bool Done() const { return state_.done; }
  const WcpiState& state() const { return state_; }

 private:
  int d_;
  WcpiConfig config_;
  WcpiState state_;
};

}  // namespace dsf

#endif  // DSF_ALGORITHMS_WCPI_H_
