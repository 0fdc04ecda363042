/* impactc runtime: small dense linear algebra, column-major (A[i + j * lda]).
 *
 * Part of the impactc runtime, included into one translation unit with the rest of it, so
 * that every function is static and two exported controllers never share a symbol. The
 * matrices are a stage's blocks (a few to a few dozen rows): plain loops, no BLAS. */

#include "impactc_runtime.h"

/* y = alpha * A x + beta * y, A m x n */
IC_STATIC void ic_gemv_n(int m, int n, ic_real alpha, const ic_real* A, int lda, const ic_real* x,
                      ic_real beta, ic_real* y) {
  int i, j;
  for (i = 0; i < m; ++i) y[i] = beta == 0.0 ? 0.0 : beta * y[i];
  for (j = 0; j < n; ++j) {
    ic_real xj = alpha * x[j];
    const ic_real* a = A + j * lda;
    if (xj == 0.0) continue;
    for (i = 0; i < m; ++i) y[i] += a[i] * xj;
  }
}

/* y = alpha * A' x + beta * y, A m x n (y has n entries) */
IC_STATIC void ic_gemv_t(int m, int n, ic_real alpha, const ic_real* A, int lda, const ic_real* x,
                      ic_real beta, ic_real* y) {
  int i, j;
  for (j = 0; j < n; ++j) {
    const ic_real* a = A + j * lda;
    ic_real s = 0.0;
    for (i = 0; i < m; ++i) s += a[i] * x[i];
    y[j] = (beta == 0.0 ? 0.0 : beta * y[j]) + alpha * s;
  }
}

/* C = alpha * op(A) op(B) + beta * C, C m x n; ta, tb: 0 plain, 1 transposed; k inner */
IC_STATIC void ic_gemm(int ta, int tb, int m, int n, int k, ic_real alpha, const ic_real* A, int lda,
                    const ic_real* B, int ldb, ic_real beta, ic_real* C, int ldc) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    ic_real* c = C + j * ldc;
    for (i = 0; i < m; ++i) c[i] = beta == 0.0 ? 0.0 : beta * c[i];
    for (l = 0; l < k; ++l) {
      ic_real b = alpha * (tb ? B[j + l * ldb] : B[l + j * ldb]);
      if (b == 0.0) continue;
      if (!ta) {
        const ic_real* a = A + l * lda;
        for (i = 0; i < m; ++i) c[i] += a[i] * b;
      } else {
        for (i = 0; i < m; ++i) c[i] += A[l + i * lda] * b;
      }
    }
  }
}

/* C = alpha * A'B + beta * C, A k x m, B k x n, C m x n: dot products of contiguous columns */
IC_STATIC void ic_gemm_tn(int m, int n, int k, ic_real alpha, const ic_real* A, int lda,
                          const ic_real* B, int ldb, ic_real beta, ic_real* C, int ldc) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    const ic_real* b = B + j * ldb;
    for (i = 0; i < m; ++i) {
      const ic_real* a = A + i * lda;
      ic_real s = 0.0;
      for (l = 0; l < k; ++l) s += a[l] * b[l];
      C[i + j * ldc] = (beta == 0.0 ? 0.0 : beta * C[i + j * ldc]) + alpha * s;
    }
  }
}

IC_INLINE void ic_copy(int n, const ic_real* x, ic_real* y) {
  int i;
  for (i = 0; i < n; ++i) y[i] = x[i];
}

IC_INLINE void ic_scale(int n, ic_real factor, ic_real* y) {
  int i;
  for (i = 0; i < n; ++i) y[i] *= factor;
}

IC_INLINE void ic_fill(int n, ic_real value, ic_real* y) {
  int i;
  for (i = 0; i < n; ++i) y[i] = value;
}

/* B (m x n, ldb) = A (m x n, lda) */

IC_INLINE ic_real ic_norm_inf(int n, const ic_real* x) {
  int i;
  ic_real s = 0.0;
  for (i = 0; i < n; ++i) {
    ic_real a = fabs(x[i]);
    if (a > s || a != a) s = a;  /* a NaN wins, so that it is seen */
  }
  return s;
}

IC_INLINE ic_real ic_dot(int n, const ic_real* x, const ic_real* y) {
  int i;
  ic_real s = 0.0;
  for (i = 0; i < n; ++i) s += x[i] * y[i];
  return s;
}

/* Make a square matrix symmetric from its lower triangle. */
IC_STATIC void ic_symmetrize(int n, ic_real* A, int lda) {
  int i, j;
  for (j = 0; j < n; ++j) {
    for (i = j + 1; i < n; ++i) {
      ic_real v = 0.5 * (A[i + j * lda] + A[j + i * lda]);
      A[i + j * lda] = v;
      A[j + i * lda] = v;
    }
  }
}

/* Cholesky A = L L' in place (lower triangle); 0 on success, else the failing column + 1.
 * A pivot that lost all but tiny of its column's own diagonal counts as a failure: not
 * positive definite. (Relative to its own column, so that a variable of any scale has its
 * curvature, and an interior point's late matrices, whose barrier terms span many orders of
 * magnitude, are not refused for one large entry elsewhere; a nearly singular active set is
 * caught by the QP's check of its solution instead.) */
IC_STATIC int ic_potrf(int n, ic_real* A, int lda) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    ic_real d = A[j + j * lda], own = fabs(d);
    for (l = 0; l < j; ++l) d -= A[j + l * lda] * A[j + l * lda];
    if (!(d > IC_PIVOT_TOL * own) || !(d > 0.0)) return j + 1;
    d = sqrt(d);
    A[j + j * lda] = d;
    for (i = j + 1; i < n; ++i) {
      ic_real s = A[i + j * lda];
      for (l = 0; l < j; ++l) s -= A[i + l * lda] * A[j + l * lda];
      A[i + j * lda] = s / d;
    }
  }
  return 0;
}

/* x = L^-1 x (lower, unit = 0) */
IC_STATIC void ic_trsv_ln(int n, const ic_real* L, int ldl, ic_real* x) {
  int i, j;
  for (j = 0; j < n; ++j) {
    x[j] /= L[j + j * ldl];
    for (i = j + 1; i < n; ++i) x[i] -= L[i + j * ldl] * x[j];
  }
}

/* x = L'^-1 x */
IC_STATIC void ic_trsv_lt(int n, const ic_real* L, int ldl, ic_real* x) {
  int i, j;
  for (j = n - 1; j >= 0; --j) {
    ic_real s = x[j];
    for (i = j + 1; i < n; ++i) s -= L[i + j * ldl] * x[i];
    x[j] = s / L[j + j * ldl];
  }
}

/* x = (L L')^-1 x */
IC_STATIC void ic_potrs(int n, const ic_real* L, int ldl, ic_real* x) {
  ic_trsv_ln(n, L, ldl, x);
  ic_trsv_lt(n, L, ldl, x);
}

/* B = (L L')^-1 B, B n x m */
IC_STATIC void ic_potrs_mat(int n, int m, const ic_real* L, int ldl, ic_real* B, int ldb) {
  int j;
  for (j = 0; j < m; ++j) ic_potrs(n, L, ldl, B + j * ldb);
}

/* x = R^-1 x, R upper triangular n x n */
IC_STATIC void ic_trsv_un(int n, const ic_real* R, int ldr, ic_real* x) {
  int i, j;
  for (j = n - 1; j >= 0; --j) {
    x[j] /= R[j + j * ldr];
    for (i = 0; i < j; ++i) x[i] -= R[i + j * ldr] * x[j];
  }
}

/* x = R'^-1 x, R upper triangular n x n */
IC_STATIC void ic_trsv_ut(int n, const ic_real* R, int ldr, ic_real* x) {
  int i, j;
  for (j = 0; j < n; ++j) {
    ic_real s = x[j];
    for (i = 0; i < j; ++i) s -= R[i + j * ldr] * x[i];
    x[j] = s / R[j + j * ldr];
  }
}

/* Householder QR with column pivoting of A (m x n): A P = Q R. On return A holds R in its
 * upper triangle and the reflectors below, tau the reflector factors, perm the column order
 * (perm[j] = the original column at position j). The rank is the number of leading diagonal
 * entries of R above rtol * |R_00|. work: n doubles. */
IC_STATIC int ic_geqp3(int m, int n, ic_real* A, int lda, int* perm, ic_real* tau, ic_real* work,
                    ic_real rtol) {
  int i, j, l, k = m < n ? m : n, rank = 0;
  ic_real first = 0.0;
  for (j = 0; j < n; ++j) {
    perm[j] = j;
    work[j] = 0.0;
    for (i = 0; i < m; ++i) work[j] += A[i + j * lda] * A[i + j * lda];
  }
  for (l = 0; l < k; ++l) {
    int best = l;
    ic_real norm, alpha, beta, v0;
    for (j = l + 1; j < n; ++j) if (work[j] > work[best]) best = j;
    if (best != l) {
      ic_real t = work[l];
      int p = perm[l];
      work[l] = work[best];
      work[best] = t;
      perm[l] = perm[best];
      perm[best] = p;
      for (i = 0; i < m; ++i) {
        t = A[i + l * lda];
        A[i + l * lda] = A[i + best * lda];
        A[i + best * lda] = t;
      }
    }
    norm = 0.0;
    for (i = l; i < m; ++i) norm += A[i + l * lda] * A[i + l * lda];
    norm = sqrt(norm);
    if (l == 0) first = norm;
    if (norm <= rtol * first || norm == 0.0) {
      tau[l] = 0.0;
      for (j = l; j < k; ++j) tau[j] = 0.0;
      break;
    }
    ++rank;
    alpha = A[l + l * lda];
    beta = alpha >= 0 ? -norm : norm;
    v0 = alpha - beta;
    tau[l] = (beta - alpha) / beta;
    for (i = l + 1; i < m; ++i) A[i + l * lda] /= v0;
    A[l + l * lda] = beta;
    /* apply H = I - tau v v' (v = [1; A[l+1:, l]]) to the columns to the right */
    for (j = l + 1; j < n; ++j) {
      ic_real s = A[l + j * lda];
      for (i = l + 1; i < m; ++i) s += A[i + l * lda] * A[i + j * lda];
      s *= tau[l];
      A[l + j * lda] -= s;
      for (i = l + 1; i < m; ++i) A[i + j * lda] -= s * A[i + l * lda];
      work[j] = 0.0;
      for (i = l + 1; i < m; ++i) work[j] += A[i + j * lda] * A[i + j * lda];
    }
  }
  return rank;
}

/* Q (m x m) from the first `count` reflectors of ic_geqp3 */
IC_STATIC void ic_orgqr(int m, int count, const ic_real* A, int lda, const ic_real* tau, ic_real* Q,
                     int ldq) {
  int i, j, l;
  for (j = 0; j < m; ++j) for (i = 0; i < m; ++i) Q[i + j * ldq] = i == j ? 1.0 : 0.0;
  for (l = count - 1; l >= 0; --l) {
    if (tau[l] == 0.0) continue;
    for (j = 0; j < m; ++j) {
      ic_real s = Q[l + j * ldq];
      for (i = l + 1; i < m; ++i) s += A[i + l * lda] * Q[i + j * ldq];
      s *= tau[l];
      Q[l + j * ldq] -= s;
      for (i = l + 1; i < m; ++i) Q[i + j * ldq] -= s * A[i + l * lda];
    }
  }
}
