// MujocoEnv: the part every MuJoCo environment shares (docs/design.md §4.2).
//
// An environment is a model file, a discrete action grid and four things of
// its own: the reset state, the features φ, the termination rule and the
// observation. The base does the rest, identically for every environment:
//
// Reset(rng, out): the episode's generator is rng.Split() (one draw from
// rng); mj_resetData; ResetState (by default Gymnasium's noise: qpos =
// qpos0 + U(±reset_noise) per entry, then qvel = U(±reset_noise) per entry);
// mj_forward; the observation; φ = 0 and both flags false.
//
// Step(action, out): REQUIRES (checked) an episode that has not ended and
// 0 <= action < num_actions. The positions before the step are kept
// (qpos_before()), the action's control vector is held in ctrl for
// frame_skip mj_step calls, then φ = Features(...) of the state after the
// step, the observation, terminated = Terminated() and truncated =
// !terminated && this is step max_steps. A MuJoCo error or warning aborts
// with MuJoCo's message. Step does not allocate once out's vectors have
// their sizes.
//
// A subclass passes its constants as a MujocoEnvDef, loads its parts with
// LoadParts in its Make and implements the hooks below.
#ifndef DSF_ENVS_MUJOCO_MUJOCO_ENV_H_
#define DSF_ENVS_MUJOCO_MUJOCO_ENV_H_

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dsf/core/rng.h"
#include "dsf/core/status.h"
#include "dsf/envs/action_discretizer.h"
#include "dsf/envs/environment.h"
#include "dsf/envs/mujoco/mujoco_model.h"

namespace dsf {

// The constants of one MuJoCo environment.
struct MujocoEnvDef {
  const char* who = "";   // prefixes its errors and aborts: "hopper step"
  const char* file = "";  // its model file in ModelsDir(): "hopper.xml"
  // the layout the environment reads (LoadParts checks the model has it)
  int nq = 0;
  int nv = 0;
  int nu = 0;
  const char* layout = "";    // that layout in words, for the error
  const char* actuator = "";  // what one actuator is, for the levels error
  int frame_skip = 1;         // mj_step calls per Step
  int obs_dim = 0;
  int feature_dim = 0;
  int max_steps = 0;
  double gamma = 0.99;
  double reset_noise = 0.0;  // the default ResetState's noise scale
};

class MujocoEnv : public Environment {
 public:
  const EnvSpec& Spec() const final { return spec_; }
  void Reset(Rng& rng, TimeStep* out) final;
  void Step(int action, TimeStep* out) final;
  // The control vector of an action: actions().Control(action).
  std::span<const double> ControlOf(int action) const final {
    return actions_.Control(action);
  }

  const ActionDiscretizer& actions() const { return actions_; }
  // The simulation state (tests and tools read qpos and qvel here).
  const mjModel& model() const { return *model_; }
  const mjData& data() const { return *data_; }
  // Seconds per step: frame_skip · timestep.
  double dt() const { return dt_; }

 protected:
  // What a subclass's Make loads: the shared model and the action grid.
  struct Parts {
    std::shared_ptr<const mjModel> model;
    ActionDiscretizer actions;
  };
  // Loads def.file (LoadModel), checks it has def's nq, nv and nu, and
  // builds ActionDiscretizer::Grid(nu, levels). Errors: levels < 2 (or too
  // many actions), the file missing or invalid, another layout.
  static StatusOr<Parts> LoadParts(const MujocoEnvDef& def, int levels);

  // `name` becomes Spec().name.
  MujocoEnv(const MujocoEnvDef& def, std::string name, Parts parts);

  // Sets the episode's start state in d (after mj_resetData, before
  // mj_forward), drawing from the episode's generator rng. The default is
  // Gymnasium's uniform noise of def.reset_noise (see above).
  virtual void ResetState(Rng& rng, mjData* d);
  // Writes φ(s, a, s') [feature_dim] of the step just simulated: s is
  // qpos_before() (positions only), s' is data(), control the action's
  // control vector.
  virtual void Features(std::span<const double> control,
                        std::span<double> phi) = 0;
  // Whether the state after the step (data()) is terminal; called after
  // Features. The default: never.
  virtual bool Terminated() const { return false; }
  // Writes the observation [obs_dim] of data().
  virtual void WriteObservation(std::span<float> x) const = 0;

  const MujocoEnvDef& def() const { return def_; }
  // qpos at the start of the step being taken [nq].
  std::span<const double> qpos_before() const { return qpos_before_; }
  // For hooks that must compute derived quantities (mj_kinematics).
  mjData* mutable_data() { return data_.get(); }

 private:
  void Observe(TimeStep* out) const;

  MujocoEnvDef def_;
  std::string reset_who_;  // "<who> reset", "<who> step": MuJoCo's aborts
  std::string step_who_;
  std::shared_ptr<const mjModel> model_;
  MjDataPtr data_;
  ActionDiscretizer actions_;
  EnvSpec spec_;
  double dt_ = 0.0;
  std::vector<double> qpos_before_;  // [nq]
  Rng rng_{0};        // the episode's generator, from Reset's rng
  int steps_ = 0;     // steps taken in this episode
  bool ended_ = true;  // no episode, or it has terminated or truncated
};

}  // namespace dsf

#endif  // DSF_ENVS_MUJOCO_MUJOCO_ENV_H_
