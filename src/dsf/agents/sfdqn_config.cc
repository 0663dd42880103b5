#include "dsf/agents/sfdqn_config.h"

namespace dsf {

void SfdqnConfig::Fields(FieldVisitor& v) {
  v.BeginSection("network", "ψ network MLP(obs → H → ... → A·D)");
  network.Fields(v);
  v.EndSection();
  train.Fields(v);
  v.Field("huber", huber,
          {.help = "Huber threshold of the per-feature TD loss; 0 = squared "
                   "error",
           .min = 0.0});
  v.Field("engine", engine,
          {.help = "native (the default): the update without libtorch on "
                   "preallocated buffers, about 10x faster at the main job's "
                   "sizes; torch: the same update with libtorch networks "
                   "and optimizer",
           .choices = {"torch", "native"}});
  v.Field("device", device,
          {.help = "cpu (the default), cuda or cuda:N: where the torch "
                   "engine trains and acts; cuda needs engine = torch and a "
                   "CUDA build of libtorch (docs/design.md §11); the native "
                   "engine is CPU only"});
}

}  // namespace dsf
