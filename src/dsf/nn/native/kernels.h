// The native engine's building blocks (docs/design.md §10): row-major
// matrix products through OpenBLAS's cblas_sgemm / cblas_sgemv, and the
// inner loops of the fused element-wise passes. Only kernels.cc includes
// cblas.h, so nothing above sees a BLAS header.
//
// Matrices are row-major with the leading dimension equal to the column
// count. A Linear layer's weight is W [out, in] as torch stores it, applied
// as z = x Wᵀ + b.
#ifndef DSF_NN_NATIVE_KERNELS_H_
#define DSF_NN_NATIVE_KERNELS_H_

#include <cstdint>

// The functions that run the fused loops are compiled three times, for
// AVX-512, for AVX2 with FMA and for the x86-64 baseline (SSE2), and the
// dynamic loader picks one for the CPU it runs on (GCC's target_clones, an
// ifunc): the loops below then run 8 or 16 floats wide where the CPU can.
// Elsewhere the baseline build alone.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    defined(__linux__)
#define DSF_NATIVE_CLONES \
  __attribute__((         \
      target_clones("arch=skylake-avx512", "arch=haswell", "default")))
#else
#define DSF_NATIVE_CLONES
#endif

namespace dsf::native {

// C [m, n] = alpha · op(A) op(B) + beta · C, op = transpose where asked;
// op(A) is [m, k], op(B) is [k, n].
void Gemm(bool trans_a, bool trans_b, int m, int n, int k, float alpha,
          const float* a, const float* b, float beta, float* c);

// y [m] = A [m, n] · x [n] (beta = 0).
void Gemv(int m, int n, const float* a, const float* x, float* y);

// Σ_i x_i y_i, summed in an order the compiler may vectorize.
inline float Dot(const float* x, const float* y, int n) {
  float s = 0.0f;
#pragma omp simd reduction(+ : s)
  for (int i = 0; i < n; ++i) s += x[i] * y[i];
  return s;
}

// y += alpha · x.
inline void Axpy(float alpha, const float* x, float* y, int n) {
#pragma omp simd
  for (int i = 0; i < n; ++i) y[i] += alpha * x[i];
}

// z [rows, n] ← ReLU(z + b) with b [n] broadcast over rows.
inline void BiasRelu(const float* b, float* z, int rows, int n) {
  for (int r = 0; r < rows; ++r) {
    float* row = z + int64_t{r} * n;
#pragma omp simd
    for (int j = 0; j < n; ++j) {
      const float v = row[j] + b[j];
      row[j] = v > 0.0f ? v : 0.0f;
    }
  }
}

// z [rows, n] ← z + b with b [n] broadcast over rows.
inline void Bias(const float* b, float* z, int rows, int n) {
  for (int r = 0; r < rows; ++r) Axpy(1.0f, b, z + int64_t{r} * n, n);
}

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_KERNELS_H_
