#include "dsf/agents/tabular_sf_config.h"

namespace dsf {

void TabularSfConfig::Fields(FieldVisitor& v) {
  v.Field("lr", lr,
          {.help = "base step size α of the ψ TD update (SFOLS reference: 0.3)",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
  v.Field("lr_power", lr_power,
          {.help = "step size decay: α_n = lr·(1+n)^(−lr_power), n = earlier "
                   "updates of (s,a); 0 = constant, (0.5,1] = Robbins-Monro",
           .min = 0.0,
           .max = 1.0});
  v.Field("init", init, {.help = "initial value of every ψ entry"});
  v.Field("target_action", target_action,
          {.help = "a' of the TD target: own = argmax_b ψ(s', b)ᵀw of this "
                   "policy; gpi = the GPI action at s' over the library and "
                   "this policy, bootstrapping from this policy's ψ(s', a') "
                   "(SFOLS reference: gpi)",
           .choices = {"own", "gpi"}});
  v.Field("update_library", update_library,
          {.help = "when the GPI action of a step came from an earlier "
                   "policy of the library, update that policy's ψ(s, a) "
                   "too, with the same transition under its own task's "
                   "target and step size lr (SFOLS reference: true; needs "
                   "lr_power = 0)"});
  v.Field("warm_start", warm_start,
          {.help = "the new policy's ψ at the start of a task: none = init "
                   "everywhere; gpi = each state's ψ(s, ·) copied from the "
                   "library member with the highest max_b ψ_i(s, b)ᵀw, so "
                   "the first greedy policy is the library's GPI policy "
                   "(the SFOLS reference copies the whole member whose CCS "
                   "vector is best at w)",
           .choices = {"none", "gpi"}});
  v.BeginSection("replay",
                 "replayed updates from past transitions (SFOLS reference: "
                 "5 per step, prioritized)");
  replay.Fields(v);
  v.EndSection();
}

}  // namespace dsf
