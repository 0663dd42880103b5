#include "dsf/agents/exact_config.h"

namespace dsf {

void ExactConfig::Fields(FieldVisitor& v) {
  v.Field("tol", tol,
          {.help = "value iteration stops when the max-norm change is below "
                   "this",
           .min = 0.0,
           .min_exclusive = true,
           .max = 1.0});
}

}  // namespace dsf
