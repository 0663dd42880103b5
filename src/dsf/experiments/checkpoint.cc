#include "dsf/experiments/checkpoint.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dsf/agents/policy_io.h"
#include "dsf/core/crc32c.h"
#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// 2: checksums of every file and of state.json itself, the config, the
// finished flag. 1 (read, unverified): none of those.
constexpr int kStateVersion = 2;

// JSON has no inf or nan (a queued simplex corner may have priority +inf):
// those are written as the strings "inf", "-inf", "nan". Finite numbers
// round-trip exactly (nlohmann writes 17 significant digits).
json Number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}
json Numbers(const std::vector<double>& xs) {
  json a = json::array();
  for (double x : xs) a.push_back(Number(x));
  return a;
}
json Matrix(const std::vector<std::vector<double>>& rows) {
  json a = json::array();
  for (const auto& row : rows) a.push_back(Numbers(row));
  return a;
}

double ToNumber(const json& j) {
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
    throw json::type_error::create(302, "not a number: " + s, nullptr);
  }
  return j.get<double>();
}
std::vector<double> ToNumbers(const json& j) {
  std::vector<double> xs;
  for (const json& x : j) xs.push_back(ToNumber(x));
  return xs;
}
std::vector<std::vector<double>> ToMatrix(const json& j) {
  std::vector<std::vector<double>> rows;
  for (const json& row : j) rows.push_back(ToNumbers(row));
  return rows;
}

json Optional(const std::optional<std::vector<double>>& w) {
  return w ? Numbers(*w) : json(nullptr);
}
std::optional<std::vector<double>> ToOptional(const json& j) {
  if (j.is_null()) return std::nullopt;
  return ToNumbers(j);
}

json OlsJson(const OlsState& s) {
  json queue = json::array();
  for (const QueuedWeight& q : s.queue) {
    queue.push_back({{"w", Numbers(q.w)}, {"priority", Number(q.priority)}});
  }
  return {{"iteration", s.iteration},
          {"vectors", Matrix(s.vectors)},
          {"weights", Matrix(s.weights)},
          {"visited", Matrix(s.visited)},
          {"visited_values", Numbers(s.visited_values)},
          {"queue", queue},
          {"pending", Optional(s.pending)}};
}

OlsState ToOls(const json& j) {
  OlsState s;
  s.iteration = j.at("iteration").get<int>();
  s.vectors = ToMatrix(j.at("vectors"));
  s.weights = ToMatrix(j.at("weights"));
  s.visited = ToMatrix(j.at("visited"));
  s.visited_values = ToNumbers(j.at("visited_values"));
  for (const json& q : j.at("queue")) {
    s.queue.push_back({ToNumbers(q.at("w")), ToNumber(q.at("priority"))});
  }
  s.pending = ToOptional(j.at("pending"));
  return s;
}

json WcpiJson(const WcpiState& s) {
  return {{"iteration", s.iteration},
          {"vectors", Matrix(s.vectors)},
          {"weights", Matrix(s.weights)},
          {"worst_case_values", Numbers(s.worst_case_values)},
          {"done", s.done},
          {"pending", Optional(s.pending)}};
}

WcpiState ToWcpi(const json& j) {
  WcpiState s;
  s.iteration = j.at("iteration").get<int>();
  s.vectors = ToMatrix(j.at("vectors"));
  s.weights = ToMatrix(j.at("weights"));
  s.worst_case_values = ToNumbers(j.at("worst_case_values"));
  s.done = j.at("done").get<bool>();
  s.pending = ToOptional(j.at("pending"));
  return s;
}

// A checkpoint file whose bytes are not those dsf wrote.
Status ChecksumMismatch(const std::string& path, const std::string& of,
                        const std::string& actual, const std::string& recorded) {
  return Status::InvalidArgument(
      path + ": checksum mismatch (CRC-32C of " + of + " " + actual + ", " +
      recorded +
      "): the file was changed or damaged after dsf wrote it; restore it, or "
      "start the run again with --overwrite");
}

}  // namespace

std::string CheckpointDir(const std::string& run_dir) {
  return (fs::path(run_dir) / "checkpoint").string();
}

Status WriteCheckpoint(const std::string& run_dir, const OuterCheckpoint& c) {
  const std::string dir = CheckpointDir(run_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) {
    return Status::IoError("cannot create '" + dir + "': " + ec.message());
  }
  json state = {{"version", kStateVersion},
                {"iteration", c.iteration},
                {"total_steps", c.total_steps},
                {"wall_seconds", c.wall_seconds},
                {"rng", "derived per iteration from seed (no saved state)"},
                {"phi_seen", c.phi_seen},
                {"phi_min", Numbers(c.phi_min)},
                {"phi_max", Numbers(c.phi_max)},
                {"policy_files", c.policy_files},
                {"policy_tasks", c.policy_tasks},
                {"learner_file", c.learner_file},
                {"policy_checksums", c.policy_checksums},
                {"learner_checksum", c.learner_checksum},
                {"config", c.config},
                {"finished", c.finished},
                {"expected_return", Number(c.expected_return)},
                {"file_bytes",
                 {{"eval.csv", c.eval_bytes},
                  {"metrics.csv", c.metrics_bytes},
                  {"log.txt", c.log_bytes}}}};
  if (c.ols) state["ols"] = OlsJson(*c.ols);
  if (c.wcpi) state["wcpi"] = WcpiJson(*c.wcpi);
  // its own checksum, over the text of everything else
  state["checksum"] = Crc32cHex(state.dump(1));
  return WriteFileAtomic(dir + "/state.json", state.dump(1) + "\n");
}

StatusOr<OuterCheckpoint> ReadCheckpoint(const std::string& run_dir) {
  const std::string path = CheckpointDir(run_dir) + "/state.json";
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return Status::NotFound("'" + run_dir +
                            "' holds no checkpoint (checkpoint/state.json); "
                            "--resume continues an outer-loop run "
                            "(algorithm sfols, rdsfols, wcpi or dgpi_wcpi) "
                            "from its run directory");
  }
  DSF_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  OuterCheckpoint c;
  try {
    json state = json::parse(text);
    c.version = state.at("version").get<int>();
    if (c.version != 1 && c.version != kStateVersion) {
      return Status::InvalidArgument(
          path + ": unsupported checkpoint version " +
          state.at("version").dump() + " (this dsf reads versions 1 and " +
          std::to_string(kStateVersion) + "); use the dsf that wrote it");
    }
    if (c.version >= 2) {
      const std::string recorded = state.at("checksum").get<std::string>();
      state.erase("checksum");
      const std::string actual = Crc32cHex(state.dump(1));
      if (actual != recorded) {
        return ChecksumMismatch(path, "its contents", actual,
                                "recorded " + recorded);
      }
    }
    c.iteration = state.at("iteration").get<int>();
    c.total_steps = state.at("total_steps").get<int64_t>();
    c.wall_seconds = state.at("wall_seconds").get<double>();
    c.phi_seen = state.at("phi_seen").get<bool>();
    c.phi_min = ToNumbers(state.at("phi_min"));
    c.phi_max = ToNumbers(state.at("phi_max"));
    c.policy_files = state.at("policy_files").get<std::vector<std::string>>();
    c.policy_tasks =
        state.at("policy_tasks").get<std::vector<std::vector<double>>>();
    if (c.policy_tasks.size() != c.policy_files.size()) {
      return Status::InvalidArgument(
          path + ": malformed checkpoint: " +
          std::to_string(c.policy_files.size()) + " policy files but " +
          std::to_string(c.policy_tasks.size()) + " policy tasks");
    }
    // absent in checkpoints of learners that keep no state
    if (state.contains("learner_file")) {
      c.learner_file = state.at("learner_file").get<std::string>();
    }
    const json& bytes = state.at("file_bytes");
    c.eval_bytes = bytes.at("eval.csv").get<int64_t>();
    c.metrics_bytes = bytes.at("metrics.csv").get<int64_t>();
    c.log_bytes = bytes.at("log.txt").get<int64_t>();
    if (state.contains("ols")) c.ols = ToOls(state.at("ols"));
    if (state.contains("wcpi")) c.wcpi = ToWcpi(state.at("wcpi"));
    if (c.version >= 2) {
      c.policy_checksums =
          state.at("policy_checksums").get<std::vector<std::string>>();
      c.learner_checksum = state.at("learner_checksum").get<std::string>();
      c.config = state.at("config").get<std::string>();
      c.finished = state.at("finished").get<bool>();
      c.expected_return = ToNumber(state.at("expected_return"));
      if (c.policy_checksums.size() != c.policy_files.size()) {
        return Status::InvalidArgument(
            path + ": malformed checkpoint: " +
            std::to_string(c.policy_files.size()) + " policy files but " +
            std::to_string(c.policy_checksums.size()) + " checksums");
      }
    } else {
      c.policy_checksums.assign(c.policy_files.size(), "");
    }
  } catch (const json::exception& e) {
    return Status::InvalidArgument(path +
                                   ": malformed checkpoint: " + e.what());
  }
  return c;
}

StatusOr<std::string> ReadVerifiedFile(const std::string& path,
                                       const std::string& checksum) {
  DSF_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  if (checksum.empty()) return bytes;
  const std::string actual = Crc32cHex(bytes);
  if (actual != checksum) {
    return ChecksumMismatch(path, "its " + std::to_string(bytes.size()) + " bytes",
                            actual, "state.json records " + checksum);
  }
  return bytes;
}

Status WriteLearnerFile(const std::string& path, const Learner& learner,
                        bool* written, std::string* checksum) {
  std::ostringstream bytes(std::ios::binary);
  DSF_RETURN_IF_ERROR(learner.SaveState(bytes).WithContext(path));
  *written = !bytes.str().empty();
  checksum->clear();
  if (!*written) return Status::Ok();
  *checksum = Crc32cHex(bytes.str());
  return WriteFileAtomic(path, bytes.str());
}

Status ReadLearnerFile(const std::string& path, Learner& learner,
                       const std::string& checksum) {
  DSF_ASSIGN_OR_RETURN(std::string bytes, ReadVerifiedFile(path, checksum));
  std::istringstream in(bytes, std::ios::binary);
  return learner.RestoreState(in).WithContext(path);
}

Status WritePolicyFile(const std::string& path, const Policy& policy,
                       std::string* checksum) {
  std::ostringstream bytes(std::ios::binary);
  DSF_RETURN_IF_ERROR(WritePolicy(policy, bytes).WithContext(path));
  *checksum = Crc32cHex(bytes.str());
  return WriteFileAtomic(path, bytes.str());
}

StatusOr<std::unique_ptr<Policy>> ReadPolicyFile(const std::string& path,
                                                 const std::string& checksum) {
  DSF_ASSIGN_OR_RETURN(std::string bytes, ReadVerifiedFile(path, checksum));
  std::istringstream in(bytes, std::ios::binary);
  auto policy = ReadPolicy(in);
  if (!policy.ok()) return policy.status().WithContext(path);
  return std::move(policy).value();
}

Status CheckConfigUnchanged(const std::string& config_path,
                            const OuterCheckpoint& checkpoint,
                            const RunConfig& resolved) {
  if (checkpoint.config.empty()) return Status::Ok();
  // The stored text is read into a default config first, so a key that this
  // dsf has and the stored config lacks (a setting added after the run
  // started) compares at its default: adding a key with a default that
  // keeps the old behaviour does not strand the runs started before it.
  RunConfig started;
  const Status read = ReadToml(checkpoint.config,
                               "the config stored in checkpoint/state.json",
                               FieldsOf(started));
  if (!read.ok()) {
    return Status::FailedPrecondition(
        read.message() +
        "; the run was started by a dsf with other settings and cannot be "
        "resumed by this one: train its config into another run directory "
        "(dsf train CONFIG)");
  }
  RunConfig copy = resolved;
  const std::vector<std::string> changed =
      ChangedKeys(WriteToml(FieldsOf(started)), WriteToml(FieldsOf(copy)));
  if (changed.empty()) return Status::Ok();
  std::string keys;
  for (const std::string& k : changed) keys += (keys.empty() ? "" : ", ") + k;
  return Status::FailedPrecondition(
      config_path + " was changed after the run started (" + keys +
      "); the run's checkpoint belongs to the config it started with, so put "
      "those values back, or train the new config into another run "
      "directory (dsf train CONFIG)");
}

Status CheckPolicyFits(const Policy& policy, const EnvSpec& spec,
                       int num_quantiles, const std::string& what) {
  const auto mismatch = [&](const std::string& name, int has, int wants) {
    return Status::InvalidArgument(
        what + ": the policy has " + std::to_string(has) + " " + name +
        " but environment \"" + spec.name + "\" has " +
        std::to_string(wants) +
        "; the file belongs to another environment or was damaged");
  };
  if (policy.NumActions() != spec.num_actions) {
    return mismatch("actions", policy.NumActions(), spec.num_actions);
  }
  if (policy.FeatureDim() != spec.feature_dim) {
    return mismatch("features", policy.FeatureDim(), spec.feature_dim);
  }
  if (policy.NumStates() != 0 && policy.NumStates() != spec.num_states) {
    return mismatch("states", policy.NumStates(), spec.num_states);
  }
  if (policy.ObsDim() != 0 && policy.ObsDim() != spec.obs_dim) {
    return mismatch("observation entries", policy.ObsDim(), spec.obs_dim);
  }
  if (policy.NumQuantiles() != num_quantiles) {
    return Status::InvalidArgument(
        what + ": the policy has " + std::to_string(policy.NumQuantiles()) +
        " quantiles per feature but the run's learner makes policies with " +
        std::to_string(num_quantiles) +
        " (0: an SF learner); the file belongs to another run or was "
        "damaged");
  }
  return Status::Ok();
}

StatusOr<Library> RestoreLibrary(const std::string& run_dir,
                                 const OuterCheckpoint& checkpoint,
                                 Learner& learner, const EnvSpec& spec,
                                 int num_quantiles) {
  Library library;
  for (size_t i = 0; i < checkpoint.policy_files.size(); ++i) {
    const std::string& file = checkpoint.policy_files[i];
    // an exact member: solved again from the model and its task
    if (file.empty()) {
      if (learner.LearnsFromExperience()) {
        return Status::InvalidArgument(
            "'" + run_dir + "': library member " + std::to_string(i) +
            " has no policy file, but the run's learner cannot solve it "
            "again; the checkpoint does not belong to this config");
      }
      learner.BeginTask(checkpoint.policy_tasks[i]);
      library.Add(learner.FinishTask());
      continue;
    }
    const std::string path = CheckpointDir(run_dir) + "/" + file;
    DSF_ASSIGN_OR_RETURN(std::unique_ptr<Policy> policy,
                         ReadPolicyFile(path, checkpoint.policy_checksums[i]));
    DSF_RETURN_IF_ERROR(CheckPolicyFits(*policy, spec, num_quantiles, path));
    library.Add(std::move(policy));
  }
  return library;
}

std::string CcsJson(const std::vector<std::vector<double>>& vectors,
                    const std::vector<std::vector<double>>& weights) {
  // one row per line, so that the file reads as a table
  const auto rows = [](const std::vector<std::vector<double>>& m) {
    std::string out = "[";
    for (size_t i = 0; i < m.size(); ++i) {
      out += (i > 0 ? ",\n    " : "\n    ") + Numbers(m[i]).dump();
    }
    return out + (m.empty() ? "]" : "\n  ]");
  };
  return "{\n  \"vectors\": " + rows(vectors) +
         ",\n  \"weights\": " + rows(weights) + "\n}\n";
}

}  // namespace dsf
