// Serializing policies (for checkpoints and for `dsf transfer`): tabular SF
// and DSF tables, and the SFDQN / DSFDQN network policies (shape, network
// config, task w, evaluation fractions and parameters).
//
// A stream holds one policy of any kind; ReadPolicy reads back exactly what
// WritePolicy wrote (bit-for-bit tables), so a resumed run continues as if
// it had not stopped. Streams only: files are the experiments layer's
// business (docs/design.md §3).
#ifndef DSF_AGENTS_POLICY_IO_H_
#define DSF_AGENTS_POLICY_IO_H_

#include <istream>
#include <memory>
#include <ostream>

#include "dsf/agents/policy.h"
#include "dsf/core/status.h"

namespace dsf {

// Writes the policy (binary, versioned). Errors: a policy kind that cannot
// be written, a stream failure.
Status WritePolicy(const Policy& policy, std::ostream& out);

// Reads a policy written by WritePolicy. Errors: wrong format or version,
// truncated or inconsistent data.
StatusOr<std::unique_ptr<Policy>> ReadPolicy(std::istream& in);

}  // namespace dsf

#endif  // DSF_AGENTS_POLICY_IO_H_
