#include "dsf/experiments/task_loop.h"

#include <cstdio>
#include <utility>

#include "dsf/algorithms/ols.h"
#include "dsf/algorithms/wcpi.h"

namespace dsf {
namespace {

class OlsLoop final : public TaskLoop {
 public:
  OlsLoop(int d, const OlsConfig& config, const FeatureBox& box,
          std::optional<OlsState> state)
      : d_(d), config_(config), box_(box) {
    if (state) {
      ols_ = std::make_unique<Ols>(d, config, box.lo, box.hi, *state);
    } else {
      ols_ = std::make_unique<Ols>(d, config, box.lo, box.hi);
    }
  }

  std::optional<std::vector<double>> NextWeight() override {
    return ols_->NextWeight();
  }
  StatusOr<bool> AddPolicy(std::span<const double> w,
                           std::span<const double> value) override {
    return ols_->AddPolicy(w, value);
  }
  const std::vector<std::vector<double>>& vectors() const override {
    return ols_->state().vectors;
  }
  const std::vector<std::vector<double>>& weights() const override {
    return ols_->state().weights;
  }
  int max_iterations() const override { return config_.max_iterations; }
  std::vector<std::pair<std::string, double>> Metrics() const override {
    return {
        {"outer/ccs_size", static_cast<double>(vectors().size())},
        {"outer/queue_size", static_cast<double>(ols_->state().queue.size())}};
  }
  std::string ProgressText() const override {
    return "queue " + std::to_string(ols_->state().queue.size());
  }
  Status Reprioritize(
      const std::function<std::vector<double>(std::span<const double>)>&
          gpi_value) override {
    if (config_.priority != "gpi") return Status::Ok();
    std::vector<std::vector<double>> values;
    for (const std::vector<double>& w : ols_->GpiPriorityWeights()) {
      values.push_back(gpi_value(w));
    }
    return ols_->SetGpiPriorities(values);
  }
  void SetBox(const FeatureBox& box) override {
    if (box.lo == box_.lo && box.hi == box_.hi) return;
    box_ = box;
    ols_ = std::make_unique<Ols>(d_, config_, box.lo, box.hi, ols_->state());
  }
  void Save(OuterCheckpoint* checkpoint) const override {
    checkpoint->ols = ols_->state();
  }

 private:
  int d_;
  OlsConfig config_;
  FeatureBox box_;
  std::unique_ptr<Ols> ols_;
};

class WcpiLoop final : public TaskLoop {
 public:
  explicit WcpiLoop(std::unique_ptr<Wcpi> wcpi, int max_iterations)
      : wcpi_(std::move(wcpi)), max_iterations_(max_iterations) {}

  std::optional<std::vector<double>> NextWeight() override {
    return wcpi_->NextWeight();
  }
  StatusOr<bool> AddPolicy(std::span<const double> w,
                           std::span<const double> value) override {
    DSF_RETURN_IF_ERROR(wcpi_->AddPolicy(w, value));
    return true;
  }
  const std::vector<std::vector<double>>& vectors() const override {
    return wcpi_->state().vectors;
  }
  const std::vector<std::vector<double>>& weights() const override {
    return wcpi_->state().weights;
  }
  int max_iterations() const override { return max_iterations_; }
  std::vector<std::pair<std::string, double>> Metrics() const override {
    std::vector<std::pair<std::string, double>> m = {
        {"outer/ccs_size", static_cast<double>(vectors().size())}};
    const auto& worst = wcpi_->state().worst_case_values;
    if (!worst.empty()) m.emplace_back("outer/worst_case_value", worst.back());
    return m;
  }
  std::string ProgressText() const override {
    const auto& worst = wcpi_->state().worst_case_values;
    if (worst.empty()) return "worst case -";
    char buf[48];
    std::snprintf(buf, sizeof(buf), "worst case %.4f", worst.back());
    return buf;
  }
  void SetBox(const FeatureBox& box) override {}
  void Save(OuterCheckpoint* checkpoint) const override {
    checkpoint->wcpi = wcpi_->state();
  }

 private:
  std::unique_ptr<Wcpi> wcpi_;
  int max_iterations_;
};

}  // namespace

StatusOr<std::unique_ptr<TaskLoop>> MakeTaskLoop(
    const RunConfig& config, int d, const FeatureBox& box,
    const OuterCheckpoint* checkpoint) {
  if (IsOlsAlgorithm(config.algorithm)) {
    std::optional<OlsState> state;
    if (checkpoint != nullptr) {
      if (!checkpoint->ols) {
        return Status::InvalidArgument(
            "the checkpoint holds no OLS state for algorithm = \"" +
            config.algorithm + "\"");
      }
      state = checkpoint->ols;
    }
    return std::unique_ptr<TaskLoop>(
        std::make_unique<OlsLoop>(d, config.ols, box, std::move(state)));
  }
  std::unique_ptr<Wcpi> wcpi;
  if (checkpoint != nullptr) {
    if (!checkpoint->wcpi) {
      return Status::InvalidArgument(
          "the checkpoint holds no WCPI state for algorithm = \"" +
          config.algorithm + "\"");
    }
    wcpi = std::make_unique<Wcpi>(d, config.wcpi, *checkpoint->wcpi);
  } else {
    // Algorithm 5, line 1: the first task is a seeded random draw.
    Rng start =
        StreamRng(static_cast<uint64_t>(config.seed), Stream::kWcpiStart, 0);
    wcpi = std::make_unique<Wcpi>(d, config.wcpi, start);
  }
  return std::unique_ptr<TaskLoop>(
      std::make_unique<WcpiLoop>(std::move(wcpi), config.wcpi.max_iterations));
}

}  // namespace dsf
