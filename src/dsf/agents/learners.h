// The learner registry: config structs of every learner kind and the one
// factory that makes a learner from a config (docs/design.md §5.0).
//
// Kinds: "exact" (value iteration on a tabular model: the ground truth),
// "tabular_sf" (Q-learning on ψ), "tabular_dsf" (per-feature quantile
// regression on a table of N×D quantiles per (s, a)), "sfdqn" and "dsfdqn"
// (the deep learners, libtorch; any environment through its float
// observation).
#ifndef DSF_AGENTS_LEARNERS_H_
#define DSF_AGENTS_LEARNERS_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "dsf/agents/learner.h"
#include "dsf/agents/replay_buffer.h"
#include "dsf/core/fields.h"
#include "dsf/core/status.h"
#include "dsf/envs/environment.h"
#include "dsf/nn/network_config.h"

namespace dsf {

class RiskOperator;
struct TabularModel;

// Tabular SF (Barreto et al. 2017): ψ(s,a) ← ψ(s,a) + α_n [φ + γ(1−term)
// ψ(s', a') − ψ(s,a)], a' = argmax_b ψ(s', b)ᵀw.
struct TabularSfConfig {
  // α_n = lr · (1 + n)^(−lr_power), n = earlier updates of this (s, a).
  double lr = 0.3;        // base step size α (SFOLS reference uses 0.3)
  double lr_power = 0.0;  // 0: constant α; in (0.5, 1]: Robbins-Monro decay
  double init = 0.0;      // initial value of every ψ entry
  void Fields(FieldVisitor& v);
};

// Tabular DSF: per (s, a) N quantiles × D features, trained by quantile
// regression on the distributional Bellman target φ + γ D(s', a').
struct TabularDsfConfig {
  int num_quantiles = 32;         // N (= M, target quantiles)
  double lr = 0.3;                // base step size α
  double lr_power = 0.0;          // α_n = lr · (1 + n)^(−lr_power)
  double kappa = 0.0;             // Huber threshold κ; 0 = exact quantile loss
  std::string loss = "marginal";  // "marginal" | "projected" | "both"
  double init = 0.0;              // initial value of every quantile
  void Fields(FieldVisitor& v);
};

// The exact learner has no hyper-parameters beyond its DP tolerance.
struct ExactConfig {
  double tol = 1e-10;  // value iteration stops when max-norm change < tol
  void Fields(FieldVisitor& v);
};

// What SFDQN and DSFDQN share: optimisation, target network, replay and
// the update schedule. Defaults: the SFOLS reference on Reacher (docs/design.md
// §5.2).
struct DeepTrainConfig {
  double lr = 1e-3;  // Adam step size of the ψ / quantile network
  // Within each task the step size falls linearly from lr to lr_end over
  // the first lr_decay_updates updates, then stays at lr_end; 0 = constant.
  int64_t lr_decay_updates = 0;
  double lr_end = 1e-4;
  int batch_size = 256;           // transitions per update
  int64_t learning_starts = 256;  // no update before this many transitions
  int updates_per_step = 1;       // gradient updates per update round
  // an update round after every update_every-th stored transition (counted
  // by the replay ring position, so a resumed run keeps the same schedule)
  int update_every = 1;
  std::string target_update = "hard";  // "hard" copy | "polyak" averaging
  int64_t target_every = 500;          // hard: updates between copies
  double polyak = 0.005;   // polyak: θ' ← (1 − polyak) θ' + polyak θ
  double grad_clip = 0.0;  // max gradient L2 norm; 0 = no clipping
  // "own": a' = argmax of this policy's online network (Algorithm 1, line
  // 15); "gpi": the (D)GPI action over the library plus this policy (SFOLS).
  std::string target_action = "own";
  int64_t seed = 0;     // network initialisation and minibatches
  ReplayConfig replay;  // one buffer, shared by the whole library
  void Fields(FieldVisitor& v);
};

// SFDQN (Barreto et al. 2017; docs/design.md §5.1): ψ network, vector TD target
// φ + γ(1 − terminated) ψ_target(s', a'), Huber loss per feature.
struct SfdqnConfig {
  SfNetworkConfig network;
  DeepTrainConfig train;
  double huber = 1.0;  // Huber threshold of the per-feature TD loss
  void Fields(FieldVisitor& v);
};

// DSFDQN (Algorithm 1; docs/design.md §5.2).
struct DsfdqnConfig {
  DsfNetworkConfig network;
  DeepTrainConfig train;
  std::string fractions = "sampled";  // "fixed" | "sampled" | "proposed"
  std::string loss = "both";          // "both" | "marginal" | "projected"
  int num_quantiles = 32;             // N, online fractions per update
  int target_quantiles = 32;          // M, target fractions per update
  // K: evaluation (and acting, except IQN) at the K fixed midpoints; IQN
  // (sampled) acts during training at K fresh sorted U(0, 1) draws; FQF
  // (proposed) is evaluated at its proposal's N fractions, so K must be N
  int eval_quantiles = 32;
  double kappa = 1.0;               // Huber threshold κ of the quantile loss
  FractionProposalConfig proposal;  // "proposed" only; N is num_quantiles
  void Fields(FieldVisitor& v);
};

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
