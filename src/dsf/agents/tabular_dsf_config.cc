#include "dsf/agents/tabular_dsf_config.h"

namespace dsf {

void TabularDsfConfig::Fields(FieldVisitor& v) {
  v.Field("num_quantiles", num_quantiles,
          {.help = "N quantiles per feature and (s,a), at fixed fractions "
                   "(2k+1)/2N; also the target count M",
           .min = 1.0,
           .max = 1024.0});
  v.Field("lr", lr,
          {.help = "base step size α of the quantile regression step, in "
                   "feature units per unit gradient",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("lr_power", lr_power,
          {.help = "step size decay: α_n = lr·(1+n)^(−lr_power), n = earlier "
                   "updates of (s,a)",
           .min = 0.0,
           .max = 1.0});
  v.Field("kappa", kappa,
          {.help = "Huber threshold κ of the quantile loss (paper: 1); 0 = "
                   "exact quantile (pinball) loss",
           .min = 0.0});
  v.Field("loss", loss,
          {.help = "marginal: per-feature quantile loss; projected: the "
                   "paper's J_Z on Dᵀw; both: their sum (docs/design.md §5.2)",
           .choices = {"marginal", "projected", "both"}});
  v.Field("init", init, {.help = "initial value of every quantile"});
  v.Field("target_action", target_action,
          {.help = "a' of the target: own = argmax_b φ[D(s', b)ᵀw] of this "
                   "policy; gpi = the DGPI action at s' over the library "
                   "(its members at their own quantiles) and this policy, "
                   "bootstrapping from this policy's D(s', a') (as SFOLS's "
                   "gpi target)",
           .choices = {"own", "gpi"}});
  v.Field("update_library", update_library,
          {.help = "when the DGPI action of a step came from an earlier "
                   "policy of the library, update that policy's D(s, a) "
                   "too, with the same transition under its own task's "
                   "target and step size lr (as tabular_sf's; needs "
                   "lr_power = 0)"});
  v.Field("warm_start", warm_start,
          {.help = "the new policy's quantiles at the start of a task: none "
                   "= init everywhere; gpi = each state's D(s, ·) copied "
                   "from the library member with the highest max_b "
                   "φ[D_i(s, b)ᵀw], so the first greedy policy is the "
                   "library's DGPI policy",
           .choices = {"none", "gpi"}});
  v.BeginSection("replay",
                 "replayed updates from past transitions, prioritized by "
                 "the mean TD error |δᵀw| (as tabular_sf's)");
  replay.Fields(v);
  v.EndSection();
}

}  // namespace dsf
