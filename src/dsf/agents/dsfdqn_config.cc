#include "dsf/agents/dsfdqn_config.h"

namespace dsf {

void DsfdqnConfig::Fields(FieldVisitor& v) {
  v.BeginSection("network", "quantile network (torso, cosine τ-embedding)");
  network.Fields(v);
  v.EndSection();
  train.Fields(v);
  v.Field("fractions", fractions,
          {.help = "training fractions: fixed (QR-DQN midpoints), sampled "
                   "(IQN, U(0,1) each update), proposed (FQF proposal net)",
           .choices = {"fixed", "sampled", "proposed"}});
  v.Field("loss", loss,
          {.help = "both: marginal + projected; marginal: per-feature "
                   "quantile loss; projected: J_Z on Dᵀw (docs/design.md §5.2)",
           .choices = {"both", "marginal", "projected"}});
  v.Field("num_quantiles", num_quantiles,
          {.help = "N, online fractions per update (paper: 32)",
           .min = 1.0,
           .max = 1024.0});
  v.Field("target_quantiles", target_quantiles,
          {.help = "M, target fractions per update (paper: 32)",
           .min = 1.0,
           .max = 1024.0});
  v.Field("eval_quantiles", eval_quantiles,
          {.help = "K, quantiles for acting and evaluation (paper: 32): "
                   "evaluation at the K fixed midpoints; IQN (sampled) acts "
                   "during training at K fresh U(0, 1) draws",
           .min = 1.0,
           .max = 1024.0});
  v.Field("kappa", kappa,
          {.help = "Huber threshold κ of the quantile loss (paper: 1); 0 = "
                   "pinball loss",
           .min = 0.0});
  v.Field("engine", engine,
          {.help = "native (the default): the update without libtorch on "
                   "preallocated buffers; torch: the same update with "
                   "libtorch networks and optimizer",
           .choices = {"torch", "native"}});
  v.Field("device", device,
          {.help = "cpu (the default), cuda or cuda:N: where the torch "
                   "engine trains and acts; cuda needs engine = torch and a "
                   "CUDA build of libtorch (docs/design.md §11); the native "
                   "engine is CPU only"});
  v.BeginSection("proposal",
                 "FQF fraction proposal net (fractions = \"proposed\")");
  proposal.Fields(v);
  v.EndSection();
}

}  // namespace dsf
