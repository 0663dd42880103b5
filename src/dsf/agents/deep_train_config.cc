#include "dsf/agents/deep_train_config.h"

namespace dsf {

void DeepTrainConfig::Fields(FieldVisitor& v) {
  v.Field("lr", lr,
          {.help = "Adam step size of the network (SFOLS reference: 1e-3)",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("lr_decay_updates", lr_decay_updates,
          {.help = "updates of each task over which the step size falls "
                   "linearly from lr to lr_end (then stays there); 0 = a "
                   "constant lr",
           .min = 0.0});
  v.Field("lr_end", lr_end,
          {.help = "step size after lr_decay_updates updates of a task",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("batch_size", batch_size,
          {.help = "transitions per gradient update (SFOLS reference: 256)",
           .min = 1.0,
           .max = 65536.0});
  v.Field("learning_starts", learning_starts,
          {.help = "transitions in the replay buffer before the first update",
           .min = 1.0});
  v.Field("updates_per_step", updates_per_step,
          {.help = "gradient updates per update round, one round every "
                   "update_every environment steps (SFOLS: 1)",
           .min = 0.0,
           .max = 64.0});
  v.Field("update_every", update_every,
          {.help = "environment steps between update rounds (SFOLS: 1; "
                   "DQN on Atari: 4); counted by the replay buffer's ring "
                   "position, so make the capacity a multiple of it for an "
                   "exact period after the buffer wraps",
           .min = 1.0,
           .max = 1000000.0});
  v.Field("target_update", target_update,
          {.help = "hard: copy the online network every target_every "
                   "updates; polyak: θ' ← (1−polyak)θ' + polyak·θ each update",
           .choices = {"hard", "polyak"}});
  v.Field(
      "target_every", target_every,
      {.help = "updates between hard target copies (SFOLS: 500)", .min = 1.0});
  v.Field("polyak", polyak,
          {.help = "Polyak averaging rate of the target network",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
  v.Field(
      "grad_clip", grad_clip,
      {.help = "largest L2 norm of the gradient; 0 = no clipping", .min = 0.0});
  v.Field("target_action", target_action,
          {.help = "own: a' from this policy's online network (Algorithm 1, "
                   "line 15); gpi: the (D)GPI action over the library (SFOLS)",
           .choices = {"own", "gpi"}});
  v.Field("seed", seed,
          {.help = "seed of the network initialisation (mixed with the task "
                   "index); minibatches use the run's random stream",
           .min = 0.0});
  v.BeginSection("replay", "replay buffer shared by every policy");
  replay.Fields(v);
  v.EndSection();
}

}  // namespace dsf
