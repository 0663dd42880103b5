// Config structs of the deep learners' networks (nn/networks.h), without
// libtorch: the learner registry (agents/learners.h) and everything that
// reads or writes a run config include this header, not networks.h, so
// that only the translation units that build or run a network parse the
// libtorch headers.
#ifndef DSF_NN_NETWORK_CONFIG_H_
#define DSF_NN_NETWORK_CONFIG_H_

#include "dsf/core/fields.h"

namespace dsf {

// SfNetwork: MLP(obs → H → ... → H → A·D), SFDQN (Barreto et al. 2017).
struct SfNetworkConfig {
  int hidden = 256;       // H, width of every hidden layer (SFOLS Reacher)
  int hidden_layers = 2;  // number of ReLU hidden layers of width H
  void Fields(FieldVisitor& v);
};

// DsfNetwork: IQN-style quantile network over τ, DSFDQN (docs/design.md §5.2).
struct DsfNetworkConfig {
  int hidden = 256;      // H, torso, embedding and hidden layer width
  int num_cosines = 64;  // n_cos, cos(π i τ) for i = 1..n_cos (IQN)
  void Fields(FieldVisitor& v);
};

// FractionProposalNet: the FQF fraction proposal (Yang et al. 2019;
// docs/design.md §5.2).
struct FractionProposalConfig {
  int hidden = 128;  // width of its two hidden layers (docs/design.md §5.2)
  int num_fractions = 32;     // N, fractions proposed per state
  double lr = 1e-5;           // its own Adam step size (FQF paper)
  double entropy_coef = 0.0;  // weight of the entropy bonus; 0 turns it off
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_NN_NETWORK_CONFIG_H_
