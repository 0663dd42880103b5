#include "dsf/nn/network_config.h"

namespace dsf {

void SfNetworkConfig::Fields(FieldVisitor& v) {
  v.Field("hidden", hidden,
          {.help = "H, width of each hidden layer (SFOLS Reacher: 256)",
           .min = 1,
           .max = 65536});
  v.Field(
      "hidden_layers", hidden_layers,
      {.help = "number of ReLU hidden layers of width H", .min = 1, .max = 16});
}

void DsfNetworkConfig::Fields(FieldVisitor& v) {
  v.Field("hidden", hidden,
          {.help = "H, width of the torso, τ-embedding and hidden layer "
                   "(SFOLS Reacher: 256)",
           .min = 1,
           .max = 65536});
  v.Field("num_cosines", num_cosines,
          {.help = "n_cos, τ-embedding cos(π i τ) for i = 1..n_cos (IQN: 64)",
           .min = 1,
           .max = 4096});
}

void FractionProposalConfig::Fields(FieldVisitor& v) {
  v.Field("hidden", hidden,
          {.help = "width of the proposal net's two hidden layers "
                   "(docs/design.md §5.2: 128)",
           .min = 1,
           .max = 65536});
  v.Field("num_fractions", num_fractions,
          {.help = "N, fractions proposed per state", .min = 1, .max = 4096});
  v.Field("lr", lr,
          {.help = "Adam step size of the proposal net (FQF: 1e-5)",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
  v.Field("entropy_coef", entropy_coef,
          {.help = "weight of the softmax entropy bonus in the fraction "
                   "loss; 0 turns it off",
           .min = 0.0});
}

}  // namespace dsf
