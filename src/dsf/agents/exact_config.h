// The exact learner's config (agents/exact_learner.h), without the learner:
// the registry (agents/learners.h) and the run config include it.
#ifndef DSF_AGENTS_EXACT_CONFIG_H_
#define DSF_AGENTS_EXACT_CONFIG_H_

#include "dsf/core/fields.h"

namespace dsf {

// The exact learner has no hyper-parameters beyond its DP tolerance.
struct ExactConfig {
  double tol = 1e-10;  // value iteration stops when max-norm change < tol
  void Fields(FieldVisitor& v);
};

}  // namespace dsf

#endif  // DSF_AGENTS_EXACT_CONFIG_H_
