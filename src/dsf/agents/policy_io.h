// Serializing policies (for checkpoints and for `dsf transfer`): tabular SF
// and DSF tables, and the SFDQN / DSFDQN network policies (shape, network
// config, task w, evaluation fractions and parameters).
//
// A stream holds one policy of any kind; ReadPolicy reads back exactly what
// WritePolicy wrote (bit-for-bit tables), so a resumed run continues as if
// it had not stopped. Streams only: files are the experiments layer's
// business (docs/design.md §3).
//
// Format (version 1, little-endian): the common header, then a body that
// the policy's class writes and reads:
//
//   char[8]  magic "DSFPOLCY"
//   u32      version (1)
//   u32      kind: the tag of the policy's class (Policy::FileKind)
//   ...      the body (Policy::WriteFileBody)
//
// Each serializable class gives its tag and writes its body; the one table
// of kinds in policy_io.cc maps a tag read back to that class's reader.
// Adding a policy kind adds a row there (docs/adding_a_learner.md §6).
// The kinds: 1 tabular SF, 2 tabular DSF (table bodies, below), 3 SF
// network, 4 DSF network at K midpoints, 5 DSF network with an FQF
// proposal net, 6 SF network of the native engine (kind 3's body, read
// back as NativeSfPolicy) (agents/deep_policy.cc), 7 DSF network of the
// native engine (kind 4's body, read back as NativeDsfPolicy), 8 DSF
// network with an FQF proposal net of the native engine (kind 5's body,
// read back as NativeDsfPolicy with its proposal;
// agents/native_dsf_policy.cc).
#ifndef DSF_AGENTS_POLICY_IO_H_
#define DSF_AGENTS_POLICY_IO_H_

#include <cstdint>
#include <istream>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "dsf/agents/policy.h"
#include "dsf/core/status.h"

namespace dsf {

// Writes the policy (binary, versioned). Errors: a policy class without a
// policy file kind, a stream failure.
Status WritePolicy(const Policy& policy, std::ostream& out);

// Reads a policy written by WritePolicy. Errors: wrong format or version,
// an unknown kind, truncated or inconsistent data.
StatusOr<std::unique_ptr<Policy>> ReadPolicy(std::istream& in);

// The little-endian primitives of a policy body.
class PolicyWriter {
 public:
  explicit PolicyWriter(std::ostream& out) : out_(out) {}
  void Bytes(const void* p, size_t n);
  void U32(uint32_t x);
  void U64(uint64_t x);
  void Doubles(std::span<const double> xs);  // bit for bit
  // The stream, for bodies that embed another format (libtorch archives).
  std::ostream& stream() { return out_; }

 private:
  std::ostream& out_;
};

// Each read returns false once the stream ends early or fails.
class PolicyReader {
 public:
  explicit PolicyReader(std::istream& in) : in_(in) {}
  bool Bytes(void* p, size_t n);
  bool U32(uint32_t& x);
  bool U64(uint64_t& x);
  bool Doubles(std::span<double> xs);
  std::istream& stream() { return in_; }

 private:
  std::istream& in_;
};

// The error of a stream that ends inside `what` ("the task w").
Status PolicyTruncated(const std::string& what);

// Table bodies (kinds 1 and 2):
//
//   u64 × 4  S, A, D, N (N = 0 for a table without a quantile axis)
//   f64 × D  task w
//   f64      default entry: rows whose R entries all equal it are not stored
//   u64      number of runs
//   per run: u64 first state, u64 rows, then rows·R doubles (state-major)
//
// R is the row size of one state, A·D (N = 0) or A·N·D. Runs are
// increasing and disjoint; the states between them are default rows.
// Doubles are compared and written by their bits, so a round trip is exact
// (signed zeros and NaN payloads included).
struct PolicyTableShape {
  uint64_t s = 0, a = 0, d = 0;
  uint64_t n = 0;  // quantiles; 0: no quantile axis
  uint64_t RowSize() const { return a * d * (n == 0 ? 1 : n); }
};
// Writes a table body. REQUIRES: w.size() == D, table.size() == S·R.
Status WritePolicyTable(PolicyWriter& out, const PolicyTableShape& shape,
                        std::span<const double> w,
                        std::span<const double> table);

// A table body up to its rows.
struct PolicyTableHead {
  PolicyTableShape shape;
  std::vector<double> w;  // [D]
  double fill = 0;        // the default entry
};
// Reads the shape (S, A, D in [1, 2^31); N = 0 when !quantiles, else in
// [1, 2^31); at most 2^32 entries), w and the default entry.
StatusOr<PolicyTableHead> ReadPolicyTableHead(PolicyReader& in, bool quantiles);
// Reads the stored runs into table [S·R], whose entries are all head.fill.
Status ReadPolicyTableRows(PolicyReader& in, const PolicyTableShape& shape,
                           std::span<double> table);

}  // namespace dsf

#endif  // DSF_AGENTS_POLICY_IO_H_
