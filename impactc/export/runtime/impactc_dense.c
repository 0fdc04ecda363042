/* impactc runtime: small dense linear algebra, column-major (A[i + j * lda]).
 *
 * Part of the impactc runtime, included into one translation unit with the rest of it, so
 * that every function is static and two exported controllers never share a symbol. The
 * matrices are a stage's blocks (a few to a few dozen rows): plain loops, no BLAS. */

#include "impactc_runtime.h"

/* A stage's number of states. Where every stage has the same, the generated solver says so
 * (IC_FIXED_NX, defined before it includes the runtime), and it is a constant: the compiler
 * unrolls the loops over the states and sizes the products of a stage's blocks at compile
 * time (the motor's 2 x 2 blocks spent more on their loops than on their arithmetic). The
 * setup refuses other sizes. */
#ifdef IC_FIXED_NX
#define IC_NX(nx) IC_FIXED_NX
#else
#define IC_NX(nx) (nx)
#endif

/* Where every stage has 8 states or more (the generated solver's IC_FIXED_NX), the products
 * with 8 rows or more take the paths below marked IC_LARGE_BLOCKS. For small stages they stay
 * out: their size test alone made the compiler stop inlining ic_gemm into the motor's recursion
 * (9 % more instructions over its closed loop). */
#if defined(IC_FIXED_NX) && !defined(IC_LARGE_BLOCKS)
#if IC_FIXED_NX >= 8
#define IC_LARGE_BLOCKS
#endif
#endif

#ifdef IC_LARGE_BLOCKS
/* y += A x for 8 rows and more (y already scaled by beta, x by alpha when read): up to four
 * columns at a time where none is skipped, y read and written once for them, each entry's
 * additions in the columns' order (the same sums as column by column) */
IC_STATIC void ic_gemv_n_columns(int m, int n, ic_real alpha, const ic_real* A, int lda,
                                 const ic_real* x, ic_real* y) {
  int i, j = 0;
  while (j < n) {
    const ic_real *a0 = A + j * lda, *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
    ic_real x0 = alpha * x[j], x1 = 0.0, x2 = 0.0, x3 = 0.0;
    int g = 0;  /* how many columns from j on are taken together */
    if (x0 != 0.0) {
      g = 1;
      if (j + 1 < n && (x1 = alpha * x[j + 1]) != 0.0) {
        g = 2;
        if (j + 2 < n && (x2 = alpha * x[j + 2]) != 0.0) {
          g = 3;
          if (j + 3 < n && (x3 = alpha * x[j + 3]) != 0.0) g = 4;
        }
      }
    }
    switch (g) {
      case 4:
        for (i = 0; i < m; ++i) {
          ic_real yi = y[i];
          yi += a0[i] * x0;
          yi += a1[i] * x1;
          yi += a2[i] * x2;
          yi += a3[i] * x3;
          y[i] = yi;
        }
        break;
      case 3:
        for (i = 0; i < m; ++i) {
          ic_real yi = y[i];
          yi += a0[i] * x0;
          yi += a1[i] * x1;
          yi += a2[i] * x2;
          y[i] = yi;
        }
        break;
      case 2:
        for (i = 0; i < m; ++i) {
          ic_real yi = y[i];
          yi += a0[i] * x0;
          yi += a1[i] * x1;
          y[i] = yi;
        }
        break;
      case 1:
        for (i = 0; i < m; ++i) y[i] += a0[i] * x0;
        break;
      default:
        break;
    }
    j += g > 0 ? g : 1;  /* a zero column is skipped */
  }
}
#endif

/* y = alpha * A x + beta * y, A m x n */
IC_STATIC void ic_gemv_n(int m, int n, ic_real alpha, const ic_real* A, int lda, const ic_real* x,
                      ic_real beta, ic_real* y) {
  int i, j;
  for (i = 0; i < m; ++i) y[i] = beta == 0.0 ? 0.0 : beta * y[i];
#ifdef IC_LARGE_BLOCKS
  if (m >= 8) {
    ic_gemv_n_columns(m, n, alpha, A, lda, x, y);
    return;
  }
#endif
  for (j = 0; j < n; ++j) {
    ic_real xj = alpha * x[j];
    const ic_real* a = A + j * lda;
    if (xj == 0.0) continue;
    for (i = 0; i < m; ++i) y[i] += a[i] * xj;
  }
}

/* y = alpha * A' x + beta * y, A m x n (y has n entries), four columns at a time, so that
 * four sums run side by side (one sum alone waits on each addition's latency) */
IC_STATIC void ic_gemv_t_blocked(int m, int n, ic_real alpha, const ic_real* A, int lda,
                                 const ic_real* x, ic_real beta, ic_real* y) {
  int i, j;
  for (j = 0; j + 4 <= n; j += 4) {
    const ic_real *a0 = A + j * lda, *a1 = a0 + lda, *a2 = a1 + lda, *a3 = a2 + lda;
    ic_real s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    for (i = 0; i < m; ++i) {
      ic_real xi = x[i];
      s0 += a0[i] * xi;
      s1 += a1[i] * xi;
      s2 += a2[i] * xi;
      s3 += a3[i] * xi;
    }
    y[j] = (beta == 0.0 ? 0.0 : beta * y[j]) + alpha * s0;
    y[j + 1] = (beta == 0.0 ? 0.0 : beta * y[j + 1]) + alpha * s1;
    y[j + 2] = (beta == 0.0 ? 0.0 : beta * y[j + 2]) + alpha * s2;
    y[j + 3] = (beta == 0.0 ? 0.0 : beta * y[j + 3]) + alpha * s3;
  }
}

/* y = alpha * A' x + beta * y; inline: the few columns of a small stage where it is called,
 * the blocks for eight columns and more, the last ones column by column */
IC_INLINE void ic_gemv_t(int m, int n, ic_real alpha, const ic_real* A, int lda,
                         const ic_real* x, ic_real beta, ic_real* y) {
  int i, j = 0;
  if (n >= 8) {
    j = n - n % 4;
    ic_gemv_t_blocked(m, j, alpha, A, lda, x, beta, y);
  }
  for (; j < n; ++j) {
    const ic_real* a = A + j * lda;
    ic_real s = 0.0;
    for (i = 0; i < m; ++i) s += a[i] * x[i];
    y[j] = (beta == 0.0 ? 0.0 : beta * y[j]) + alpha * s;
  }
}

/* The products below are register-blocked (BLASFEO's idea, in portable C99): C is computed
 * in 4 x 4 blocks, each block's 16 sums in registers while the inner index runs, 8 loads per
 * 16 multiply-adds instead of 2 per one. Every entry of C is one sum over the inner index in
 * its natural order, whatever the blocking (the edges' blocks too): the result is the same
 * for any block an entry falls in, and bit-reproducible at a given optimization level.
 * A's entry (i, l) is A[i * ai + l * al], B's (l, j) is B[l * bl + j * bj]: one kernel for
 * plain and transposed operands. */
typedef struct {
  const ic_real* A;
  int ai, al;
  const ic_real* B;
  int bl, bj;
} ic_operands;

IC_INLINE void ic_store_block(int mi, int nj, const ic_real* c, ic_real alpha, ic_real beta,
                              ic_real* C, int ldc) {
  int i, j;
  if (beta == 0.0 && alpha == 1.0) {  /* the Riccati recursion's usual case */
    for (j = 0; j < nj; ++j)
      for (i = 0; i < mi; ++i) C[i + j * ldc] = c[i + 4 * j];
    return;
  }
  for (j = 0; j < nj; ++j) {
    for (i = 0; i < mi; ++i) {
      ic_real* cij = C + i + j * ldc;
      *cij = (beta == 0.0 ? 0.0 : beta * *cij) + alpha * c[i + 4 * j];
    }
  }
}

/* a full 4 x 4 block: the sums of C(i0.., j0..), A's entries at strides ai (rows) and al
 * (the inner index); instantiated for A plain (ai = 1: its four rows side by side in memory,
 * which compilers load as vectors) and for any strides */
#define IC_BLOCK_4X4(ai, al, bl, bj)                                                          \
  {                                                                                          \
    const ic_real* A = o->A + i0 * (ai);                                                     \
    const ic_real* B = o->B + j0 * (bj);                                                     \
    ic_real c00 = 0.0, c10 = 0.0, c20 = 0.0, c30 = 0.0, c01 = 0.0, c11 = 0.0, c21 = 0.0;     \
    ic_real c31 = 0.0, c02 = 0.0, c12 = 0.0, c22 = 0.0, c32 = 0.0, c03 = 0.0, c13 = 0.0;     \
    ic_real c23 = 0.0, c33 = 0.0;                                                            \
    int l;                                                                                   \
    for (l = 0; l < k; ++l) {                                                                \
      const ic_real *a = A + l * (al), *b = B + l * (bl);                                    \
      const ic_real a0 = a[0], a1 = a[ai], a2 = a[2 * (ai)], a3 = a[3 * (ai)];               \
      const ic_real b0 = b[0], b1 = b[bj], b2 = b[2 * (bj)], b3 = b[3 * (bj)];               \
      c00 += a0 * b0; c10 += a1 * b0; c20 += a2 * b0; c30 += a3 * b0;                        \
      c01 += a0 * b1; c11 += a1 * b1; c21 += a2 * b1; c31 += a3 * b1;                        \
      c02 += a0 * b2; c12 += a1 * b2; c22 += a2 * b2; c32 += a3 * b2;                        \
      c03 += a0 * b3; c13 += a1 * b3; c23 += a2 * b3; c33 += a3 * b3;                        \
    }                                                                                        \
    c[0] = c00; c[1] = c10; c[2] = c20; c[3] = c30;                                          \
    c[ldc] = c01; c[ldc + 1] = c11; c[ldc + 2] = c21; c[ldc + 3] = c31;                      \
    c[2 * ldc] = c02; c[2 * ldc + 1] = c12; c[2 * ldc + 2] = c22; c[2 * ldc + 3] = c32;      \
    c[3 * ldc] = c03; c[3 * ldc + 1] = c13; c[3 * ldc + 2] = c23; c[3 * ldc + 3] = c33;      \
  }

/* the block's sums into c, its columns ldc apart (C itself where alpha is 1 and beta 0) */
IC_INLINE void ic_block_4x4(int k, const ic_operands* o, int i0, int j0, ic_real* c,
                            int ldc) {
  if (o->ai == 1) {
    IC_BLOCK_4X4(1, o->al, o->bl, o->bj)
  } else {
    IC_BLOCK_4X4(o->ai, o->al, o->bl, o->bj)
  }
}
#undef IC_BLOCK_4X4

/* an edge block, mi x nj (each at most 4, not both 4): a row of four sums at a time where
 * the block is four wide, a column of four where it is four high, else one by one */
IC_STATIC void ic_block_edge(int k, const ic_operands* o, int i0, int j0, int mi, int nj,
                             ic_real* c) {
  const int ai = o->ai, al = o->al, bl = o->bl, bj = o->bj;
  int i, j, l;
  if (nj == 4) {
    for (i = 0; i < mi; ++i) {
      const ic_real* a = o->A + (i0 + i) * ai;
      const ic_real* b = o->B + j0 * bj;
      ic_real s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
      for (l = 0; l < k; ++l) {
        const ic_real al_ = a[l * al], *bb = b + l * bl;
        s0 += al_ * bb[0];
        s1 += al_ * bb[bj];
        s2 += al_ * bb[2 * bj];
        s3 += al_ * bb[3 * bj];
      }
      c[i] = s0, c[i + 4] = s1, c[i + 8] = s2, c[i + 12] = s3;
    }
  } else if (mi == 4) {
    for (j = 0; j < nj; ++j) {
      const ic_real* a = o->A + i0 * ai;
      const ic_real* b = o->B + (j0 + j) * bj;
      ic_real s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
      for (l = 0; l < k; ++l) {
        const ic_real bl_ = b[l * bl], *aa = a + l * al;
        s0 += aa[0] * bl_;
        s1 += aa[ai] * bl_;
        s2 += aa[2 * ai] * bl_;
        s3 += aa[3 * ai] * bl_;
      }
      c[4 * j] = s0, c[4 * j + 1] = s1, c[4 * j + 2] = s2, c[4 * j + 3] = s3;
    }
  } else {
    for (j = 0; j < nj; ++j) {
      const ic_real* b = o->B + (j0 + j) * bj;
      for (i = 0; i < mi; ++i) {
        const ic_real* a = o->A + (i0 + i) * ai;
        ic_real s = 0.0;
        for (l = 0; l < k; ++l) s += a[l * al] * b[l * bl];
        c[i + 4 * j] = s;
      }
    }
  }
}

/* C = alpha * op(A) op(B) + beta * C over C's blocks; lower: only the blocks that touch C's
 * lower triangle (i >= j), for a symmetric C whose upper triangle is not read. Where C has
 * 4 rows and 4 columns or more, an edge block of 2 or 3 rows and columns is a full block
 * moved back over entries already done, of which only the new ones are stored: the full
 * kernel's sums are the edge's (each entry one sum in its inner index's order), in fewer
 * instructions than the edge's own loops (the chain's 15 x 18 and 18 x 18 products: its loop
 * 1.0 % fewer); an edge of one row or column keeps them (the full block would do four times
 * its work: the cart pendulum's 5 x 5, 2 % more). */
IC_STATIC void ic_gemm_blocks(int m, int n, int k, const ic_operands* o, ic_real alpha,
                              ic_real beta, ic_real* C, int ldc, int lower) {
  int i0, j0;
  const int full = m >= 4 && n >= 4;
  ic_real c[16];
  for (j0 = 0; j0 < n; j0 += 4) {
    int nj = n - j0 < 4 ? n - j0 : 4;
    for (i0 = lower ? j0 : 0; i0 < m; i0 += 4) {
      int mi = m - i0 < 4 ? m - i0 : 4;
      int shift = full && mi > 1 && nj > 1, ib, jb;  /* an edge of one: its own loops */
      if (mi == 4 && nj == 4 && alpha == 1.0 && beta == 0.0) {
        ic_block_4x4(k, o, i0, j0, C + i0 + j0 * ldc, ldc);  /* straight into C */
        continue;
      }
      ib = shift && mi < 4 ? m - 4 : i0;  /* the block's first row and column */
      jb = shift && nj < 4 ? n - 4 : j0;
      if (shift) {
        ic_block_4x4(k, o, ib, jb, c, 4);
      } else {
        ic_block_edge(k, o, i0, j0, mi, nj, c);
      }
      ic_store_block(mi, nj, c + (i0 - ib) + 4 * (j0 - jb), alpha, beta, C + i0 + j0 * ldc,
                     ldc);
    }
  }
}

#ifdef IC_LARGE_BLOCKS
/* C = A' op(B) + beta * C with a short inner index k and 8 rows or more (the Riccati
 * recursion's rank-nu updates): each sum in a register, A's column contiguous, the inner
 * index unrolled for k up to 3, in the same order as ic_gemm's plain loops (C's entry first,
 * then the inner index) */
IC_STATIC void ic_gemm_tn_short(int tb, int m, int n, int k, const ic_real* A, int lda,
                                const ic_real* B, int ldb, ic_real beta, ic_real* C, int ldc) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    ic_real* c = C + j * ldc;
    const ic_real b0 = k > 0 ? (tb ? B[j] : B[j * ldb]) : 0.0;
    const ic_real b1 = k > 1 ? (tb ? B[j + ldb] : B[1 + j * ldb]) : 0.0;
    const ic_real b2 = k > 2 ? (tb ? B[j + 2 * ldb] : B[2 + j * ldb]) : 0.0;
    for (i = 0; i < m; ++i) c[i] = beta == 0.0 ? 0.0 : beta * c[i];
    if (k == 1) {
      for (i = 0; i < m; ++i) c[i] += A[i * lda] * b0;
    } else if (k == 2) {
      for (i = 0; i < m; ++i) {
        const ic_real* a = A + i * lda;
        ic_real s = c[i];
        s += a[0] * b0;
        s += a[1] * b1;
        c[i] = s;
      }
    } else if (k == 3) {
      for (i = 0; i < m; ++i) {
        const ic_real* a = A + i * lda;
        ic_real s = c[i];
        s += a[0] * b0;
        s += a[1] * b1;
        s += a[2] * b2;
        c[i] = s;
      }
    } else {
      for (i = 0; i < m; ++i) {
        const ic_real* a = A + i * lda;
        ic_real s = c[i];
        for (l = 0; l < k; ++l) s += a[l] * (tb ? B[j + l * ldb] : B[l + j * ldb]);
        c[i] = s;
      }
    }
  }
}
#endif

/* C = alpha * op(A) op(B) + beta * C, C m x n; ta, tb: 0 plain, 1 transposed; k inner.
 * Inline, so that a small product (the motor's 2 x 3) or one with a short inner index runs
 * its plain loops where it is called, with ta and tb known; a larger one goes to the blocks. */
IC_INLINE void ic_gemm(int ta, int tb, int m, int n, int k, ic_real alpha, const ic_real* A,
                       int lda, const ic_real* B, int ldb, ic_real beta, ic_real* C, int ldc) {
  ic_operands o;
  if ((m < 4 && n < 4) || k < 4) {  /* a small block, or a short inner index (a rank-nu
                                      * update): a block's 16 loads and stores cost more */
    int i, j, l;
#ifdef IC_LARGE_BLOCKS
    if (ta && alpha == 1.0 && m >= 8) {
      ic_gemm_tn_short(tb, m, n, k, A, lda, B, ldb, beta, C, ldc);
      return;
    }
#endif
    for (j = 0; j < n; ++j) {
      ic_real* c = C + j * ldc;
      for (i = 0; i < m; ++i) c[i] = beta == 0.0 ? 0.0 : beta * c[i];
      for (l = 0; l < k; ++l) {
        ic_real b = alpha * (tb ? B[j + l * ldb] : B[l + j * ldb]);
        for (i = 0; i < m; ++i) c[i] += (ta ? A[l + i * lda] : A[i + l * lda]) * b;
      }
    }
    return;
  }
  o.A = A;
  o.ai = ta ? lda : 1;
  o.al = ta ? 1 : lda;
  o.B = B;
  o.bl = tb ? ldb : 1;
  o.bj = tb ? 1 : ldb;
  ic_gemm_blocks(m, n, k, &o, alpha, beta, C, ldc, 0);
}

/* C = alpha * A'B + beta * C, A k x m, B k x n, C m x n */
IC_INLINE void ic_gemm_tn(int m, int n, int k, ic_real alpha, const ic_real* A, int lda,
                          const ic_real* B, int ldb, ic_real beta, ic_real* C, int ldc) {
  ic_gemm(1, 0, m, n, k, alpha, A, lda, B, ldb, beta, C, ldc);
}

#ifdef IC_LARGE_BLOCKS
/* C += A'B where A'B is symmetric and C too (the Riccati recursion's P += Qux'K, with
 * K = -Quu^-1 Qux), A and B k x n: the lower triangle summed, each entry in the order of
 * ic_gemm's (C's entry first, then the inner index; unrolled for k up to 3), the upper
 * copied from it: half the multiply-adds of the whole product (the chain's rank-3 updates
 * took 5 % of its loop's instructions) */
IC_STATIC void ic_gemm_tn_symmetric_add(int n, int k, const ic_real* A, int lda,
                                        const ic_real* B, int ldb, ic_real* C, int ldc) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    const ic_real* b = B + j * ldb;
    const ic_real b0 = k > 0 ? b[0] : 0.0, b1 = k > 1 ? b[1] : 0.0, b2 = k > 2 ? b[2] : 0.0;
    for (i = j; i < n; ++i) {
      const ic_real* a = A + i * lda;
      ic_real s = C[i + j * ldc];
      if (k == 3) {
        s += a[0] * b0;
        s += a[1] * b1;
        s += a[2] * b2;
      } else if (k == 2) {
        s += a[0] * b0;
        s += a[1] * b1;
      } else if (k == 1) {
        s += a[0] * b0;
      } else {
        for (l = 0; l < k; ++l) s += a[l] * b[l];
      }
      C[i + j * ldc] = s;
      C[j + i * ldc] = s;
    }
  }
}
#endif

/* C = A'B for a symmetric result (B = P A with P symmetric), A k x n: the lower triangle
 * computed, the upper copied from it */
IC_STATIC void ic_gemm_tn_symmetric(int n, int k, const ic_real* A, int lda, const ic_real* B,
                                    int ldb, ic_real* C, int ldc) {
  int i, j;
  ic_operands o;
  o.A = A;
  o.ai = lda;
  o.al = 1;
  o.B = B;
  o.bl = 1;
  o.bj = ldb;
  /* below 8, a block or two: the whole product costs less than skipping the upper blocks */
  if (n < 4)
    ic_gemm(1, 0, n, n, k, 1.0, A, lda, B, ldb, 0.0, C, ldc);
  else
    ic_gemm_blocks(n, n, k, &o, 1.0, 0.0, C, ldc, n >= 8);
  for (j = 0; j < n; ++j)
    for (i = j + 1; i < n; ++i) C[j + i * ldc] = C[i + j * ldc];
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
 * caught by the QP's check of its solution instead, which runs where a pivot kept less than
 * IC_WELL_CONDITIONED of its diagonal.) *smallest: the least such fraction so far. */
IC_STATIC int ic_potrf(int n, ic_real* A, int lda, ic_real* smallest) {
  int i, j, l;
  for (j = 0; j < n; ++j) {
    ic_real d = A[j + j * lda], own = fabs(d);
    for (l = 0; l < j; ++l) d -= A[j + l * lda] * A[j + l * lda];
    if (!(d > IC_PIVOT_TOL * own) || !(d > 0.0)) return j + 1;
    if (d < *smallest * own) *smallest = d / own;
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

/* B = (L L')^-1 B, B n x m: each column as ic_potrs solves it, operation for operation,
 * the columns side by side within each step (the Riccati recursion's K, a column per state:
 * a call per column cost the chain's warm loop 0.5 % more, the motor's and the cart
 * pendulum's 1 %, callgrind) */
IC_STATIC void ic_potrs_mat(int n, int m, const ic_real* L, int ldl, ic_real* B, int ldb) {
  int i, j, l;
  if (n == 1) {  /* one control: its two divisions, with no loop around them */
    for (j = 0; j < m; ++j) B[j * ldb] = B[j * ldb] / L[0] / L[0];
    return;
  }
  for (l = 0; l < n; ++l) {
    const ic_real* col = L + l * ldl;
    for (j = 0; j < m; ++j) {
      ic_real* b = B + j * ldb;
      b[l] /= col[l];
      for (i = l + 1; i < n; ++i) b[i] -= col[i] * b[l];
    }
  }
  for (l = n - 1; l >= 0; --l) {
    const ic_real* col = L + l * ldl;
    for (j = 0; j < m; ++j) {
      ic_real* b = B + j * ldb;
      ic_real v = b[l];
      for (i = l + 1; i < n; ++i) v -= col[i] * b[i];
      b[l] = v / col[l];
    }
  }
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

/* c = (I - tau v v') c for v = [1; a[l+1:m]] from row l (reflector l of ic_geqp3, its column
 * a) */
IC_STATIC void ic_reflect(int m, int l, const ic_real* a, ic_real tau, ic_real* c) {
  int i;
  ic_real s = c[l], s1 = 0.0, s2 = 0.0, s3 = 0.0;
  /* four sums side by side: the products' additions are not one chain of latencies */
  for (i = l + 1; i + 3 < m; i += 4) {
    s += a[i] * c[i];
    s1 += a[i + 1] * c[i + 1];
    s2 += a[i + 2] * c[i + 2];
    s3 += a[i + 3] * c[i + 3];
  }
  for (; i < m; ++i) s += a[i] * c[i];
  s = (s + s2) + (s1 + s3);
  s *= tau;
  c[l] -= s;
  for (i = l + 1; i < m; ++i) c[i] -= s * a[i];
}

/* Householder QR with column pivoting of A (m x n): A P = Q R. On return A holds R in its
 * upper triangle and the reflectors below, tau the reflector factors, perm the column order
 * (perm[j] = the original column at position j). The rank is the number of leading diagonal
 * entries of R above rtol * |R_00|. work: 2 n doubles.
 *
 * The columns' norms below the current row are downdated after each reflection, as LAPACK's
 * xLAQP2 does (each reflection keeps a column's norm: its entry in the pivot row leaves the
 * rest), and computed again where the downdate has cancelled most of the digits: a third of
 * the work of recomputing them all, which a stage of many rows (collocation's) spends most of
 * its factorization in. */
IC_STATIC int ic_geqp3(int m, int n, ic_real* A, int lda, int* perm, ic_real* tau, ic_real* work,
                    ic_real rtol) {
  int i, j, l, k = m < n ? m : n, rank = 0;
  ic_real first = 0.0;
  ic_real* known = work + n;  /* each column's norm when it was last computed */
  for (j = 0; j < n; ++j) {
    perm[j] = j;
    work[j] = known[j] = sqrt(ic_dot(m, A + j * lda, A + j * lda));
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
      t = known[l];
      known[l] = known[best];
      known[best] = t;
      perm[l] = perm[best];
      perm[best] = p;
      for (i = 0; i < m; ++i) {
        t = A[i + l * lda];
        A[i + l * lda] = A[i + best * lda];
        A[i + best * lda] = t;
      }
    }
    norm = sqrt(ic_dot(m - l, A + l + l * lda, A + l + l * lda));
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
      ic_reflect(m, l, A + l * lda, tau[l], A + j * lda);
      if (work[j] != 0.0) {
        ic_real left = fabs(A[l + j * lda]) / work[j], ratio = work[j] / known[j];
        left = 1.0 - left * left;
        if (left < 0.0) left = 0.0;
        if (left * ratio * ratio <= IC_SQRT_EPS) {
          const ic_real* below = A + l + 1 + j * lda;
          work[j] = known[j] = sqrt(ic_dot(m - l - 1, below, below));
        } else {
          work[j] *= sqrt(left);
        }
      }
    }
  }
  return rank;
}

/* ic_geqp3's kept pivots: *smallest gets the last one's |r_kk| / |r_11| where that is
 * smaller (the pivoting orders them by size) */
IC_STATIC void ic_kept_pivots(const ic_real* R, int ldr, int rank, ic_real* smallest) {
  ic_real ratio;
  if (rank < 2) return;
  ratio = fabs(R[(rank - 1) * (ldr + 1)]) / fabs(R[0]);
  if (ratio < *smallest) *smallest = ratio;
}

/* Q (m x m) from the first `count` reflectors of ic_geqp3. Each column is Q e_j as
 * ic_apply_q computes it; the columns left of reflector l are e_j still, which it leaves. */
IC_STATIC void ic_orgqr(int m, int count, const ic_real* A, int lda, const ic_real* tau, ic_real* Q,
                     int ldq) {
  int i, j, l;
  for (j = 0; j < m; ++j) for (i = 0; i < m; ++i) Q[i + j * ldq] = i == j ? 1.0 : 0.0;
  for (l = count - 1; l >= 0; --l) {
    if (tau[l] == 0.0) continue;
    for (j = l; j < m; ++j) ic_reflect(m, l, A + l * lda, tau[l], Q + j * ldq);
  }
}

/* C (m x n) = Q C (trans 0) or Q' C (trans 1), Q = H_0 H_1 ... H_{count-1} the first `count`
 * reflectors of ic_geqp3, without forming Q: where the rows fix most of the controls (a
 * collocation stage's), Q's columns are most of a factorization's work and one needs Q2's
 * few and Q1's products alone. */
IC_STATIC void ic_apply_q(int trans, int m, int n, int count, const ic_real* A, int lda,
                       const ic_real* tau, ic_real* C, int ldc) {
  int j, l;
  for (j = 0; j < n; ++j) {
    for (l = 0; l < count; ++l) {
      int h = trans ? l : count - 1 - l;
      if (tau[h] != 0.0) ic_reflect(m, h, A + h * lda, tau[h], C + j * ldc);
    }
  }
}
