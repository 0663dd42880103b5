// The SFDQN learner's config (agents/sfdqn.h), without libtorch: the
// registry (agents/learners.h) and the run config include it.
#ifndef DSF_AGENTS_SFDQN_CONFIG_H_
#define DSF_AGENTS_SFDQN_CONFIG_H_

#include <string>

#include "dsf/agents/deep_train_config.h"
#include "dsf/core/fields.h"
#include "dsf/nn/network_config.h"

namespace dsf {

// SFDQN (Barreto et al. 2017; docs/design.md §5.1): ψ network, vector TD target
// φ + γ(1 − terminated) ψ_target(s', a'), Huber loss per feature.
struct SfdqnConfig {
  SfNetworkConfig network;
  DeepTrainConfig train;
  double huber = 1.0;  // Huber threshold of the per-feature TD loss
  // "native" (the default): the update on preallocated buffers with direct
  // sgemm calls (nn/native/, docs/design.md §5.1, §10); "torch": the same
  // update with libtorch networks, autograd and torch::optim::Adam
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

#endif  // DSF_AGENTS_SFDQN_CONFIG_H_
