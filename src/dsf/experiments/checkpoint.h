// Checkpoints of the outer loops (DESIGN.md §9): everything a killed run
// needs to continue from its last completed iteration and end as an
// uninterrupted run would.
//
//   <run dir>/checkpoint/state.json     OuterCheckpoint (written last)
//   <run dir>/checkpoint/policy_<i>.bin library member i (WritePolicy),
//                                       unless it can be solved again
//   <run dir>/checkpoint/learner_<k>.bin the learner's own state after
//                                       iteration k (Learner::SaveState:
//                                       the deep learners' replay buffer,
//                                       counters), if it has any
//   <run dir>/ccs.json                  {"vectors": [[...]], "weights":
//   [[...]]}
//
// Every file is replaced atomically, and a policy file is written once,
// before the state.json that first lists it; so a kill at any point leaves
// the previous state.json and every file it names intact. Random streams
// need no saved state: they are derived per iteration (outer_eval.h).
#ifndef DSF_EXPERIMENTS_CHECKPOINT_H_
#define DSF_EXPERIMENTS_CHECKPOINT_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "dsf/agents/learner.h"
#include "dsf/agents/policy.h"
#include "dsf/algorithms/gpi.h"
#include "dsf/algorithms/ols.h"
#include "dsf/algorithms/wcpi.h"
#include "dsf/core/status.h"

namespace dsf {

struct OuterCheckpoint {
  int iteration = 0;              // iterations completed
  int64_t total_steps = 0;        // training steps over those iterations
  double wall_seconds = 0;        // wall time spent in them (metrics only)
  std::optional<OlsState> ols;    // sfols, rdsfols
  std::optional<WcpiState> wcpi;  // wcpi, dgpi_wcpi
  // Range of φ seen in training (environments without a model; the OLS box).
  bool phi_seen = false;
  std::vector<double> phi_min, phi_max;  // [D]
  // Library members in order: file names inside checkpoint/, and the task w
  // each was trained for. A member of a learner that does not learn from
  // experience (exact) has no file (""): its policy is a pure function of
  // the model and w, so a resume solves it again (bit-identical) instead of
  // storing a dense table (57 MB per FourRoom policy).
  std::vector<std::string> policy_files;
  std::vector<std::vector<double>> policy_tasks;  // [P][D]
  // The learner's state file inside checkpoint/ ("" = the learner keeps no
  // state of its own). Written before state.json; the file of the previous
  // iteration is removed only after the new state.json is in place.
  std::string learner_file;
  // Sizes in bytes of the appended run files when the iteration completed:
  // a resumed run truncates them to these, dropping any partial iteration.
  int64_t eval_bytes = 0, metrics_bytes = 0, log_bytes = 0;
};

std::string CheckpointDir(const std::string& run_dir);

// Writes checkpoint/state.json atomically (creating checkpoint/).
Status WriteCheckpoint(const std::string& run_dir, const OuterCheckpoint& c);

// Reads checkpoint/state.json. NotFound (saying so) when the run directory
// holds no checkpoint; InvalidArgument for a malformed file.
StatusOr<OuterCheckpoint> ReadCheckpoint(const std::string& run_dir);

// A learner's state (Learner::SaveState) as a file, written atomically, and
// read back into a learner made from the same config. WriteLearnerFile
// writes nothing and returns false in *written when the state is empty.
Status WriteLearnerFile(const std::string& path, const Learner& learner,
                        bool* written);
Status ReadLearnerFile(const std::string& path, Learner& learner);

// One policy as a file, written atomically, and read back.
Status WritePolicyFile(const std::string& path, const Policy& policy);
StatusOr<std::unique_ptr<Policy>> ReadPolicyFile(const std::string& path);

// The library a checkpoint lists, in order (for a resumed run, `dsf
// transfer` and `dsf eval`): a member with a policy file is read from
// checkpoint/; one without (the exact learner's) is solved again for its
// task with `learner` (BeginTask + FinishTask: bit-identical, as the solve
// is a pure function of the model and w). Errors: an unreadable policy
// file, a member without a file while `learner` learns from experience
// (the checkpoint belongs to another config).
StatusOr<Library> RestoreLibrary(const std::string& run_dir,
                                 const OuterCheckpoint& checkpoint,
                                 Learner& learner);

// ccs.json text: the value vectors and the weight each was found for.
std::string CcsJson(const std::vector<std::vector<double>>& vectors,
                    const std::vector<std::vector<double>>& weights);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_CHECKPOINT_H_
