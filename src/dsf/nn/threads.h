// Thread pools of the deep learners' linear algebra (docs/design.md §10).
//
// libtorch's intra-op pool (OpenMP) and OpenBLAS's own pthread pool are
// separate: libtorch calls sgemm from inside its pool, so with both above 1
// the thread counts multiply and oversubscribe the cores. Measured on the
// idle 2-core dev machine (bench/dsf_update_bench and bench/sfdqn_bench at
// the Reacher defaults: DSF update B 256, N = M = K = 32, H 256, A 9, D 4;
// SF update B 256, H 256; 1024³ sgemm):
//
//   intra_op  openblas   DSF update (fixed)   SF update   sgemm
//       1         1          92 ms             2.36 ms    110 GFLOP/s
//       2         1          92 ms             2.79 ms    110 GFLOP/s
//       1         2          74 ms             2.21 ms    200 GFLOP/s
//
// The default (intra_op = 1, openblas = 2) is the fastest for both updates:
// their time is in sgemm, which OpenBLAS splits over both cores; libtorch's
// elementwise work is small next to it. (An earlier measurement under a
// parallel build had 2 / 1 ahead; on a loaded machine OpenMP's spin-waiting
// made 2 / 1 3-6x slower.) Keep one of the two at 1; when several runs
// share the cores (`dsf sweep --jobs N`), give each 1 / 1.
#ifndef DSF_NN_THREADS_H_
#define DSF_NN_THREADS_H_

#include "dsf/core/fields.h"

namespace dsf {

struct TorchThreadsConfig {
  int intra_op = 1;  // libtorch intra-op threads (at::set_num_threads)
  int openblas = 2;  // OpenBLAS threads (openblas_set_num_threads)
  void Fields(FieldVisitor& v);
};

// Sets both pools for the whole process. Call once at start-up, before the
// first tensor operation. REQUIRES: intra_op >= 1, openblas >= 1.
void SetTorchThreads(int intra_op, int openblas);
void SetTorchThreads(const TorchThreadsConfig& config);

// Keeps libtorch's activation buffers in glibc's heap instead of fresh
// mmap'ed pages. glibc serves blocks above its mmap threshold (128 KiB at
// start) with mmap and returns them on free, and trims the heap top above
// 2x that: a [256, 256] float activation (256 KiB) then costs fresh pages,
// page faults and zeroing on every update. Measured on FourRoom (SFDQN +
// GPI, Reacher defaults, 1 thread, loaded 2-core machine): 7.3 ms CPU per
// step before, 2.7 ms after. Process-wide and idempotent; the deep learners
// call it when they are made. No-op without glibc.
void KeepTensorBuffersInHeap();

}  // namespace dsf

#endif  // DSF_NN_THREADS_H_
