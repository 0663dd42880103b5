#include "dsf/envs/registry.h"

#include <charconv>
#include <cmath>
#include <functional>
#include <utility>

#include "dsf/core/spec.h"
#include "dsf/envs/mujoco/hopper.h"
#include "dsf/envs/mujoco/reacher.h"
#include "dsf/envs/mujoco/swimmer.h"
#include "dsf/envs/tabular/chain.h"
#include "dsf/envs/tabular/deep_sea_treasure.h"
#include "dsf/envs/tabular/four_room.h"
#include "dsf/envs/tabular/random_mdp.h"

namespace dsf {
namespace {

enum class ParamKind { kInt, kDouble };

struct EnvParam {
  std::string key;
  ParamKind kind;
  double default_value;
};

// Resolved parameter values of one spec, in table order.
class EnvArgs {
 public:
  explicit EnvArgs(const std::vector<EnvParam>& params) : params_(params) {
    for (const EnvParam& p : params) values_.push_back(p.default_value);
  }
  int Int(std::string_view key) const {
    return static_cast<int>(values_[Find(key)]);
  }
  double Double(std::string_view key) const { return values_[Find(key)]; }
  void Set(size_t i, double value) { values_[i] = value; }
  double Get(size_t i) const { return values_[i]; }

 private:
  size_t Find(std::string_view key) const {
    for (size_t i = 0; i < params_.size(); ++i) {
      if (params_[i].key == key) return i;
    }
    DSF_CHECK_MSG(false, "factory reads unlisted parameter " << key);
    return 0;
  }
  const std::vector<EnvParam>& params_;
  std::vector<double> values_;
};

using EnvFactory = std::function<StatusOr<std::unique_ptr<Environment>>(
    const EnvArgs& args, std::string name)>;

struct EnvEntry {
  std::string name;
  std::string help;
  std::vector<EnvParam> params;
  EnvFactory make;
};

StatusOr<std::unique_ptr<Environment>> MakeRandomMdpFromArgs(
    const EnvArgs& args, std::string name) {
  RandomMdpConfig config;
  config.states = args.Int("states");
  config.actions = args.Int("actions");
  config.features = args.Int("features");
  config.branches = args.Int("branches");
  config.variants = args.Int("variants");
  config.terminal = args.Double("terminal");
  config.seed = args.Int("seed");
  return MakeRandomMdp(config, std::move(name));
}

// The one table of environments. To add one: a row with its name, a one-line
// help, its parameters with defaults and a factory reading them.
const std::vector<EnvEntry>& Table() {
  static const std::vector<EnvEntry> table = [] {
    const RandomMdpConfig mdp;
    std::vector<EnvEntry> t;
    t.push_back(
        {"deep_sea_treasure",
         "11x11 submarine grid, 10 treasures on a convex front, "
         "phi = [treasure, -1 per step] (Yang et al. 2019); "
         "observation (row, col) * scale, or one_hot=1 for the "
         "one-hot of the cell",
         {{"one_hot", ParamKind::kInt, 0.0},
          {"scale", ParamKind::kDouble, 1.0}},
         [](const EnvArgs& args,
            std::string name) -> StatusOr<std::unique_ptr<Environment>> {
           const int one_hot = args.Int("one_hot");
           const double scale = args.Double("scale");
           if (one_hot != 0 && one_hot != 1) {
             return Status::InvalidArgument(
                 "one_hot = " + std::to_string(one_hot) +
                 " must be 0 (coordinates) or 1 (one-hot cell)");
           }
           if (!(scale > 0.0) || !std::isfinite(scale)) {
             return Status::InvalidArgument(
                 "scale must be a finite number "
                 "> 0 (0.1 maps the grid onto [0, 1])");
           }
           return MakeDeepSeaTreasure(
               std::move(name), {.one_hot = one_hot == 1, .scale = scale});
         }});
    t.push_back({"four_room",
                 "13x13 four rooms, 12 shapes of 3 types to collect then the "
                 "goal, phi = one-hot of the type (Barreto et al. 2017)",
                 {},
                 [](const EnvArgs&, std::string name)
                     -> StatusOr<std::unique_ptr<Environment>> {
                   return MakeFourRoom(std::move(name));
                 }});
    t.push_back({"random_mdp",
                 "seeded random finite MDP with stochastic transitions and "
                 "features in [0,1], uniform start, one-hot observations",
                 {{"states", ParamKind::kInt, double(mdp.states)},
                  {"actions", ParamKind::kInt, double(mdp.actions)},
                  {"features", ParamKind::kInt, double(mdp.features)},
                  {"branches", ParamKind::kInt, double(mdp.branches)},
                  {"variants", ParamKind::kInt, double(mdp.variants)},
                  {"terminal", ParamKind::kDouble, mdp.terminal},
                  {"seed", ParamKind::kInt, double(mdp.seed)}},
                 MakeRandomMdpFromArgs});
    t.push_back({"reacher",
                 "MuJoCo 2-link arm, 9 discrete torques, phi_i = 1 - 4 * "
                 "distance of the fingertip to 4 fixed targets, 50 steps "
                 "(MO-Gymnasium mo-reacher)",
                 {},
                 [](const EnvArgs&, std::string name)
                     -> StatusOr<std::unique_ptr<Environment>> {
                   DSF_ASSIGN_OR_RETURN(std::unique_ptr<Reacher> env,
                                        Reacher::Make(std::move(name)));
                   return std::unique_ptr<Environment>(std::move(env));
                 }});
    t.push_back({"hopper",
                 "MuJoCo one-legged hopper (Gymnasium Hopper v4), levels^3 "
                 "discrete torques, phi = [x-velocity, 10 * height gain, "
                 "-energy] + survival bonus, terminates when it falls, 1000 "
                 "steps (MO-Gymnasium mo-hopper)",
                 {{"levels", ParamKind::kInt, double(HopperConfig{}.levels)}},
                 [](const EnvArgs& args, std::string name) {
                   HopperConfig config;
                   config.levels = args.Int("levels");
                   return MakeHopper(config, std::move(name));
                 }});
    t.push_back({"swimmer",
                 "MuJoCo three-link swimmer (Gymnasium Swimmer v4), levels^2 "
                 "discrete torques, phi = [x-velocity, -energy, dx, dy, "
                 "x-speed, y-speed] of the torso, 1000 steps",
                 {{"levels", ParamKind::kInt, double(SwimmerConfig{}.levels)}},
                 [](const EnvArgs& args, std::string name) {
                   SwimmerConfig config;
                   config.levels = args.Int("levels");
                   return MakeSwimmer(config, std::move(name));
                 }});
    t.push_back({"chain",
                 "deterministic chain of `states` states from the left end, "
                 "actions left/right, an exit at each end terminates, phi = "
                 "[left exit, right exit], one-hot observations, 10 * states "
                 "steps (hand-checkable known answers)",
                 {{"states", ParamKind::kInt, double(ChainConfig{}.states)}},
                 [](const EnvArgs& args, std::string name) {
                   return MakeChain({.states = args.Int("states")},
                                    std::move(name));
                 }});
    return t;
  }();
  return table;
}

std::string FormatValue(ParamKind kind, double value) {
  if (kind == ParamKind::kInt) return std::to_string(static_cast<int>(value));
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string ParameterList(const EnvEntry& entry) {
  std::string out;
  for (const EnvParam& p : entry.params) {
    if (!out.empty()) out += ", ";
    out += p.key + "=" + FormatValue(p.kind, p.default_value);
  }
  return out;
}

std::string NoParameters(const EnvEntry& entry) {
  return entry.params.empty() ? entry.name + " takes no parameters"
                              : entry.name + " takes " + ParameterList(entry);
}

}  // namespace

StatusOr<std::unique_ptr<Environment>> MakeEnvironment(std::string_view spec) {
  DSF_ASSIGN_OR_RETURN(const ParsedSpec parsed, ParseSpec(spec));

  // the table row
  const EnvEntry* entry = nullptr;
  std::string names;
  for (const EnvEntry& e : Table()) {
    if (e.name == parsed.name) entry = &e;
    names += (names.empty() ? "" : ", ") + e.name;
  }
  if (entry == nullptr) {
    return Status::NotFound("unknown environment '" + parsed.name +
                            "'; registered environments: " + names);
  }

  // parameters: defaults overridden by key=value arguments
  EnvArgs args(entry->params);
  std::vector<bool> seen(entry->params.size(), false);
  for (const auto& [key, value] : parsed.args) {
    if (key.empty()) {
      return Status::InvalidArgument(
          "argument '" + value + "' of " + entry->name +
          " needs a key (key=value); " + NoParameters(*entry));
    }
    size_t i = 0;
    while (i < entry->params.size() && entry->params[i].key != key) ++i;
    if (i == entry->params.size()) {
      return Status::InvalidArgument("unknown parameter '" + key + "' of " +
                                     entry->name + "; " + NoParameters(*entry));
    }
    if (seen[i]) {
      return Status::InvalidArgument("parameter '" + key + "' of " +
                                     entry->name + " is given twice");
    }
    seen[i] = true;
    if (entry->params[i].kind == ParamKind::kInt) {
      DSF_ASSIGN_OR_RETURN(const int x, SpecInt(key, value));
      args.Set(i, x);
    } else {
      DSF_ASSIGN_OR_RETURN(const double x, SpecDouble(key, value));
      args.Set(i, x);
    }
  }

  // the normalized name: parameters that differ from their defaults
  std::string name = entry->name;
  std::string changed;
  for (size_t i = 0; i < entry->params.size(); ++i) {
    const EnvParam& p = entry->params[i];
    if (args.Get(i) == p.default_value) continue;
    changed += (changed.empty() ? "" : ",") + p.key + "=" +
               FormatValue(p.kind, args.Get(i));
  }
  if (!changed.empty()) name += "(" + changed + ")";

  StatusOr<std::unique_ptr<Environment>> env = entry->make(args, name);
  if (!env.ok()) return env.status().WithContext(std::string(spec));
  return env;
}

std::vector<EnvInfo> ListEnvironments() {
  std::vector<EnvInfo> out;
  for (const EnvEntry& e : Table()) {
    out.push_back({e.name, e.help, ParameterList(e)});
  }
  return out;
}

}  // namespace dsf
