// The DSFDQN learner's config (agents/dsfdqn.h), without libtorch: the
// registry (agents/learners.h) and the run config include it. Its
// cross-field rules are ValidateDsfdqnConfig (agents/dsfdqn.h).
#ifndef DSF_AGENTS_DSFDQN_CONFIG_H_
#define DSF_AGENTS_DSFDQN_CONFIG_H_

#include <string>

#include "dsf/agents/deep_train_config.h"
#include "dsf/core/fields.h"
#include "dsf/nn/network_config.h"

namespace dsf {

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
  // "native" (the default): the update on preallocated float32 buffers
  // with direct sgemm calls (nn/native/dsf_engine.h, docs/design.md §5.2,
  // §10); "torch": the same update with libtorch networks, autograd and
  // torch::optim::Adam. Both run every fraction kind
  std::string engine = "native";
  // Where the torch engine's networks, optimizer state and minibatches
  // live: "cpu" (the default), "cuda" or "cuda:N" (a CUDA build of
  // libtorch, docs/design.md §9, §11). The native engine is CPU only.
  // Checked by CheckTorchDevice (agents/deep_training.h), not by the field
  // list: "cuda:N" is no fixed list of choices.
  std::string device = "cpu";
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_AGENTS_DSFDQN_CONFIG_H_
