#include "dsf/experiments/rollout.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <span>
#include <utility>

#include "dsf/core/rng.h"
#include "dsf/envs/registry.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

// An environment and a policy, both checked, ready to run.
struct Prepared {
  std::unique_ptr<Environment> env;
  RolloutPolicy policy;
};

StatusOr<Prepared> Prepare(const RolloutOptions& options) {
  if (options.steps < 0) {
    return Status::InvalidArgument(
        "steps = " + std::to_string(options.steps) +
        " is out of range: give a number of steps >= 0");
  }
  Prepared p;
  DSF_ASSIGN_OR_RETURN(p.env, MakeEnvironment(options.env));
  DSF_ASSIGN_OR_RETURN(p.policy, ParseRolloutPolicy(options.policy, *p.env));
  return p;
}

std::string ActionRange(const EnvSpec& spec) {
  return "[0, " + std::to_string(spec.num_actions) + ")";
}

// Shortest text that reads back to the same float.
void AppendFloat(float x, std::string* line) {
  if (!std::isfinite(x)) {
    *line += FormatCsvNumber(x);
    return;
  }
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  line->append(buffer, result.ptr);
}

// One row; a reset row (action < 0) leaves action, controls and φ empty.
void AppendRow(int episode, int t, int action, const Environment& env,
               int num_controls, const TimeStep& ts, std::string* line) {
  line->clear();
  *line += std::to_string(episode) + "," + std::to_string(t) + ",";
  if (action >= 0) *line += std::to_string(action);
  const std::span<const double> control =
      action >= 0 ? env.ControlOf(action) : std::span<const double>();
  for (int j = 0; j < num_controls; ++j) {
    *line += ',';
    if (!control.empty()) *line += FormatCsvNumber(control[j]);
  }
  for (float x : ts.obs.x) {
    *line += ',';
    AppendFloat(x, line);
  }
  for (int i = 0; i < env.Spec().feature_dim; ++i) {
    *line += ',';
    if (action >= 0) *line += FormatCsvNumber(ts.phi[i]);
  }
  *line += ts.terminated ? ",1" : ",0";
  *line += ts.truncated ? ",1\n" : ",0\n";
}

std::string SystemError(const std::string& what, const std::string& path) {
  return what + " '" + path + "': " + std::strerror(errno);
}

}  // namespace

StatusOr<RolloutPolicy> ParseRolloutPolicy(std::string_view text,
                                           const Environment& env) {
  const EnvSpec& spec = env.Spec();
  if (text == "random") return RolloutPolicy{-1};

  // zero: the action whose control vector is all zeros
  if (text == "zero") {
    if (env.ControlOf(0).empty()) {
      return Status::InvalidArgument(
          "policy 'zero' needs actions that are control vectors, and the " +
          std::to_string(spec.num_actions) + " actions of " + spec.name +
          " are not; use random or an action index in " + ActionRange(spec));
    }
    for (int a = 0; a < spec.num_actions; ++a) {
      const std::span<const double> u = env.ControlOf(a);
      if (std::all_of(u.begin(), u.end(),
                      [](double x) { return std::abs(x) <= 1e-12; })) {
        return RolloutPolicy{a};
      }
    }
    return Status::InvalidArgument(
        "policy 'zero': no action of " + spec.name +
        " has an all-zero control vector (an even number of levels has no "
        "zero level); use random or an action index in " +
        ActionRange(spec));
  }

  // an action index
  int action = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, action);
  if (text.empty() || ec == std::errc::invalid_argument || ptr != end) {
    return Status::InvalidArgument(
        "unknown policy '" + std::string(text) +
        "': use random, zero or an action index in " + ActionRange(spec));
  }
  if (ec == std::errc::result_out_of_range || action < 0 ||
      action >= spec.num_actions) {
    return Status::InvalidArgument("action index " + std::string(text) +
                                   " is out of range: " + spec.name +
                                   " has actions " + ActionRange(spec));
  }
  return RolloutPolicy{action};
}

std::string RolloutHeader(const Environment& env) {
  const EnvSpec& spec = env.Spec();
  std::string header = "episode,t,action";
  const size_t num_controls = env.ControlOf(0).size();
  for (size_t j = 0; j < num_controls; ++j) {
    header += ",ctrl_" + std::to_string(j);
  }
  for (int i = 0; i < spec.obs_dim; ++i) header += ",obs_" + std::to_string(i);
  for (int i = 0; i < spec.feature_dim; ++i) {
    header += ",phi_" + std::to_string(i);
  }
  return header + ",terminated,truncated";
}

void WriteRolloutRows(Environment& env, RolloutPolicy policy, int64_t steps,
                      uint64_t seed, std::ostream& out) {
  const EnvSpec& spec = env.Spec();
  const int num_controls = static_cast<int>(env.ControlOf(0).size());
  out << RolloutHeader(env) << "\n";

  // resets draw from the seed's stream, random actions from a split of it
  Rng reset_rng(seed);
  Rng policy_rng = reset_rng.Split();
  TimeStep ts;
  std::string line;
  int episode = -1;
  int t = 0;
  bool need_reset = true;
  for (int64_t step = 0; step < steps; ++step) {
    if (need_reset) {
      env.Reset(reset_rng, &ts);
      ++episode;
      t = 0;
      AppendRow(episode, t, -1, env, num_controls, ts, &line);
      out << line;
    }
    const int action = policy.action >= 0
                           ? policy.action
                           : policy_rng.UniformInt(spec.num_actions);
    env.Step(action, &ts);
    ++t;
    AppendRow(episode, t, action, env, num_controls, ts, &line);
    out << line;
    need_reset = ts.terminated || ts.truncated;
  }
}

Status WriteRollout(const RolloutOptions& options, std::ostream& out) {
  DSF_ASSIGN_OR_RETURN(Prepared p, Prepare(options));
  WriteRolloutRows(*p.env, p.policy, options.steps, options.seed, out);
  out.flush();
  if (!out) return Status::IoError("cannot write the rollout rows");
  return Status::Ok();
}

Status WriteRolloutFile(const RolloutOptions& options,
                        const std::string& path) {
  DSF_ASSIGN_OR_RETURN(Prepared p, Prepare(options));
  DSF_RETURN_IF_ERROR(CheckWritablePath(path).WithContext("rollout file"));

  // rows into a temp file beside `path`, then renamed over it
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  std::ofstream out(temp, std::ios::binary | std::ios::trunc);
  if (!out) {
    return Status::IoError(SystemError("cannot create rollout file", path));
  }
  WriteRolloutRows(*p.env, p.policy, options.steps, options.seed, out);
  out.close();
  if (!out) {
    const Status status = Status::IoError(SystemError("cannot write", path));
    std::remove(temp.c_str());
    return status;
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const Status status = Status::IoError(SystemError("cannot write", path));
    std::remove(temp.c_str());
    return status;
  }
  return Status::Ok();
}

}  // namespace dsf
