// Thread pools of the deep learners' linear algebra (DESIGN.md §10).
//
// libtorch's intra-op pool (OpenMP) and OpenBLAS's own pthread pool are
// separate: libtorch calls sgemm from inside its pool, so with both above 1
// the thread counts multiply and oversubscribe the cores. Measured on the
// 2-core dev machine (one DsfNetwork forward + backward at B 256, N 32,
// H 256, Reacher A 9, D 4; 8192×256×256 sgemm; a parallel build running):
//
//   intra_op  openblas   DSF fwd+bwd   sgemm
//       1         1        100 ms      95 GFLOP/s
//       2         1         65 ms      95 GFLOP/s
//       1         2         82 ms     155 GFLOP/s
//       2         2     107-127 ms    155 GFLOP/s
//
// The default (intra_op = 2, openblas = 1) is the fastest for the update:
// its elementwise work (cos, ReLU, Hadamard over B·N·H) runs in libtorch's
// pool. Keep one of the two at 1; on more cores raise intra_op.
#ifndef DSF_NN_THREADS_H_
#define DSF_NN_THREADS_H_

#include "dsf/core/fields.h"

namespace dsf {

struct TorchThreadsConfig {
  int intra_op = 2;  // libtorch intra-op threads (at::set_num_threads)
  int openblas = 1;  // OpenBLAS threads (openblas_set_num_threads)
  void Fields(FieldVisitor& v);
};

// Sets both pools for the whole process. Call once at start-up, before the
// first tensor operation. REQUIRES: intra_op >= 1, openblas >= 1.
void SetTorchThreads(int intra_op, int openblas);
void SetTorchThreads(const TorchThreadsConfig& config);

}  // namespace dsf

#endif  // DSF_NN_THREADS_H_
