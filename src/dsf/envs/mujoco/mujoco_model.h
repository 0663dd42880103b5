// MuJoCo handles (docs/design.md §4.2): one immutable mjModel per model file,
// shared by every environment of the process; one mjData per environment;
// MuJoCo's warnings and errors turned into failures that carry its message.
#ifndef DSF_ENVS_MUJOCO_MUJOCO_MODEL_H_
#define DSF_ENVS_MUJOCO_MUJOCO_MODEL_H_

#include <mujoco/mujoco.h>

#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "dsf/core/status.h"

namespace dsf {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// The model in `file` (a name inside the models directory, e.g.
// "reacher.xml", or an absolute path), compiled once per process and shared
// (a weak cache: the model lives while an environment holds it). Errors
// carry MuJoCo's compiler message and the path.
StatusOr<std::shared_ptr<const mjModel>> LoadModel(const std::string& file);

// A model compiled from XML text (tests: tiny inline models). Not cached.
StatusOr<std::shared_ptr<const mjModel>> LoadModelFromXml(std::string_view xml);

// The models directory: $DSF_MODELS_DIR if set, else share/dsf/models
// beside the running binary's bin/ (an installed dsf, or the Python
// package's dsf/bin/dsf), else the source tree's models/ (fixed at build
// time).
std::string ModelsDir();

// A fresh mjData for the model, reset to the model's initial state.
MjDataPtr MakeData(const mjModel& model);

// OK unless MuJoCo raised a warning (instability, contact overflow, bad
// control, ...) in d since the last call; the error names the warning and
// the time. Clears the counters it reported.
Status TakeWarnings(mjData* d);

// The guarded physics calls every environment uses: a MuJoCo error (thrown
// by the handlers this file installs) or a warning raised during the call
// aborts with `who` (e.g. "hopper step") and MuJoCo's message — a broken
// simulation is an invariant failure, not a user error.
// mj_forward(m, d).
void ForwardOrDie(const mjModel& m, mjData* d, const char* who);
// Holds `control` [nu] in d->ctrl for frame_skip mj_step calls.
void StepFramesOrDie(const mjModel& m, mjData* d,
                     std::span<const double> control, int frame_skip,
                     const char* who);

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_MUJOCO_MODEL_H_
