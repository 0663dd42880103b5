#include "dsf/agents/policy_io.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/deep_training.h"
#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"

namespace dsf {
namespace {

// The format, version 1, all integers and doubles little-endian:
//
//   char[8]  magic "DSFPOLCY"
//   u32      version (1)
//   u32      kind (1 tabular SF, 2 tabular DSF)
//   u64 × 4  S, A, D, N (N = 0 for an SF policy)
//   f64 × D  task w
//   f64      default entry: rows whose R entries all equal it are not stored
//   u64      number of runs
//   per run: u64 first state, u64 rows, then rows·R doubles (state-major)
//
// R is the row size of one state, A·D (SF) or A·N·D (DSF). Runs are
// increasing and disjoint; the states between them are default rows.
// Doubles are compared and written by their bits, so a round trip is exact
// (signed zeros and NaN payloads included).
//
// Network policies (kinds 3 and 4) follow the kind with their own body:
//
//   u64 × 3  O, A, D (observation size, actions, features)
//   kind 3 (SfNetPolicy):  u64 × 2  hidden, hidden_layers
//   kind 4 (DsfNetPolicy): u64 × 3  hidden, num_cosines, K eval quantiles
//   kind 5 (DsfNetPolicy with an FQF proposal net):
//            u64 × 4  hidden, num_cosines, K proposed fractions,
//                     proposal hidden
//   f64 × D  task w
//   the parameters and buffers as one length-prefixed libtorch archive
//            (WriteModule), float32 bit for bit; kind 5 then the proposal
//            net's archive
constexpr char kMagic[8] = {'D', 'S', 'F', 'P', 'O', 'L', 'C', 'Y'};
constexpr uint32_t kVersion = 1;
constexpr uint32_t kKindSf = 1;
constexpr uint32_t kKindDsf = 2;
constexpr uint32_t kKindSfNet = 3;
constexpr uint32_t kKindDsfNet = 4;
constexpr uint32_t kKindDsfNetProposed = 5;
// Networks of more parameters than this (8 GiB of floats) are refused.
constexpr double kMaxNetworkParameters = double(uint64_t{1} << 31);
// Tables larger than this many entries (32 GiB of doubles) are refused when
// reading, so a corrupt header cannot ask for an absurd allocation.
constexpr uint64_t kMaxEntries = uint64_t{1} << 32;

uint64_t Bits(double x) { return std::bit_cast<uint64_t>(x); }

// Byte-swaps in place on a big-endian host (the format is little-endian).
void ToLittleEndian(std::span<uint64_t> words) {
  if constexpr (std::endian::native == std::endian::big) {
    for (uint64_t& x : words) x = __builtin_bswap64(x);
  }
}
uint32_t ToLittleEndian32(uint32_t x) {
  if constexpr (std::endian::native == std::endian::big) {
    return __builtin_bswap32(x);
  }
  return x;
}

class Writer {
 public:
  explicit Writer(std::ostream& out) : out_(out) {}
  void Bytes(const void* p, size_t n) {
    out_.write(static_cast<const char*>(p), static_cast<std::streamsize>(n));
  }
  void U32(uint32_t x) {
    x = ToLittleEndian32(x);
    Bytes(&x, sizeof(x));
  }
  void U64(uint64_t x) {
    ToLittleEndian({&x, 1});
    Bytes(&x, sizeof(x));
  }
  // Doubles in chunks, so a big-endian host swaps a bounded copy.
  void Doubles(std::span<const double> xs) {
    if constexpr (std::endian::native == std::endian::little) {
      Bytes(xs.data(), xs.size() * sizeof(double));
    } else {
      uint64_t chunk[512];
      for (size_t i = 0; i < xs.size(); i += 512) {
        const size_t n = std::min<size_t>(512, xs.size() - i);
        std::memcpy(chunk, xs.data() + i, n * sizeof(double));
        ToLittleEndian({chunk, n});
        Bytes(chunk, n * sizeof(double));
      }
    }
  }

 private:
  std::ostream& out_;
};

class Reader {
 public:
  explicit Reader(std::istream& in) : in_(in) {}
  // False once the stream ends early or fails.
  bool Bytes(void* p, size_t n) {
    in_.read(static_cast<char*>(p), static_cast<std::streamsize>(n));
    return static_cast<size_t>(in_.gcount()) == n;
  }
  bool U32(uint32_t& x) {
    if (!Bytes(&x, sizeof(x))) return false;
    x = ToLittleEndian32(x);
    return true;
  }
  bool U64(uint64_t& x) {
    if (!Bytes(&x, sizeof(x))) return false;
    ToLittleEndian({&x, 1});
    return true;
  }
  bool Doubles(std::span<double> xs) {
    if (!Bytes(xs.data(), xs.size() * sizeof(double))) return false;
    if constexpr (std::endian::native == std::endian::big) {
      for (double& x : xs) {
        x = std::bit_cast<double>(
            __builtin_bswap64(std::bit_cast<uint64_t>(x)));
      }
    }
    return true;
  }

 private:
  std::istream& in_;
};

// A policy's shape and tables as the format sees them.
struct TableView {
  uint32_t kind;
  uint64_t s, a, d, n;
  std::span<const double> w;      // [D]
  std::span<const double> table;  // [S*R]
  uint64_t RowSize() const { return a * d * (kind == kKindDsf ? n : 1); }
};

bool RowIsConstant(std::span<const double> row, uint64_t bits) {
  for (double x : row) {
    if (Bits(x) != bits) return false;
  }
  return true;
}

// The most common value among rows that are constant (ties: the smallest
// bit pattern), or 0 when no row is.
double DefaultEntry(const TableView& v) {
  const uint64_t r = v.RowSize();
  std::unordered_map<uint64_t, uint64_t> counts;
  for (uint64_t s = 0; s < v.s; ++s) {
    const std::span<const double> row = v.table.subspan(s * r, r);
    if (RowIsConstant(row, Bits(row[0]))) ++counts[Bits(row[0])];
  }
  uint64_t best_bits = Bits(0.0), best_count = 0;
  for (const auto& [bits, count] : counts) {
    if (count > best_count || (count == best_count && bits < best_bits)) {
      best_bits = bits;
      best_count = count;
    }
  }
  return std::bit_cast<double>(best_bits);
}

Status WriteTable(const TableView& v, std::ostream& out) {
  Writer wr(out);
  wr.Bytes(kMagic, sizeof(kMagic));
  wr.U32(kVersion);
  wr.U32(v.kind);
  for (uint64_t x : {v.s, v.a, v.d, v.n}) wr.U64(x);
  wr.Doubles(v.w);

  // Runs of consecutive non-default rows.
  const uint64_t r = v.RowSize();
  const double fill = DefaultEntry(v);
  std::vector<std::pair<uint64_t, uint64_t>> runs;  // (first state, rows)
  for (uint64_t s = 0; s < v.s; ++s) {
    if (RowIsConstant(v.table.subspan(s * r, r), Bits(fill))) continue;
    if (!runs.empty() && runs.back().first + runs.back().second == s) {
      ++runs.back().second;
    } else {
      runs.push_back({s, 1});
    }
  }
  wr.Doubles({&fill, 1});
  wr.U64(runs.size());
  for (const auto& [first, rows] : runs) {
    wr.U64(first);
    wr.U64(rows);
    wr.Doubles(v.table.subspan(first * r, rows * r));
  }
  if (!out) return Status::IoError("writing the policy failed (stream error)");
  return Status::Ok();
}

Status Truncated(const std::string& what) {
  return Status::InvalidArgument("policy stream is truncated: it ends inside " +
                                 what);
}

Status WriteNetwork(uint32_t kind, std::span<const uint64_t> dims,
                    std::span<const double> w, const torch::nn::Module& module,
                    std::ostream& out) {
  Writer wr(out);
  wr.Bytes(kMagic, sizeof(kMagic));
  wr.U32(kVersion);
  wr.U32(kind);
  for (uint64_t x : dims) wr.U64(x);
  wr.Doubles(w);
  if (!out) return Status::IoError("writing the policy failed (stream error)");
  return WriteModule(module, out);
}

// A u64 field of a network header, in [lo, hi].
Status ReadBounded(Reader& rd, const char* name, uint64_t lo, uint64_t hi,
                   uint64_t& x) {
  if (!rd.U64(x)) return Truncated(std::string("the size ") + name);
  if (x < lo || x > hi) {
    return Status::InvalidArgument(std::string("policy network size ") + name +
                                   " = " + std::to_string(x) +
                                   " is out of range [" + std::to_string(lo) +
                                   ", " + std::to_string(hi) + "]");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<Policy>> ReadNetworkPolicy(uint32_t kind, Reader& rd,
                                                    std::istream& in) {
  // Shape and network config, each within the range its config allows.
  const uint64_t int_max = std::numeric_limits<int>::max();
  uint64_t o = 0, a = 0, d = 0, hidden = 0, second = 0, k = 0;
  uint64_t proposal_hidden = 0;
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "O", 1, int_max, o));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "A", 1, int_max, a));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "D", 1, int_max, d));
  DSF_RETURN_IF_ERROR(ReadBounded(rd, "hidden", 1, 65536, hidden));
  if (kind == kKindSfNet) {
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "hidden_layers", 1, 16, second));
  } else {
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "num_cosines", 1, 4096, second));
    DSF_RETURN_IF_ERROR(ReadBounded(rd, "K", 1, 1024, k));
    if (kind == kKindDsfNetProposed) {
      DSF_RETURN_IF_ERROR(
          ReadBounded(rd, "proposal hidden", 1, 65536, proposal_hidden));
    }
  }
  const double h = double(hidden);
  const double params = kind == kKindSfNet
                            ? double(o) * h + double(second - 1) * h * h +
                                  h * double(a) * double(d)
                            : double(o) * h + double(second) * h + h * h +
                                  h * double(a) * double(d);
  if (params > kMaxNetworkParameters) {
    return Status::InvalidArgument(
        "policy network of O = " + std::to_string(o) +
        ", A = " + std::to_string(a) + ", D = " + std::to_string(d) +
        ", hidden = " + std::to_string(hidden) +
        " is too large (more than 2^31 parameters)");
  }
  std::vector<double> w(d);
  if (!rd.Doubles(w)) return Truncated("the task w");

  // The network, built with the config's shape, then its saved tensors.
  PreserveTorchRng preserve_rng;
  if (kind == kKindSfNet) {
    SfNetworkConfig config;
    config.hidden = static_cast<int>(hidden);
    config.hidden_layers = static_cast<int>(second);
    SfNetwork net(static_cast<int>(o), static_cast<int>(a), static_cast<int>(d),
                  config);
    DSF_RETURN_IF_ERROR(ReadModule(in, *net).WithContext("policy network"));
    return std::unique_ptr<Policy>(
        std::make_unique<SfNetPolicy>(std::move(net), std::move(w)));
  }
  DsfNetworkConfig config;
  config.hidden = static_cast<int>(hidden);
  config.num_cosines = static_cast<int>(second);
  DsfNetwork net(static_cast<int>(o), static_cast<int>(a), static_cast<int>(d),
                 config);
  DSF_RETURN_IF_ERROR(ReadModule(in, *net).WithContext("policy network"));
  if (kind == kKindDsfNet) {
    return std::unique_ptr<Policy>(std::make_unique<DsfNetPolicy>(
        std::move(net), std::move(w), static_cast<int>(k)));
  }
  FractionProposalConfig proposal_config;
  proposal_config.hidden = static_cast<int>(proposal_hidden);
  proposal_config.num_fractions = static_cast<int>(k);
  FractionProposalNet proposal(static_cast<int>(hidden), proposal_config);
  DSF_RETURN_IF_ERROR(
      ReadModule(in, *proposal).WithContext("policy fraction proposal net"));
  return std::unique_ptr<Policy>(std::make_unique<DsfNetPolicy>(
      std::move(net), std::move(w), std::move(proposal)));
}

}  // namespace

Status WritePolicy(const Policy& policy, std::ostream& out) {
  if (const auto* sf = dynamic_cast<const TabularSfPolicy*>(&policy)) {
    return WriteTable({.kind = kKindSf,
                       .s = static_cast<uint64_t>(sf->num_states()),
                       .a = static_cast<uint64_t>(sf->NumActions()),
                       .d = static_cast<uint64_t>(sf->FeatureDim()),
                       .n = 0,
                       .w = sf->Task(),
                       .table = sf->psi_table()},
                      out);
  }
  if (const auto* dsf = dynamic_cast<const TabularDsfPolicy*>(&policy)) {
    return WriteTable({.kind = kKindDsf,
                       .s = static_cast<uint64_t>(dsf->num_states()),
                       .a = static_cast<uint64_t>(dsf->NumActions()),
                       .d = static_cast<uint64_t>(dsf->FeatureDim()),
                       .n = static_cast<uint64_t>(dsf->NumQuantiles()),
                       .w = dsf->Task(),
                       .table = dsf->quantile_table()},
                      out);
  }
  if (const auto* net = dynamic_cast<const SfNetPolicy*>(&policy)) {
    const SfNetworkImpl& n = *net->network();
    const uint64_t dims[5] = {uint64_t(n.obs_dim()), uint64_t(n.num_actions()),
                              uint64_t(n.feature_dim()),
                              uint64_t(n.config().hidden),
                              uint64_t(n.config().hidden_layers)};
    return WriteNetwork(kKindSfNet, dims, net->Task(), n, out);
  }
  if (const auto* net = dynamic_cast<const DsfNetPolicy*>(&policy)) {
    const DsfNetworkImpl& n = *net->network();
    const uint64_t dims[6] = {uint64_t(n.obs_dim()),
                              uint64_t(n.num_actions()),
                              uint64_t(n.feature_dim()),
                              uint64_t(n.config().hidden),
                              uint64_t(n.config().num_cosines),
                              uint64_t(net->NumQuantiles())};
    if (!net->FractionsDependOnState()) {
      return WriteNetwork(kKindDsfNet, dims, net->Task(), n, out);
    }
    const FractionProposalNetImpl& proposal = *net->proposal();
    const uint64_t proposed_dims[7] = {dims[0],
                                       dims[1],
                                       dims[2],
                                       dims[3],
                                       dims[4],
                                       dims[5],
                                       uint64_t(proposal.hidden())};
    DSF_RETURN_IF_ERROR(
        WriteNetwork(kKindDsfNetProposed, proposed_dims, net->Task(), n, out));
    return WriteModule(proposal, out);
  }
  return Status::InvalidArgument(
      "cannot write this policy: only tabular SF / DSF and network SF / DSF "
      "(SFDQN, DSFDQN) policies are serializable");
}

StatusOr<std::unique_ptr<Policy>> ReadPolicy(std::istream& in) {
  Reader rd(in);

  // Header: magic, version, kind.
  char magic[sizeof(kMagic)];
  if (!rd.Bytes(magic, sizeof(magic))) return Truncated("the magic string");
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return Status::InvalidArgument(
        "not a dsf policy stream (bad magic string; expected \"DSFPOLCY\")");
  }
  uint32_t version = 0, kind = 0;
  if (!rd.U32(version)) return Truncated("the version");
  if (version != kVersion) {
    return Status::InvalidArgument("unsupported policy format version " +
                                   std::to_string(version) +
                                   " (this build "
                                   "reads version " +
                                   std::to_string(kVersion) + ")");
  }
  if (!rd.U32(kind)) return Truncated("the policy kind");
  if (kind == kKindSfNet || kind == kKindDsfNet ||
      kind == kKindDsfNetProposed) {
    return ReadNetworkPolicy(kind, rd, in);
  }
  if (kind != kKindSf && kind != kKindDsf) {
    return Status::InvalidArgument(
        "unknown policy kind " + std::to_string(kind) +
        " (1 = tabular SF, 2 = tabular DSF, 3 = SF network, 4 = DSF "
        "network, 5 = DSF network with a fraction proposal net)");
  }

  // Shape: S, A, D, N, each a positive int (N = 0 for SF).
  uint64_t dims[4];
  const char* names[4] = {"S", "A", "D", "N"};
  for (int i = 0; i < 4; ++i) {
    if (!rd.U64(dims[i])) return Truncated(std::string("the size ") + names[i]);
  }
  const auto [s, a, d, n] = dims;
  const uint64_t int_max = std::numeric_limits<int>::max();
  for (int i = 0; i < 3; ++i) {
    if (dims[i] == 0 || dims[i] > int_max) {
      return Status::InvalidArgument(std::string("policy size ") + names[i] +
                                     " = " + std::to_string(dims[i]) +
                                     " is out of range [1, 2^31)");
    }
  }
  if (kind == kKindSf ? n != 0 : (n == 0 || n > int_max)) {
    return Status::InvalidArgument(
        "policy size N = " + std::to_string(n) +
        (kind == kKindSf ? " but an SF policy has N = 0"
                         : " is out of range [1, 2^31) for a DSF policy"));
  }
  const uint64_t r = a * d * (kind == kKindDsf ? n : 1);
  if (a * d > kMaxEntries || r > kMaxEntries || s > kMaxEntries / r) {
    return Status::InvalidArgument("policy table of S = " + std::to_string(s) +
                                   ", A = " + std::to_string(a) +
                                   ", D = " + std::to_string(d) +
                                   ", N = " + std::to_string(n) +
                                   " is too large (more than 2^32 entries)");
  }

  // Task w and the default entry.
  std::vector<double> w(d);
  if (!rd.Doubles(w)) return Truncated("the task w");
  double fill = 0;
  if (!rd.Doubles({&fill, 1})) return Truncated("the default entry");

  // The table: default rows, then the stored runs.
  std::unique_ptr<Policy> policy;
  std::span<double> table;
  if (kind == kKindSf) {
    auto p = std::make_unique<TabularSfPolicy>(
        static_cast<int>(s), static_cast<int>(a), static_cast<int>(d),
        std::move(w), fill);
    table = p->mutable_psi_table();
    policy = std::move(p);
  } else {
    auto p = std::make_unique<TabularDsfPolicy>(
        static_cast<int>(s), static_cast<int>(a), static_cast<int>(d),
        static_cast<int>(n), std::move(w), fill);
    table = p->mutable_quantile_table();
    policy = std::move(p);
  }
  uint64_t num_runs = 0;
  if (!rd.U64(num_runs)) return Truncated("the run count");
  if (num_runs > s) {
    return Status::InvalidArgument(
        "policy stream claims " + std::to_string(num_runs) +
        " runs of rows for " + std::to_string(s) + " states");
  }
  uint64_t next_free = 0;  // first state a run may start at
  for (uint64_t k = 0; k < num_runs; ++k) {
    uint64_t first = 0, rows = 0;
    if (!rd.U64(first) || !rd.U64(rows)) return Truncated("a run header");
    if (first < next_free || rows == 0 || first >= s || rows > s - first) {
      return Status::InvalidArgument(
          "policy stream run " + std::to_string(k) + " (states " +
          std::to_string(first) + " + " + std::to_string(rows) +
          ") is empty, overlaps an earlier run or passes S = " +
          std::to_string(s));
    }
    if (!rd.Doubles(table.subspan(first * r, rows * r))) {
      return Truncated("the rows of run " + std::to_string(k));
    }
    next_free = first + rows;
  }
  return policy;
}

}  // namespace dsf
