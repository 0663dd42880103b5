#include "dsf/agents/learners.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>
#include <string>
#include <string_view>

#include "dsf/agents/dsfdqn.h"
#include "dsf/agents/exact_learner.h"
#include "dsf/agents/sfdqn.h"
#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/core/check.h"
#include "dsf/envs/tabular/tabular_model.h"

namespace dsf {

namespace {

// "4.1 GiB", "2.1 MiB", "512 bytes".
std::string Bytes(double bytes) {
  char buf[48];
  if (bytes >= (1 << 30)) {
    std::snprintf(buf, sizeof(buf), "%.3g GiB", bytes / (1 << 30));
  } else if (bytes >= (1 << 20)) {
    std::snprintf(buf, sizeof(buf), "%.3g MiB", bytes / (1 << 20));
  } else if (bytes >= 1024) {
    std::snprintf(buf, sizeof(buf), "%.3g KiB", bytes / 1024);
  } else {
    std::snprintf(buf, sizeof(buf), "%.0f bytes", bytes);
  }
  return buf;
}

std::string Count(double n) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.4g", n);
  return buf;
}

// Parameters of a fully connected layer in -> out.
double Linear(double in, double out) { return in * out + out; }

// The parts of a LearnerFootprint, each with its size and how it is made.
class Footprint {
 public:
  explicit Footprint(const EnvSpec& spec) : spec_(spec) {}

  // A table of `entries` doubles and one visit count per (s, a).
  void Table(double entries, const std::string& shape) {
    Add("table",
        entries * sizeof(double) +
            double(spec_.num_states) * spec_.num_actions * sizeof(int64_t),
        shape + " = " + Count(entries) + " doubles");
  }
  // A network of `params` floats as a deep learner holds it: online and
  // target copies, the gradient and Adam's two moments.
  void Networks(double params, const std::string& what) {
    constexpr double kCopies = 5;
    Add(what, kCopies * params * sizeof(float),
        Count(kCopies) + " x " + Count(params) + " floats");
  }
  void TabularReplayBuffer(const TabularReplayConfig& r) {
    Add("replay buffer",
        TabularReplay::BytesFor(r, spec_.feature_dim),
        Count(static_cast<double>(r.capacity)) + " transitions");
  }
  void Replay(const ReplayConfig& r) {
    Add("replay buffer",
        ReplayBuffer::BytesFor(r, spec_.obs_dim, spec_.feature_dim),
        Count(static_cast<double>(r.capacity)) + " transitions");
  }
  // The native SF engine's cache of the GPI target's library values: A
  // floats and a state byte per replay slot (nn/native/sf_engine.h).
  void LibraryCache(const ReplayConfig& r) {
    Add("GPI target cache",
        double(r.capacity) * (spec_.num_actions * sizeof(float) + 1),
        Count(static_cast<double>(r.capacity)) + " slots x (" +
            Count(spec_.num_actions) + " floats + 1 byte)");
  }
  LearnerFootprint Done() { return std::move(f_); }

 private:
  void Add(const std::string& what, double bytes, const std::string& how) {
    f_.bytes += bytes;
    f_.parts += (f_.parts.empty() ? "" : ", ") + what + " " + Bytes(bytes) +
                " (" + how + ")";
  }
  const EnvSpec& spec_;
  LearnerFootprint f_;
};

// One row of the registry: a learner kind, what it needs of the
// environment, its checks beyond each field's range, what it allocates and
// how it is made (docs/adding_a_learner.md).
struct LearnerEntry {
  LearnerInfo info;
  // its config section [learner.<kind>]: the one-line help and the member
  // of LearnerConfig it visits (LearnerConfig::Fields, in table order)
  std::string_view section_help;
  std::function<void(LearnerConfig&, FieldVisitor&)> fields;
  bool needs_model = false;   // needs the environment's TabularModel
  bool needs_states = false;  // needs tabular states (EnvSpec::num_states > 0)
  // cross-field checks of its config section; nullptr = none
  std::function<Status(const LearnerConfig&)> validate;
  // N of the policies it hands over (Policy::NumQuantiles); nullptr = 0
  std::function<int(const LearnerConfig&)> policy_quantiles;
  // its parts for EstimateLearnerFootprint
  std::function<void(const LearnerConfig&, const EnvSpec&, Footprint&)>
      footprint;
  std::function<std::unique_ptr<Learner>(const LearnerConfig&, const EnvSpec&,
                                         const TabularModel*,
                                         const RiskOperator&)>
      make;
};

// A ψ table: S·A·D doubles (the exact and tabular SF learners).
void SfTableFootprint(const LearnerConfig&, const EnvSpec& spec, Footprint& f) {
  f.Table(double(spec.num_states) * spec.num_actions * spec.feature_dim,
          "states x actions x features");
}

// The one registry table of learner kinds.
const std::vector<LearnerEntry>& Registry() {
  static const std::vector<LearnerEntry> entries = {
      {.info = {.kind = "exact",
                .help = "value iteration on the tabular model: the ground "
                        "truth",
                .distributional = false},
       .section_help = "exact learner (value iteration on the model)",
       .fields = [](LearnerConfig& c, FieldVisitor& v) { c.exact.Fields(v); },
       .needs_model = true,
       .needs_states = true,
       .footprint = SfTableFootprint,
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec,
              const TabularModel* model, const RiskOperator&) {
             return std::unique_ptr<Learner>(
                 new ExactLearner(c.exact, spec, *model));
           }},
      {.info = {.kind = "tabular_sf",
                .help = "tabular successor features, SF Q-learning (Barreto "
                        "et al. 2017)",
                .distributional = false},
       .section_help = "tabular SF learner",
       .fields = [](LearnerConfig& c,
                    FieldVisitor& v) { c.tabular_sf.Fields(v); },
       .needs_states = true,
       .validate =
           [](const LearnerConfig& c) {
             if (c.tabular_sf.update_library && c.tabular_sf.lr_power != 0) {
               return Status::InvalidArgument(
                   "learner.tabular_sf.update_library = true updates earlier "
                   "policies with the constant step size lr, so it needs "
                   "learner.tabular_sf.lr_power = 0 (it is " +
                   std::to_string(c.tabular_sf.lr_power) + ")");
             }
             return c.tabular_sf.replay.Validate("learner.tabular_sf.replay");
           },
       .footprint =
           [](const LearnerConfig& c, const EnvSpec& spec, Footprint& f) {
             SfTableFootprint(c, spec, f);
             if (c.tabular_sf.target_action == "gpi") {
               f.Table(double(spec.num_states) * spec.num_actions,
                       "the library's GPI values, states x actions");
             }
             if (c.tabular_sf.replay.per_step > 0) {
               f.TabularReplayBuffer(c.tabular_sf.replay);
             }
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator&) {
             return std::unique_ptr<Learner>(
                 new TabularSfLearner(c.tabular_sf, spec));
           }},
      {.info = {.kind = "tabular_dsf",
                .help = "tabular distributional SFs, N quantiles x D "
                        "features per (s,a) (Algorithm 1)",
                .distributional = true},
       .section_help = "tabular DSF learner",
       .fields = [](LearnerConfig& c,
                    FieldVisitor& v) { c.tabular_dsf.Fields(v); },
       .needs_states = true,
       .validate =
           [](const LearnerConfig& c) {
             if (c.tabular_dsf.update_library &&
                 c.tabular_dsf.lr_power != 0) {
               return Status::InvalidArgument(
                   "learner.tabular_dsf.update_library = true updates "
                   "earlier policies with the constant step size lr, so it "
                   "needs learner.tabular_dsf.lr_power = 0 (it is " +
                   std::to_string(c.tabular_dsf.lr_power) + ")");
             }
             return c.tabular_dsf.replay.Validate(
                 "learner.tabular_dsf.replay");
           },
       .policy_quantiles =
           [](const LearnerConfig& c) { return c.tabular_dsf.num_quantiles; },
       .footprint =
           [](const LearnerConfig& c, const EnvSpec& spec, Footprint& f) {
             f.Table(double(spec.num_states) * spec.num_actions *
                         spec.feature_dim * c.tabular_dsf.num_quantiles,
                     "states x actions x features x quantiles");
             if (c.tabular_dsf.target_action == "gpi") {
               f.Table(double(spec.num_states) * spec.num_actions,
                       "the library's DGPI values, states x actions");
             }
             if (c.tabular_dsf.replay.per_step > 0) {
               f.TabularReplayBuffer(c.tabular_dsf.replay);
             }
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator& risk) {
             return std::unique_ptr<Learner>(
                 new TabularDsfLearner(c.tabular_dsf, spec, risk));
           }},
      {.info = {.kind = "sfdqn",
                .help = "deep successor features, SFDQN (Barreto et al. "
                        "2017), native engine or libtorch",
                .distributional = false},
       .section_help = "deep SF learner (SFDQN)",
       .fields = [](LearnerConfig& c, FieldVisitor& v) { c.sfdqn.Fields(v); },
       .validate =
           [](const LearnerConfig& c) { return ValidateSfdqnConfig(c.sfdqn); },
       .footprint =
           [](const LearnerConfig& c, const EnvSpec& spec, Footprint& f) {
             const SfNetworkConfig& n = c.sfdqn.network;
             double params =
                 Linear(spec.obs_dim, n.hidden) +
                 Linear(n.hidden, spec.num_actions * spec.feature_dim);
             for (int l = 1; l < n.hidden_layers; ++l) {
               params += Linear(n.hidden, n.hidden);
             }
             f.Networks(params, "ψ networks");
             f.Replay(c.sfdqn.train.replay);
             if (c.sfdqn.engine == "native" &&
                 c.sfdqn.train.target_action == "gpi") {
               f.LibraryCache(c.sfdqn.train.replay);
             }
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator&) {
             return std::unique_ptr<Learner>(new SfdqnLearner(c.sfdqn, spec));
           }},
      {.info = {.kind = "dsfdqn",
                .help = "deep distributional SFs, DSFDQN (Algorithm 1) with "
                        "fixed/sampled/proposed fractions, native engine or "
                        "libtorch",
                .distributional = true},
       .section_help = "deep DSF learner (DSFDQN, Algorithm 1)",
       .fields = [](LearnerConfig& c, FieldVisitor& v) { c.dsfdqn.Fields(v); },
       .validate =
           [](const LearnerConfig& c) {
             return ValidateDsfdqnConfig(c.dsfdqn);
           },
       .policy_quantiles =
           [](const LearnerConfig& c) { return c.dsfdqn.eval_quantiles; },
       .footprint =
           [](const LearnerConfig& config, const EnvSpec& spec, Footprint& f) {
             const DsfdqnConfig& c = config.dsfdqn;
             const double h = c.network.hidden;
             double params = Linear(spec.obs_dim, h) +
                             Linear(c.network.num_cosines, h) + Linear(h, h) +
                             Linear(h, spec.num_actions * spec.feature_dim);
             if (c.fractions == "proposed") {
               const double p = c.proposal.hidden;
               params +=
                   Linear(h, p) + Linear(p, p) + Linear(p, c.num_quantiles);
             }
             f.Networks(params, "quantile networks");
             f.Replay(c.train.replay);
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator& risk) {
             return std::unique_ptr<Learner>(
                 new DsfdqnLearner(c.dsfdqn, spec, risk));
           }},
  };
  return entries;
}

std::string KindList() {
  std::string out;
  for (const LearnerEntry& e : Registry()) {
    if (!out.empty()) out += ", ";
    out += e.info.kind;
  }
  return out;
}

std::vector<std::string> KindNames() {
  std::vector<std::string> out;
  for (const LearnerEntry& e : Registry()) out.push_back(e.info.kind);
  return out;
}

const LearnerEntry* FindEntry(const std::string& kind) {
  for (const LearnerEntry& e : Registry()) {
    if (e.info.kind == kind) return &e;
  }
  return nullptr;
}

}  // namespace

int PolicyQuantiles(const LearnerConfig& config) {
  const LearnerEntry* entry = FindEntry(config.kind);
  DSF_CHECK_MSG(entry != nullptr, "PolicyQuantiles of an unknown kind");
  return entry->policy_quantiles ? entry->policy_quantiles(config) : 0;
}

LearnerFootprint EstimateLearnerFootprint(const LearnerConfig& config,
                                          const EnvSpec& spec) {
  const LearnerEntry* entry = FindEntry(config.kind);
  DSF_CHECK_MSG(entry != nullptr,
                "EstimateLearnerFootprint of an unknown kind");
  Footprint f(spec);
  entry->footprint(config, spec, f);
  return f.Done();
}

void LearnerConfig::Fields(FieldVisitor& v) {
  std::vector<std::string> kinds = KindNames();
  kinds.push_back(kAutoLearnerKind);
  v.Field("kind", kind,
          {.help = "learner kind (see `dsf learners`); auto: sfdqn for sfols "
                   "and wcpi, dsfdqn for rdsfols and dgpi_wcpi",
           .choices = kinds});
  for (const LearnerEntry& e : Registry()) {
    v.BeginSection(e.info.kind, e.section_help);
    e.fields(*this, v);
    v.EndSection();
  }
}

std::vector<LearnerInfo> ListLearners() {
  std::vector<LearnerInfo> out;
  for (const LearnerEntry& e : Registry()) out.push_back(e.info);
  return out;
}

Status ValidateLearner(const LearnerConfig& config, const EnvSpec& spec,
                       const TabularModel* model, double max_bytes) {
  // The kind.
  const LearnerEntry* entry = FindEntry(config.kind);
  if (config.kind == kAutoLearnerKind) {
    return Status::InvalidArgument(
        "learner.kind = \"auto\" names no learner by itself: a run resolves "
        "it from its algorithm (sfdqn for sfols and wcpi, dsfdqn for rdsfols "
        "and dgpi_wcpi); name a kind here: " +
        KindList());
  }
  if (entry == nullptr) {
    return Status::NotFound("unknown learner kind \"" + config.kind +
                            "\"; known kinds: " + KindList());
  }

  // Every field in range.
  LearnerConfig copy = config;
  const Status fields =
      ValidateFields([&](FieldVisitor& v) { copy.Fields(v); });
  if (!fields.ok()) return fields.WithContext("learner config");
  if (entry->validate) {
    const Status checked = entry->validate(config);
    if (!checked.ok()) return checked.WithContext("learner config");
  }

  // The environment can serve this kind.
  const std::string env = "environment \"" + spec.name + "\"";
  if (spec.num_actions <= 0 || spec.feature_dim <= 0) {
    return Status::InvalidArgument(
        env + " has " + std::to_string(spec.num_actions) + " actions and " +
        std::to_string(spec.feature_dim) +
        " features; a learner needs at least one of each");
  }
  if (entry->needs_states && spec.num_states <= 0) {
    return Status::FailedPrecondition(
        "learner \"" + config.kind + "\" needs a tabular environment, but " +
        env +
        " has no finite state index (num_states == 0); use a tabular "
        "environment (those with a number of states in `dsf envs`) or a "
        "deep learner");
  }
  if (entry->needs_model) {
    if (model == nullptr) {
      return Status::FailedPrecondition(
          "learner \"" + config.kind + "\" solves the tabular model, but " +
          env + " has none; use a tabular environment or a learning kind");
    }
    if (model->num_states != spec.num_states ||
        model->num_actions != spec.num_actions ||
        model->feature_dim != spec.feature_dim) {
      return Status::InvalidArgument(
          "the tabular model of " + env + " (" +
          std::to_string(model->num_states) + " states, " +
          std::to_string(model->num_actions) + " actions, " +
          std::to_string(model->feature_dim) +
          " features) does not match its spec");
    }
  }
  // What it allocates, before anything is allocated.
  const LearnerFootprint footprint = EstimateLearnerFootprint(config, spec);
  if (footprint.bytes > max_bytes) {
    return Status::InvalidArgument(
        "learner \"" + config.kind + "\" on " + env + " would allocate " +
        Bytes(footprint.bytes) + " (" + footprint.parts + "), above the " +
        "memory limit of " + Bytes(max_bytes) +
        " (memory_limit_gib); make the largest part smaller, or raise "
        "memory_limit_gib if the machine has the memory");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<Learner>> MakeLearner(const LearnerConfig& config,
                                               const EnvSpec& spec,
                                               const TabularModel* model,
                                               const RiskOperator& risk,
                                               double max_bytes) {
  DSF_RETURN_IF_ERROR(ValidateLearner(config, spec, model, max_bytes));
  return FindEntry(config.kind)->make(config, spec, model, risk);
}

}  // namespace dsf
