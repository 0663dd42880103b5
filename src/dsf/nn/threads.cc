#include "dsf/nn/threads.h"

#include <ATen/Parallel.h>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "dsf/core/check.h"

// OpenBLAS's public setter (cblas.h of libopenblas-dev), declared here so
// that no BLAS header is needed.
extern "C" void openblas_set_num_threads(int num_threads);

namespace dsf {

void TorchThreadsConfig::Fields(FieldVisitor& v) {
  v.Field("intra_op", intra_op,
          {.help = "libtorch intra-op threads; with openblas > 1 the two "
                   "pools multiply (1 with openblas 2 is fastest on 2 cores)",
           .min = 1,
           .max = 256});
  v.Field("openblas", openblas,
          {.help = "OpenBLAS threads, a pool separate from libtorch's; keep 1 "
                   "when intra_op > 1, and when runs share the cores",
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

void KeepTensorBuffersInHeap() {
#ifdef __GLIBC__
  static const bool done = [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest (HEAP_MAX/2)
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    return true;
  }();
  (void)done;
#endif
}

}  // namespace dsf
