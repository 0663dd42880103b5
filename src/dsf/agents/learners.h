// The learner registry: the config of every learner kind in one aggregate,
// and the one factory that makes a learner from it (docs/design.md §5.0).
// Each kind's config struct lives beside its learner, torch-free
// (agents/<kind>_config.h), so a learner's header includes only its own.
//
// Kinds: "exact" (value iteration on a tabular model: the ground truth),
// "tabular_sf" (Q-learning on ψ), "tabular_dsf" (per-feature quantile
// regression on a table of N×D quantiles per (s, a)), "sfdqn" and "dsfdqn"
// (the deep learners, libtorch; any environment through its float
// observation).
#ifndef DSF_AGENTS_LEARNERS_H_
#define DSF_AGENTS_LEARNERS_H_

#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/dsfdqn_config.h"
#include "dsf/agents/exact_config.h"
#include "dsf/agents/learner.h"
#include "dsf/agents/sfdqn_config.h"
#include "dsf/agents/tabular_dsf_config.h"
#include "dsf/agents/tabular_sf_config.h"
#include "dsf/core/fields.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"

namespace dsf {

class RiskOperator;
struct TabularModel;

// learner.kind = "auto": the run picks the learner of its algorithm's
// definition (docs/design.md §7); MakeLearner itself refuses it.
inline constexpr const char* kAutoLearnerKind = "auto";

struct LearnerConfig {
  // "exact" | "tabular_sf" | "tabular_dsf" | "sfdqn" | "dsfdqn" | "auto"
  std::string kind = "tabular_sf";
  ExactConfig exact;
  TabularSfConfig tabular_sf;
  TabularDsfConfig tabular_dsf;
  SfdqnConfig sfdqn;
  DsfdqnConfig dsfdqn;
  void Fields(FieldVisitor& v);
};

struct LearnerInfo {
  std::string kind;
  std::string help;
  bool distributional;  // its policies have quantiles (DGPI applies)
};
std::vector<LearnerInfo> ListLearners();

// What a learner of config.kind allocates when it is made for an
// environment of this spec, computed without allocating: its tables, its
// replay buffer, its networks with target copy, gradients and Adam moments.
// Not counted: activations of a minibatch and the policies a library
// gathers later (one network or table each). REQUIRES: config.kind is a
// known kind.
struct LearnerFootprint {
  double bytes = 0;
  std::string parts;  // e.g. "ψ networks 1.47 MiB (5 x 7.684e+04 floats),
                      // replay buffer 64.3 GiB (1e+09 transitions)"
};
LearnerFootprint EstimateLearnerFootprint(const LearnerConfig& config,
                                          const EnvSpec& spec);

// N, the quantiles per feature of the policies a learner of config.kind
// hands over (Policy::NumQuantiles): 0 for the SF kinds, the evaluation
// quantiles for the distributional ones; a policy file of the run is
// checked against it. REQUIRES: config.kind is a known kind.
int PolicyQuantiles(const LearnerConfig& config);

// The memory limit of MakeLearner when none is given: 8 GiB.
inline constexpr double kDefaultLearnerBytesLimit = 8.0 * (1 << 30);

// Every check of MakeLearner without making the learner (nothing is
// allocated): the kind, every field, the environment serving this kind,
// and the footprint within max_bytes.
Status ValidateLearner(const LearnerConfig& config, const EnvSpec& spec,
                       const TabularModel* model,
                       double max_bytes = kDefaultLearnerBytesLimit);

// Makes a learner of config.kind for an environment with this spec.
// `model` is the environment's tabular model (nullptr if it has none);
// `risk` is used for the target action and DGPI (must outlive the learner).
// Errors: unknown kind (lists the kinds), a tabular learner on a
// non-tabular environment, an invalid config value, a footprint above
// max_bytes (the message names the parts and their sizes).
StatusOr<std::unique_ptr<Learner>> MakeLearner(
    const LearnerConfig& config, const EnvSpec& spec, const TabularModel* model,
    const RiskOperator& risk, double max_bytes = kDefaultLearnerBytesLimit);

}  // namespace dsf

#endif  // DSF_AGENTS_LEARNERS_H_
