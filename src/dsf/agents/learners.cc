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

void TabularSfConfig::Fields(FieldVisitor& v) {
  v.Field("lr", lr,
          {.help = "base step size α of the ψ TD update (SFOLS reference: 0.3)",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
  v.Field("lr_power", lr_power,
          {.help = "step size decay: α_n = lr·(1+n)^(−lr_power), n = earlier "
                   "updates of (s,a); 0 = constant, (0.5,1] = Robbins-Monro",
           .min = 0.0,
           .max = 1.0});
  v.Field("init", init, {.help = "initial value of every ψ entry"});
}

void TabularDsfConfig::Fields(FieldVisitor& v) {
  v.Field("num_quantiles", num_quantiles,
          {.help = "N quantiles per feature and (s,a), at fixed fractions "
                   "(2k+1)/2N; also the target count M",
           .min = 1.0,
           .max = 1024.0});
  v.Field("lr", lr,
          {.help = "base step size α of the quantile regression step, in "
                   "feature units per unit gradient",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("lr_power", lr_power,
          {.help = "step size decay: α_n = lr·(1+n)^(−lr_power), n = earlier "
                   "updates of (s,a)",
           .min = 0.0,
           .max = 1.0});
  v.Field("kappa", kappa,
          {.help = "Huber threshold κ of the quantile loss (paper: 1); 0 = "
                   "exact quantile (pinball) loss",
           .min = 0.0});
  v.Field("loss", loss,
          {.help = "marginal: per-feature quantile loss; projected: the "
                   "paper's J_Z on Dᵀw; both: their sum (docs/design.md §5.2)",
           .choices = {"marginal", "projected", "both"}});
  v.Field("init", init, {.help = "initial value of every quantile"});
}

void ExactConfig::Fields(FieldVisitor& v) {
  v.Field("tol", tol,
          {.help = "value iteration stops when the max-norm change is below "
                   "this",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
}

void DeepTrainConfig::Fields(FieldVisitor& v) {
  v.Field("lr", lr,
          {.help = "Adam step size of the network (SFOLS reference: 1e-3)",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("lr_decay_updates", lr_decay_updates,
          {.help = "updates of each task over which the step size falls "
                   "linearly from lr to lr_end (then stays there); 0 = a "
                   "constant lr",
           .min = 0.0});
  v.Field("lr_end", lr_end,
          {.help = "step size after lr_decay_updates updates of a task",
           .min = 0.0,
           .min_exclusive = true});
  v.Field("batch_size", batch_size,
          {.help = "transitions per gradient update (SFOLS reference: 256)",
           .min = 1.0,
           .max = 65536.0});
  v.Field("learning_starts", learning_starts,
          {.help = "transitions in the replay buffer before the first update",
           .min = 1.0});
  v.Field("updates_per_step", updates_per_step,
          {.help = "gradient updates per update round, one round every "
                   "update_every environment steps (SFOLS: 1)",
           .min = 0.0,
           .max = 64.0});
  v.Field("update_every", update_every,
          {.help = "environment steps between update rounds (SFOLS: 1; "
                   "DQN on Atari: 4); counted by the replay buffer's ring "
                   "position, so make the capacity a multiple of it for an "
                   "exact period after the buffer wraps",
           .min = 1.0,
           .max = 1000000.0});
  v.Field("target_update", target_update,
          {.help = "hard: copy the online network every target_every "
                   "updates; polyak: θ' ← (1−polyak)θ' + polyak·θ each update",
           .choices = {"hard", "polyak"}});
  v.Field(
      "target_every", target_every,
      {.help = "updates between hard target copies (SFOLS: 500)", .min = 1.0});
  v.Field("polyak", polyak,
          {.help = "Polyak averaging rate of the target network",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
  v.Field(
      "grad_clip", grad_clip,
      {.help = "largest L2 norm of the gradient; 0 = no clipping", .min = 0.0});
  v.Field("target_action", target_action,
          {.help = "own: a' from this policy's online network (Algorithm 1, "
                   "line 15); gpi: the (D)GPI action over the library (SFOLS)",
           .choices = {"own", "gpi"}});
  v.Field("seed", seed,
          {.help = "seed of the network initialisation (mixed with the task "
                   "index); minibatches use the run's random stream",
           .min = 0.0});
  v.BeginSection("replay", "replay buffer shared by every policy");
  replay.Fields(v);
  v.EndSection();
}

void SfdqnConfig::Fields(FieldVisitor& v) {
  v.BeginSection("network", "ψ network MLP(obs → H → ... → A·D)");
  network.Fields(v);
  v.EndSection();
  train.Fields(v);
  v.Field("huber", huber,
          {.help = "Huber threshold of the per-feature TD loss; 0 = squared "
                   "error",
           .min = 0.0});
}

void DsfdqnConfig::Fields(FieldVisitor& v) {
  v.BeginSection("network", "quantile network (torso, cosine τ-embedding)");
  network.Fields(v);
  v.EndSection();
  train.Fields(v);
  v.Field("fractions", fractions,
          {.help = "training fractions: fixed (QR-DQN midpoints), sampled "
                   "(IQN, U(0,1) each update), proposed (FQF proposal net)",
           .choices = {"fixed", "sampled", "proposed"}});
  v.Field("loss", loss,
          {.help = "both: marginal + projected; marginal: per-feature "
                   "quantile loss; projected: J_Z on Dᵀw (docs/design.md §5.2)",
           .choices = {"both", "marginal", "projected"}});
  v.Field("num_quantiles", num_quantiles,
          {.help = "N, online fractions per update (paper: 32)",
           .min = 1.0,
           .max = 1024.0});
  v.Field("target_quantiles", target_quantiles,
          {.help = "M, target fractions per update (paper: 32)",
           .min = 1.0,
           .max = 1024.0});
  v.Field("eval_quantiles", eval_quantiles,
          {.help = "K, quantiles for acting and evaluation (paper: 32): "
                   "evaluation at the K fixed midpoints; IQN (sampled) acts "
                   "during training at K fresh U(0, 1) draws",
           .min = 1.0,
           .max = 1024.0});
  v.Field("kappa", kappa,
          {.help = "Huber threshold κ of the quantile loss (paper: 1); 0 = "
                   "pinball loss",
           .min = 0.0});
  v.BeginSection("proposal",
                 "FQF fraction proposal net (fractions = \"proposed\")");
  proposal.Fields(v);
  v.EndSection();
}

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
  void Replay(const ReplayConfig& r) {
    Add("replay buffer",
        ReplayBuffer::BytesFor(r, spec_.obs_dim, spec_.feature_dim),
        Count(static_cast<double>(r.capacity)) + " transitions");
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
       .needs_states = true,
       .footprint = SfTableFootprint,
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
       .needs_states = true,
       .policy_quantiles =
           [](const LearnerConfig& c) { return c.tabular_dsf.num_quantiles; },
       .footprint =
           [](const LearnerConfig& c, const EnvSpec& spec, Footprint& f) {
             f.Table(double(spec.num_states) * spec.num_actions *
                         spec.feature_dim * c.tabular_dsf.num_quantiles,
                     "states x actions x features x quantiles");
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator& risk) {
             return std::unique_ptr<Learner>(
                 new TabularDsfLearner(c.tabular_dsf, spec, risk));
           }},
      {.info = {.kind = "sfdqn",
                .help = "deep successor features, SFDQN (Barreto et al. "
                        "2017), libtorch",
                .distributional = false},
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
           },
       .make =
           [](const LearnerConfig& c, const EnvSpec& spec, const TabularModel*,
              const RiskOperator&) {
             return std::unique_ptr<Learner>(new SfdqnLearner(c.sfdqn, spec));
           }},
      {.info = {.kind = "dsfdqn",
                .help = "deep distributional SFs, DSFDQN (Algorithm 1) with "
                        "fixed/sampled/proposed fractions, libtorch",
                .distributional = true},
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
  v.BeginSection("exact", "exact learner (value iteration on the model)");
  exact.Fields(v);
  v.EndSection();
  v.BeginSection("tabular_sf", "tabular SF learner");
  tabular_sf.Fields(v);
  v.EndSection();
  v.BeginSection("tabular_dsf", "tabular DSF learner");
  tabular_dsf.Fields(v);
  v.EndSection();
  v.BeginSection("sfdqn", "deep SF learner (SFDQN)");
  sfdqn.Fields(v);
  v.EndSection();
  v.BeginSection("dsfdqn", "deep DSF learner (DSFDQN, Algorithm 1)");
  dsfdqn.Fields(v);
  v.EndSection();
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
        "environment (four_room, deep_sea_treasure, random_mdp) or a deep "
        "learner");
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
