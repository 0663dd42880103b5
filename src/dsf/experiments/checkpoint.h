// Checkpoints of the outer loops (docs/design.md §9): everything a killed run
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
//
// Verification (state.json version 2): state.json records the CRC-32C of
// every policy and learner file it names and of its own text, and the
// resolved config the run started with. Reading refuses a file whose bytes
// changed (a flipped bit, a cut file), a policy whose shape does not fit
// the environment, and (ResumeRun) a config.toml edited since. Version 1
// files, written before checksums, are still read, unverified.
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
#include "dsf/envs/environment.h"
#include "dsf/experiments/config/run_config.h"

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
  // CRC-32C (8 hex digits) of each policy file (parallel to policy_files;
  // "" where there is no file) and of the learner file; empty in a
  // version 1 checkpoint, which has none.
  std::vector<std::string> policy_checksums;
  std::string learner_checksum;
  // The resolved config as TOML (WriteToml of every key) when the run
  // started (covered by state.json's own checksum); "" in version 1.
  std::string config;
  // The loop had no task left and summary.json was written: resuming
  // changes nothing. expected_return: of the last completed iteration.
  bool finished = false;
  double expected_return = 0;
  int version = 0;  // as read (ReadCheckpoint); written: the current one
};

std::string CheckpointDir(const std::string& run_dir);

// Writes checkpoint/state.json atomically (creating checkpoint/).
Status WriteCheckpoint(const std::string& run_dir, const OuterCheckpoint& c);

// Reads checkpoint/state.json. NotFound (saying so) when the run directory
// holds no checkpoint; InvalidArgument for a malformed file.
StatusOr<OuterCheckpoint> ReadCheckpoint(const std::string& run_dir);

// A learner's state (Learner::SaveState) as a file, written atomically, and
// read back into a learner made from the same config. WriteLearnerFile
// writes nothing and returns false in *written when the state is empty;
// *checksum gets the CRC-32C of the bytes written. ReadLearnerFile refuses
// a file whose CRC-32C is not `checksum` ("" = unverified, version 1).
Status WriteLearnerFile(const std::string& path, const Learner& learner,
                        bool* written, std::string* checksum);
Status ReadLearnerFile(const std::string& path, Learner& learner,
                       const std::string& checksum);

// One policy as a file, written atomically (its CRC-32C into *checksum),
// and read back, refused when its CRC-32C is not `checksum` ("" =
// unverified).
Status WritePolicyFile(const std::string& path, const Policy& policy,
                       std::string* checksum);
StatusOr<std::unique_ptr<Policy>> ReadPolicyFile(const std::string& path,
                                                 const std::string& checksum);

// The bytes of a checkpoint file, refused (InvalidArgument, naming the file
// and both checksums) when its CRC-32C is not `checksum` ("" = any).
StatusOr<std::string> ReadVerifiedFile(const std::string& path,
                                       const std::string& checksum);

// Whether the run's config (resolved, as loaded from config_path) is the
// one the checkpoint recorded when the run started; a key the recorded
// config lacks counts at its default (a setting added to dsf since).
// Errors: FailedPrecondition naming every changed key with both values, or
// a recorded key this dsf does not know. A version 1 checkpoint records no
// config and passes.
Status CheckConfigUnchanged(const std::string& config_path,
                            const OuterCheckpoint& checkpoint,
                            const RunConfig& resolved);

// Whether a policy read from a file fits the environment and the run's
// learner: its actions, features and, where it has them, states and
// observation length; its quantiles per feature against num_quantiles
// (PolicyQuantiles of the run's learner config: 0 for SF learners).
Status CheckPolicyFits(const Policy& policy, const EnvSpec& spec,
                       int num_quantiles, const std::string& what);

// The library a checkpoint lists, in order (for a resumed run, `dsf
// transfer` and `dsf eval`): a member with a policy file is read from
// checkpoint/ and verified (checksum, CheckPolicyFits against `spec` and
// num_quantiles); one
// without (the exact learner's) is solved again for its task with
// `learner` (BeginTask + FinishTask: bit-identical, as the solve is a pure
// function of the model and w). Errors: an unreadable, changed or unfitting
// policy file, a member without a file while `learner` learns from
// experience (the checkpoint belongs to another config).
StatusOr<Library> RestoreLibrary(const std::string& run_dir,
                                 const OuterCheckpoint& checkpoint,
                                 Learner& learner, const EnvSpec& spec,
                                 int num_quantiles);

// ccs.json text: the value vectors and the weight each was found for.
std::string CcsJson(const std::vector<std::vector<double>>& vectors,
                    const std::vector<std::vector<double>>& weights);

}  // namespace dsf

#endif  // DSF_EXPERIMENTS_CHECKPOINT_H_
