// Sweep files: reading, grid expansion, validation and run names
// (sweep.h). Running and the summary table are in sweep_run.cc.
#include "dsf/experiments/sweep/sweep.h"

#include <toml++/toml.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <utility>

#include "dsf/experiments/config/config_io.h"
#include "dsf/experiments/config/value_text.h"
#include "dsf/experiments/outputs.h"

namespace dsf {
namespace {

namespace fs = std::filesystem;

// The most runs one sweep file may expand to: a guard against a typo that
// multiplies lists, not a limit of the runner.
constexpr size_t kMaxRuns = 100000;

// Keys of a sweep file that are not config keys.
constexpr const char* kSweepKeys[] = {"base", "name", "out_dir", "jobs",
                                      "grid"};

// "file:line:column: " for a node, or "file: " when it has no position.
std::string Where(const std::string& path, const toml::node& node) {
  const auto& begin = node.source().begin;
  if (begin.line == 0) return path + ": ";
  return path + ":" + std::to_string(begin.line) + ":" +
         std::to_string(begin.column) + ": ";
}

// A leaf of a table under its dotted key: "learner.tabular_sf.lr".
struct Leaf {
  std::string key;
  const toml::node* node;
};

// Every non-table value under `table`, sorted by its position in the file
// (toml++ keeps keys sorted by name; the file order is the user's).
std::vector<Leaf> Leaves(const toml::table& table) {
  std::vector<Leaf> out;
  const auto walk = [&out](const auto& self, const toml::table& t,
                           const std::string& prefix) -> void {
    for (const auto& [key, node] : t) {
      const std::string dotted = prefix.empty()
                                     ? std::string(key.str())
                                     : prefix + "." + std::string(key.str());
      if (const toml::table* sub = node.as_table()) {
        self(self, *sub, dotted);
      } else {
        out.push_back({dotted, &node});
      }
    }
  };
  walk(walk, table, "");
  std::stable_sort(out.begin(), out.end(), [](const Leaf& a, const Leaf& b) {
    const auto& x = a.node->source().begin;
    const auto& y = b.node->source().begin;
    return std::pair(x.line, x.column) < std::pair(y.line, y.column);
  });
  return out;
}

// A dotted key with each part trimmed, as ApplyOverride reads it:
// "train. steps" and "train.steps" name the same config key.
std::string NormalizedKey(std::string_view key) {
  std::string out;
  for (size_t start = 0; start <= key.size();) {
    const size_t dot = std::min(key.find('.', start), key.size());
    out += (start > 0 ? "." : "") +
           value_text::Trim(key.substr(start, dot - start));
    start = dot + 1;
  }
  return out;
}

// Refuses two leaves that name one key: a quoted dotted key ("train.steps"
// = ...) beside the same key as a table entry ([train] steps = ...), which
// TOML keeps apart but a config has once.
Status CheckDistinct(const std::vector<Leaf>& leaves, const std::string& path) {
  for (size_t i = 0; i < leaves.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (NormalizedKey(leaves[i].key) != NormalizedKey(leaves[j].key)) {
        continue;
      }
      const auto& first = leaves[j].node->source().begin;
      return Status::InvalidArgument(
          Where(path, *leaves[i].node) + "key '" + leaves[i].key +
          "' is given twice (also at line " + std::to_string(first.line) +
          " as '" + leaves[j].key +
          "'); a quoted dotted key and a table entry name the same key: "
          "keep one of them");
    }
  }
  return Status::Ok();
}

// A TOML value as `--set` text: strings as written, numbers in shortest
// form, booleans, and number lists as "[a, b]".
StatusOr<std::string> OverrideText(const toml::node& node,
                                   const std::string& what) {
  if (const auto* s = node.as_string()) return s->get();
  if (const auto* i = node.as_integer()) return std::to_string(i->get());
  if (const auto* f = node.as_floating_point()) {
    return FieldNumberText(f->get());
  }
  if (const auto* b = node.as_boolean()) {
    return std::string(b->get() ? "true" : "false");
  }
  if (const auto* array = node.as_array()) {
    std::string text = "[";
    for (size_t i = 0; i < array->size(); ++i) {
      const toml::node& x = *array->get(i);
      if (!x.is_number()) {
        return Status::InvalidArgument(
            what + " must be a number list such as [0.5, 0.5]");
      }
      text +=
          (i ? ", " : "") + FieldNumberText(x.value<double>().value_or(0.0));
    }
    return text + "]";
  }
  return Status::InvalidArgument(
      what + " must be a string, number, boolean or number list");
}

// "env=deep_sea_treasure, seed=1": a grid point in messages.
std::string PointText(const std::vector<SweepGridKey>& grid,
                      const std::vector<std::string>& values) {
  std::string text;
  for (size_t g = 0; g < grid.size(); ++g) {
    text += (g ? ", " : "") + grid[g].key + "=" + values[g];
  }
  return text;
}

// Appends "__<key>_<value>" to the names that collide, for each grid key
// whose value differs among the runs sharing the name.
Status MakeNamesUnique(const std::vector<SweepGridKey>& grid,
                       std::vector<SweepRun>& runs) {
  std::map<std::string, std::vector<size_t>> by_name;
  for (size_t i = 0; i < runs.size(); ++i) by_name[runs[i].name].push_back(i);
  for (const auto& [name, members] : by_name) {
    if (members.size() < 2) continue;
    for (size_t g = 0; g < grid.size(); ++g) {
      std::set<std::string> seen;
      for (size_t i : members) seen.insert(runs[i].values[g]);
      if (seen.size() < 2) continue;
      for (size_t i : members) {
        runs[i].name +=
            "__" + SanitizeName(grid[g].key + "=" + runs[i].values[g]);
      }
    }
  }
  std::map<std::string, size_t> first;
  for (size_t i = 0; i < runs.size(); ++i) {
    const auto [it, fresh] = first.emplace(runs[i].name, i);
    if (!fresh) {
      return Status::InvalidArgument(
          "grid points (" + PointText(grid, runs[it->second].values) +
          ") and (" + PointText(grid, runs[i].values) +
          ") get the same run directory name '" + runs[i].name +
          "'; make the values differ in letters, digits, '.', '_' or '-'");
    }
    if (runs[i].name == "configs" || runs[i].name == "summary.csv") {
      return Status::InvalidArgument("run name '" + runs[i].name +
                                     "' is reserved in a sweep directory; "
                                     "set another name");
    }
  }
  return Status::Ok();
}

// The grid table as keys and values, each value checked on its own
// against the base config so that the message names it.
StatusOr<std::vector<SweepGridKey>> ReadGrid(const toml::table& grid,
                                             const RunConfig& base,
                                             const std::string& path) {
  std::vector<SweepGridKey> out;
  for (const Leaf& leaf : Leaves(grid)) {
    const std::string where = Where(path, *leaf.node);
    const std::string what = "grid key '" + leaf.key + "'";
    if (leaf.key == "name" || leaf.key == "out_dir") {
      return Status::InvalidArgument(
          where + what +
          " cannot be swept: the sweep names its runs and "
          "sets their out_dir (use the sweep's own name and "
          "out_dir keys)");
    }
    const toml::array* list = leaf.node->as_array();
    if (list == nullptr) {
      return Status::InvalidArgument(where + what +
                                     " must be a list of values, e.g. " +
                                     leaf.key + " = [0, 1]");
    }
    if (list->empty()) {
      return Status::InvalidArgument(where + what +
                                     " has an empty list; give at least one "
                                     "value or remove the key");
    }
    SweepGridKey key{leaf.key, {}};
    for (size_t i = 0; i < list->size(); ++i) {
      const toml::node& x = *list->get(i);
      DSF_ASSIGN_OR_RETURN(
          std::string text,
          OverrideText(x, what + " value " + std::to_string(i + 1)));
      const std::string value_what = where + what + " value '" + text + "'";
      if (std::find(key.values.begin(), key.values.end(), text) !=
          key.values.end()) {
        return Status::InvalidArgument(value_what +
                                       " appears twice; each value once");
      }
      RunConfig probe = base;
      DSF_RETURN_IF_ERROR(ApplyOverride(leaf.key + "=" + text, FieldsOf(probe))
                              .WithContext(value_what));
      key.values.push_back(std::move(text));
    }
    out.push_back(std::move(key));
  }
  if (out.empty()) {
    return Status::InvalidArgument(
        path +
        ": [grid] has no keys; give each swept config key a list, "
        "e.g. seed = [0, 1, 2]");
  }
  return out;
}

}  // namespace

StatusOr<SweepPlan> ParseSweep(std::string_view text, const std::string& path,
                               const std::string& out_dir) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    const auto& begin = e.source().begin;
    return Status::InvalidArgument(
        path + ":" + std::to_string(begin.line) + ":" +
        std::to_string(begin.column) +
        ": TOML syntax error: " + std::string(e.description()));
  }
  SweepPlan plan;
  plan.source = path;

  // The sweep's own keys.
  const auto string_key = [&](const char* key, std::string* value) -> Status {
    const toml::node* node = root.get(key);
    if (node == nullptr) return Status::Ok();
    if (!node->is_string()) {
      return Status::InvalidArgument(Where(path, *node) + key +
                                     " must be a string");
    }
    *value = *node->value<std::string>();
    return Status::Ok();
  };
  std::string base_path, sweep_out = "runs";
  plan.name = fs::path(path).stem().string();
  DSF_RETURN_IF_ERROR(string_key("base", &base_path));
  DSF_RETURN_IF_ERROR(string_key("name", &plan.name));
  DSF_RETURN_IF_ERROR(string_key("out_dir", &sweep_out));
  if (!out_dir.empty()) sweep_out = out_dir;
  if (const toml::node* jobs = root.get("jobs")) {
    const std::optional<int64_t> n = jobs->value_exact<int64_t>();
    if (!n || *n < 1 || *n > 4096) {
      return Status::InvalidArgument(
          Where(path, *jobs) +
          "jobs must be an integer in [1, 4096] (runs at a time), e.g. "
          "jobs = 2");
    }
    plan.jobs = static_cast<int>(*n);
  }
  if (plan.name.empty() || SanitizeName(plan.name) != plan.name) {
    return Status::InvalidArgument(
        path + ": sweep name '" + plan.name +
        "' is not a usable directory name; use letters, digits, '.', '_' "
        "and '-', e.g. name = \"" +
        (SanitizeName(plan.name).empty() ? std::string("my_sweep")
                                         : SanitizeName(plan.name)) +
        "\"");
  }
  if (sweep_out.empty()) {
    return Status::InvalidArgument(
        path + ": out_dir must not be empty; use \".\" for this folder");
  }
  plan.dir = (fs::path(sweep_out) / plan.name).string();

  // The base config: the base file, then the inline keys in file order.
  RunConfig base;
  if (!base_path.empty()) {
    const fs::path resolved = fs::path(path).parent_path() / base_path;
    DSF_RETURN_IF_ERROR(ReadTomlFile(resolved.string(), FieldsOf(base))
                            .WithContext(path + ": base"));
  }
  // a quoted "grid.seed" at the top level is not in the [grid] table
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    const std::string top = NormalizedKey(k.substr(0, k.find('.')));
    if (k.find('.') != std::string::npos &&
        std::find(std::begin(kSweepKeys), std::end(kSweepKeys), top) !=
            std::end(kSweepKeys)) {
      return Status::InvalidArgument(
          Where(path, node) + "the quoted key \"" + k +
          "\" is one key of the top level, not an entry of [" + top +
          "]; write it inside the table, e.g. [" + top + "] " +
          k.substr(k.find('.') + 1) + " = ...");
    }
  }
  // every key of the file once, the grid's ("grid.<key>") included
  const std::vector<Leaf> root_leaves = Leaves(root);
  DSF_RETURN_IF_ERROR(CheckDistinct(root_leaves, path));
  for (const Leaf& leaf : root_leaves) {
    const std::string top = leaf.key.substr(0, leaf.key.find('.'));
    if (std::find(std::begin(kSweepKeys), std::end(kSweepKeys), top) !=
        std::end(kSweepKeys)) {
      continue;
    }
    const std::string where = Where(path, *leaf.node);
    DSF_ASSIGN_OR_RETURN(std::string value,
                         OverrideText(*leaf.node, where + leaf.key));
    DSF_RETURN_IF_ERROR(ApplyOverride(leaf.key + "=" + value, FieldsOf(base))
                            .WithContext(where + "inline key"));
  }

  // The grid, each value checked alone.
  const toml::node* grid_node = root.get("grid");
  if (grid_node == nullptr || !grid_node->is_table()) {
    return Status::InvalidArgument(
        path +
        ": a sweep needs a [grid] table of config keys and value "
        "lists, e.g. [grid] seed = [0, 1]");
  }
  DSF_ASSIGN_OR_RETURN(plan.grid, ReadGrid(*grid_node->as_table(), base, path));
  size_t total = 1;
  for (const SweepGridKey& key : plan.grid) {
    total *= key.values.size();
    if (total > kMaxRuns) {
      return Status::InvalidArgument(path + ": the grid expands to more than " +
                                     std::to_string(kMaxRuns) +
                                     " runs; split it into several sweeps");
    }
  }

  // Every point of the product, the last key varying fastest, validated
  // and resolved before anything runs.
  for (size_t i = 0; i < total; ++i) {
    SweepRun run;
    run.index = static_cast<int>(i);
    run.values.resize(plan.grid.size());
    size_t rest = i;
    for (size_t g = plan.grid.size(); g-- > 0;) {
      const auto& values = plan.grid[g].values;
      run.values[g] = values[rest % values.size()];
      rest /= values.size();
    }
    const std::string point = "grid point " + std::to_string(i + 1) + " (" +
                              PointText(plan.grid, run.values) + ")";
    RunConfig config = base;
    for (size_t g = 0; g < plan.grid.size(); ++g) {
      DSF_RETURN_IF_ERROR(ApplyOverride(plan.grid[g].key + "=" + run.values[g],
                                        FieldsOf(config))
                              .WithContext(path + ": " + point));
    }
    config.out_dir = plan.dir;
    DSF_RETURN_IF_ERROR(
        ValidateRunConfig(config).WithContext(path + ": " + point));
    auto resolved = ResolveRunConfig(config);
    if (!resolved.ok()) {
      return resolved.status().WithContext(path + ": " + point);
    }
    run.config = std::move(*resolved);
    run.name = RunName(run.config);
    plan.runs.push_back(std::move(run));
  }
  DSF_RETURN_IF_ERROR(MakeNamesUnique(plan.grid, plan.runs).WithContext(path));
  for (SweepRun& run : plan.runs) run.config.name = run.name;
  return plan;
}

StatusOr<SweepPlan> LoadSweep(const std::string& path,
                              const std::string& out_dir) {
  DSF_ASSIGN_OR_RETURN(const std::string text,
                       ReadConfigText(path, "sweep file"));
  return ParseSweep(text, path, out_dir);
}

StatusOr<RunConfig> LoadConfigOfOneRun(const std::string& path,
                                       std::span<const std::string> sets,
                                       const std::string& out_dir) {
  std::vector<std::string> all(sets.begin(), sets.end());
  if (!out_dir.empty()) all.push_back("out_dir=" + out_dir);
  StatusOr<RunConfig> config = LoadRunConfig(path, all);
  if (config.ok()) return config;
  const StatusOr<SweepPlan> sweep = LoadSweep(path);
  if (!sweep.ok()) return config;
  return Status::InvalidArgument(
      path + " is a sweep file (a base config and a [grid] of " +
      std::to_string(sweep->runs.size()) +
      " runs), not a run config; run it with `dsf sweep " + path +
      "` (`--list` names its runs), or give this command the config of one "
      "run");
}

}  // namespace dsf
