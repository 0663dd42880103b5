#include "dsf/nn/threads.h"

#include <ATen/Parallel.h>

#include "dsf/core/check.h"

// OpenBLAS's public setter (cblas.h of libopenblas-dev), declared here so
// that no BLAS header is needed.
extern "C" void openblas_set_num_threads(int num_threads);

namespace dsf {

void TorchThreadsConfig::Fields(FieldVisitor& v) {
  v.Field("intra_op", intra_op,
          {.help = "libtorch intra-op threads; with openblas > 1 the two "
                   "pools multiply (2 with openblas 1 is fastest on 2 cores)",
           .min = 1,
           .max = 256});
  v.Field("openblas", openblas,
          {.help = "OpenBLAS threads, a pool separate from libtorch's; keep 1 "
                   "when intra_op > 1",
           .min = 1,
           .max = 256});
}

void SetTorchThreads(int intra_op, int openblas) {
  DSF_CHECK_GE(intra_op, 1);
  DSF_CHECK_GE(openblas, 1);
  at::set_num_threads(intra_op);
  openblas_set_num_threads(openblas);
}

void SetTorchThreads(const TorchThreadsConfig& config) {
  SetTorchThreads(config.intra_op, config.openblas);
}

}  // namespace dsf
