#include "dsf/agents/policy_io.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "dsf/agents/deep_policy.h"
#include "dsf/agents/native_dsf_policy.h"
#include "dsf/agents/tabular_dsf.h"
#include "dsf/agents/tabular_sf.h"
#include "dsf/core/check.h"

namespace dsf {
namespace {

constexpr char kMagic[8] = {'D', 'S', 'F', 'P', 'O', 'L', 'C', 'Y'};
constexpr uint32_t kVersion = 1;
// Tables larger than this many entries (32 GiB of doubles) are refused when
// reading, so a corrupt header cannot ask for an absurd allocation.
constexpr uint64_t kMaxEntries = uint64_t{1} << 32;

// One policy file kind: the tag in the header, its name for messages, and
// the reader of its body (the class that writes it gives the same tag).
struct PolicyFileKind {
  uint32_t tag;
  std::string_view name;
  StatusOr<std::unique_ptr<Policy>> (*read)(PolicyReader& in);
};

// The one table of policy file kinds.
const std::vector<PolicyFileKind>& FileKinds() {
  static const std::vector<PolicyFileKind> kinds = [] {
    std::vector<PolicyFileKind> k = {
        {.tag = TabularSfPolicy::kFileKind,
         .name = "tabular SF",
         .read = &TabularSfPolicy::ReadFileBody},
        {.tag = TabularDsfPolicy::kFileKind,
         .name = "tabular DSF",
         .read = &TabularDsfPolicy::ReadFileBody},
        {.tag = SfNetPolicy::kFileKind,
         .name = "SF network",
         .read = &SfNetPolicy::ReadFileBody},
        {.tag = NativeSfPolicy::kFileKind,
         .name = "SF network of the native engine",
         .read = &NativeSfPolicy::ReadFileBody},
        {.tag = DsfNetPolicy::kFileKindMidpoints,
         .name = "DSF network",
         .read = &DsfNetPolicy::ReadMidpointsFileBody},
        {.tag = DsfNetPolicy::kFileKindProposed,
         .name = "DSF network with a fraction proposal net",
         .read = &DsfNetPolicy::ReadProposedFileBody},
        {.tag = NativeDsfPolicy::kFileKind,
         .name = "DSF network of the native engine",
         .read = &NativeDsfPolicy::ReadFileBody},
        {.tag = NativeDsfPolicy::kFileKindProposed,
         .name = "DSF network with a fraction proposal net of the native "
                 "engine",
         .read = &NativeDsfPolicy::ReadProposedFileBody},
    };
    for (size_t i = 0; i < k.size(); ++i) {
      DSF_CHECK_MSG(k[i].tag != 0, "policy file kind 0 is reserved");
      for (size_t j = 0; j < i; ++j) {
        DSF_CHECK_MSG(k[i].tag != k[j].tag,
                      "two policy file kinds share a tag");
      }
    }
    return k;
  }();
  return kinds;
}

const PolicyFileKind* FindFileKind(uint32_t tag) {
  for (const PolicyFileKind& k : FileKinds()) {
    if (k.tag == tag) return &k;
  }
  return nullptr;
}

// "1 = tabular SF, 2 = tabular DSF, ..."
std::string FileKindList() {
  std::string out;
  for (const PolicyFileKind& k : FileKinds()) {
    if (!out.empty()) out += ", ";
    out += std::to_string(k.tag) + " = " + std::string(k.name);
  }
  return out;
}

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

bool RowIsConstant(std::span<const double> row, uint64_t bits) {
  for (double x : row) {
    if (Bits(x) != bits) return false;
  }
  return true;
}

// Which rows of a table are constant, and the value of each that is: one
// pass over the table, so the writer reads it once.
struct ConstantRows {
  std::vector<uint8_t> constant;  // [S] 1: every entry of the row is equal
  std::vector<uint64_t> bits;     // [S] that entry's bits, where constant
};
ConstantRows FindConstantRows(const PolicyTableShape& shape,
                              std::span<const double> table) {
  const uint64_t r = shape.RowSize();
  ConstantRows rows;
  rows.constant.resize(shape.s);
  rows.bits.resize(shape.s);
  for (uint64_t s = 0; s < shape.s; ++s) {
    const std::span<const double> row = table.subspan(s * r, r);
    rows.bits[s] = Bits(row[0]);
    rows.constant[s] = RowIsConstant(row, rows.bits[s]) ? 1 : 0;
  }
  return rows;
}

// The most common value among rows that are constant (ties: the smallest
// bit pattern), or 0 when no row is.
double DefaultEntry(const ConstantRows& rows) {
  std::unordered_map<uint64_t, uint64_t> counts;
  // constant rows come in long runs of one value (the unvisited states'
  // init): count a run's rows at once instead of one hash lookup each
  uint64_t run_bits = 0, run_rows = 0;
  for (size_t s = 0; s < rows.constant.size(); ++s) {
    if (!rows.constant[s]) continue;
    const uint64_t bits = rows.bits[s];
    if (run_rows > 0 && bits != run_bits) {
      counts[run_bits] += run_rows;
      run_rows = 0;
    }
    run_bits = bits;
    ++run_rows;
  }
  if (run_rows > 0) counts[run_bits] += run_rows;
  uint64_t best_bits = Bits(0.0), best_count = 0;
  for (const auto& [bits, count] : counts) {
    if (count > best_count || (count == best_count && bits < best_bits)) {
      best_bits = bits;
      best_count = count;
    }
  }
  return std::bit_cast<double>(best_bits);
}

}  // namespace

void PolicyWriter::Bytes(const void* p, size_t n) {
  out_.write(static_cast<const char*>(p), static_cast<std::streamsize>(n));
}
void PolicyWriter::U32(uint32_t x) {
  x = ToLittleEndian32(x);
  Bytes(&x, sizeof(x));
}
void PolicyWriter::U64(uint64_t x) {
  ToLittleEndian({&x, 1});
  Bytes(&x, sizeof(x));
}
// Doubles in chunks, so a big-endian host swaps a bounded copy.
void PolicyWriter::Doubles(std::span<const double> xs) {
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

bool PolicyReader::Bytes(void* p, size_t n) {
  in_.read(static_cast<char*>(p), static_cast<std::streamsize>(n));
  return static_cast<size_t>(in_.gcount()) == n;
}
bool PolicyReader::U32(uint32_t& x) {
  if (!Bytes(&x, sizeof(x))) return false;
  x = ToLittleEndian32(x);
  return true;
}
bool PolicyReader::U64(uint64_t& x) {
  if (!Bytes(&x, sizeof(x))) return false;
  ToLittleEndian({&x, 1});
  return true;
}
bool PolicyReader::Doubles(std::span<double> xs) {
  if (!Bytes(xs.data(), xs.size() * sizeof(double))) return false;
  if constexpr (std::endian::native == std::endian::big) {
    for (double& x : xs) {
      x = std::bit_cast<double>(__builtin_bswap64(std::bit_cast<uint64_t>(x)));
    }
  }
  return true;
}

Status PolicyTruncated(const std::string& what) {
  return Status::InvalidArgument("policy stream is truncated: it ends inside " +
                                 what);
}

Status WritePolicyTable(PolicyWriter& out, const PolicyTableShape& shape,
                        std::span<const double> w,
                        std::span<const double> table) {
  for (uint64_t x : {shape.s, shape.a, shape.d, shape.n}) out.U64(x);
  out.Doubles(w);

  // Runs of consecutive non-default rows.
  const uint64_t r = shape.RowSize();
  const ConstantRows constant = FindConstantRows(shape, table);
  const double fill = DefaultEntry(constant);
  const uint64_t fill_bits = Bits(fill);
  std::vector<std::pair<uint64_t, uint64_t>> runs;  // (first state, rows)
  for (uint64_t s = 0; s < shape.s; ++s) {
    if (constant.constant[s] && constant.bits[s] == fill_bits) continue;
    if (!runs.empty() && runs.back().first + runs.back().second == s) {
      ++runs.back().second;
    } else {
      runs.push_back({s, 1});
    }
  }
  out.Doubles({&fill, 1});
  out.U64(runs.size());
  for (const auto& [first, rows] : runs) {
    out.U64(first);
    out.U64(rows);
    out.Doubles(table.subspan(first * r, rows * r));
  }
  if (!out.stream()) {
    return Status::IoError("writing the policy failed (stream error)");
  }
  return Status::Ok();
}

StatusOr<PolicyTableHead> ReadPolicyTableHead(PolicyReader& in,
                                              bool quantiles) {
  // Shape: S, A, D, N, each a positive int (N = 0 without quantiles).
  uint64_t dims[4];
  const char* names[4] = {"S", "A", "D", "N"};
  for (int i = 0; i < 4; ++i) {
    if (!in.U64(dims[i])) {
      return PolicyTruncated(std::string("the size ") + names[i]);
    }
  }
  PolicyTableHead head;
  head.shape = {.s = dims[0], .a = dims[1], .d = dims[2], .n = dims[3]};
  const auto [s, a, d, n] = dims;
  const uint64_t int_max = std::numeric_limits<int>::max();
  for (int i = 0; i < 3; ++i) {
    if (dims[i] == 0 || dims[i] > int_max) {
      return Status::InvalidArgument(std::string("policy size ") + names[i] +
                                     " = " + std::to_string(dims[i]) +
                                     " is out of range [1, 2^31)");
    }
  }
  if (!quantiles ? n != 0 : (n == 0 || n > int_max)) {
    return Status::InvalidArgument(
        "policy size N = " + std::to_string(n) +
        (!quantiles ? " but an SF policy has N = 0"
                    : " is out of range [1, 2^31) for a DSF policy"));
  }
  const uint64_t r = head.shape.RowSize();
  if (a * d > kMaxEntries || r > kMaxEntries || s > kMaxEntries / r) {
    return Status::InvalidArgument("policy table of S = " + std::to_string(s) +
                                   ", A = " + std::to_string(a) +
                                   ", D = " + std::to_string(d) +
                                   ", N = " + std::to_string(n) +
                                   " is too large (more than 2^32 entries)");
  }

  // Task w and the default entry.
  head.w.resize(d);
  if (!in.Doubles(head.w)) return PolicyTruncated("the task w");
  if (!in.Doubles({&head.fill, 1})) return PolicyTruncated("the default entry");
  return head;
}

Status ReadPolicyTableRows(PolicyReader& in, const PolicyTableShape& shape,
                           std::span<double> table) {
  const uint64_t s = shape.s;
  const uint64_t r = shape.RowSize();
  uint64_t num_runs = 0;
  if (!in.U64(num_runs)) return PolicyTruncated("the run count");
  if (num_runs > s) {
    return Status::InvalidArgument(
        "policy stream claims " + std::to_string(num_runs) +
        " runs of rows for " + std::to_string(s) + " states");
  }
  uint64_t next_free = 0;  // first state a run may start at
  for (uint64_t k = 0; k < num_runs; ++k) {
    uint64_t first = 0, rows = 0;
    if (!in.U64(first) || !in.U64(rows)) return PolicyTruncated("a run header");
    if (first < next_free || rows == 0 || first >= s || rows > s - first) {
      return Status::InvalidArgument(
          "policy stream run " + std::to_string(k) + " (states " +
          std::to_string(first) + " + " + std::to_string(rows) +
          ") is empty, overlaps an earlier run or passes S = " +
          std::to_string(s));
    }
    if (!in.Doubles(table.subspan(first * r, rows * r))) {
      return PolicyTruncated("the rows of run " + std::to_string(k));
    }
    next_free = first + rows;
  }
  return Status::Ok();
}

Status WritePolicy(const Policy& policy, std::ostream& out) {
  const uint32_t tag = policy.FileKind();
  if (tag == 0 || FindFileKind(tag) == nullptr) {
    return Status::InvalidArgument(
        "cannot write this policy: its class has no policy file kind "
        "(Policy::FileKind; the kinds are " +
        FileKindList() + ")");
  }
  PolicyWriter wr(out);
  wr.Bytes(kMagic, sizeof(kMagic));
  wr.U32(kVersion);
  wr.U32(tag);
  DSF_RETURN_IF_ERROR(policy.WriteFileBody(wr));
  if (!out) return Status::IoError("writing the policy failed (stream error)");
  return Status::Ok();
}

StatusOr<std::unique_ptr<Policy>> ReadPolicy(std::istream& in) {
  PolicyReader rd(in);

  // Header: magic, version, kind.
  char magic[sizeof(kMagic)];
  if (!rd.Bytes(magic, sizeof(magic))) {
    return PolicyTruncated("the magic string");
  }
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return Status::InvalidArgument(
        "not a dsf policy stream (bad magic string; expected \"DSFPOLCY\")");
  }
  uint32_t version = 0, tag = 0;
  if (!rd.U32(version)) return PolicyTruncated("the version");
  if (version != kVersion) {
    return Status::InvalidArgument("unsupported policy format version " +
                                   std::to_string(version) +
                                   " (this build "
                                   "reads version " +
                                   std::to_string(kVersion) + ")");
  }
  if (!rd.U32(tag)) return PolicyTruncated("the policy kind");
  const PolicyFileKind* kind = FindFileKind(tag);
  if (kind == nullptr) {
    return Status::InvalidArgument("unknown policy kind " +
                                   std::to_string(tag) + " (" + FileKindList() +
                                   ")");
  }
  return kind->read(rd);
}

}  // namespace dsf
