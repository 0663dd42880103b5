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
// AVX-512, for AVX2 and for the x86-64 baseline (SSE2), and the dynamic
// loader picks one for the CPU it runs on (GCC's target_clones, an ifunc):
// the loops below then run 16 or 8 floats wide where the CPU can. The
// clones name instruction sets, not CPUs ("arch="), so that the inline
// helpers below still inline into them. Elsewhere the baseline build alone.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    defined(__linux__)
#define DSF_NATIVE_CLONES \
  __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define DSF_NATIVE_CLONES
#endif
// The helpers below are forced inline: GCC otherwise keeps the larger ones
// out of line, compiled for the baseline only.
#if defined(__GNUC__)
#define DSF_NATIVE_INLINE inline __attribute__((always_inline))
#else
#define DSF_NATIVE_INLINE inline
#endif

namespace dsf::native {

// C [m, n] = alpha · op(A) op(B) + beta · C, op = transpose where asked;
// op(A) is [m, k], op(B) is [k, n].
void Gemm(bool trans_a, bool trans_b, int m, int n, int k, float alpha,
          const float* a, const float* b, float beta, float* c);

// y [m] = A [m, n] · x [n] (beta = 0).
void Gemv(int m, int n, const float* a, const float* x, float* y);

// Σ_i x_i y_i, summed in an order the compiler may vectorize.
DSF_NATIVE_INLINE float Dot(const float* x, const float* y, int n) {
  float s = 0.0f;
#pragma omp simd reduction(+ : s)
  for (int i = 0; i < n; ++i) s += x[i] * y[i];
  return s;
}

// out [k] = rows [k, n] · x [n]: k dot products, four at a time so that
// each load of x serves four rows.
DSF_NATIVE_INLINE void DotRows(const float* rows, int k, const float* x, int n,
                               float* out) {
  int i = 0;
  for (; i + 4 <= k; i += 4) {
    const float* r0 = rows + int64_t{i} * n;
    const float* r1 = r0 + n;
    const float* r2 = r1 + n;
    const float* r3 = r2 + n;
    float s0 = 0.0f, s1 = 0.0f, s2 = 0.0f, s3 = 0.0f;
#pragma omp simd reduction(+ : s0, s1, s2, s3)
    for (int j = 0; j < n; ++j) {
      s0 += r0[j] * x[j];
      s1 += r1[j] * x[j];
      s2 += r2[j] * x[j];
      s3 += r3[j] * x[j];
    }
    out[i] = s0;
    out[i + 1] = s1;
    out[i + 2] = s2;
    out[i + 3] = s3;
  }
  for (; i < k; ++i) out[i] = Dot(rows + int64_t{i} * n, x, n);
}

// y [n] = Σ_i coef_i rows_i over rows [k, n] (overwritten, never read),
// in one pass over y per four rows. REQUIRES: k >= 1.
DSF_NATIVE_INLINE void CombineRows(const float* rows, const float* coef, int k,
                                   int n, float* y) {
  for (int i = 0; i < k; i += 4) {
    // up to four rows at a time; rows past k read row 0 with weight 0
    const int left = k - i;
    const float* r0 = rows + int64_t{i} * n;
    const float* r1 = left > 1 ? r0 + n : r0;
    const float* r2 = left > 2 ? r0 + 2 * int64_t{n} : r0;
    const float* r3 = left > 3 ? r0 + 3 * int64_t{n} : r0;
    const float c0 = coef[i];
    const float c1 = left > 1 ? coef[i + 1] : 0.0f;
    const float c2 = left > 2 ? coef[i + 2] : 0.0f;
    const float c3 = left > 3 ? coef[i + 3] : 0.0f;
    if (i == 0) {
#pragma omp simd
      for (int j = 0; j < n; ++j) {
        y[j] = c0 * r0[j] + c1 * r1[j] + c2 * r2[j] + c3 * r3[j];
      }
    } else {
#pragma omp simd
      for (int j = 0; j < n; ++j) {
        y[j] += c0 * r0[j] + c1 * r1[j] + c2 * r2[j] + c3 * r3[j];
      }
    }
  }
}

// y += alpha · x.
DSF_NATIVE_INLINE void Axpy(float alpha, const float* x, float* y, int n) {
#pragma omp simd
  for (int i = 0; i < n; ++i) y[i] += alpha * x[i];
}

// z [rows, n] ← ReLU(z + b) with b [n] broadcast over rows.
DSF_NATIVE_INLINE void BiasRelu(const float* b, float* z, int rows, int n) {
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
DSF_NATIVE_INLINE void Bias(const float* b, float* z, int rows, int n) {
  for (int r = 0; r < rows; ++r) Axpy(1.0f, b, z + int64_t{r} * n, n);
}

}  // namespace dsf::native

#endif  // DSF_NN_NATIVE_KERNELS_H_
