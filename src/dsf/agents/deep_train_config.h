// The training settings SFDQN and DSFDQN share (agents/deep_training.h),
// without libtorch: their configs (agents/sfdqn_config.h,
// agents/dsfdqn_config.h) hold one each.
#ifndef DSF_AGENTS_DEEP_TRAIN_CONFIG_H_
#define DSF_AGENTS_DEEP_TRAIN_CONFIG_H_

#include <cstdint>
#include <string>

#include "dsf/agents/replay_buffer.h"
#include "dsf/core/fields.h"

namespace dsf {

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

}  // namespace dsf

#endif  // DSF_AGENTS_DEEP_TRAIN_CONFIG_H_
