/* Drives the runtime's dense kernels on operands read from stdin and prints their results,
 * for tests/test_dense_kernels.py to compare with numpy.
 *
 * Input: a sequence of operations, each a word and its numbers:
 *   gemm ta tb m n k alpha beta, then A, B, C    C = alpha op(A) op(B) + beta C
 *   symmetric n k, then A (k x n), B (k x n)     C = A'B, its lower triangle mirrored
 *   symmetric_add n k, then A, B (k x n), C      C += A'B (A'B and C symmetric), where
 *                                               the runtime has large blocks
 *   gemv_t m n alpha beta, then A (m x n), x, y  y = alpha A'x + beta y
 *   gemv_n m n alpha beta, then A (m x n), x, y  y = alpha A x + beta y
 * every matrix column-major with a leading dimension one more than its rows (so that a
 * kernel that ignores it fails). Output: each result's entries on a line. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* inline: the kernels this test does not call raise no unused-function warning */
#define IC_STATIC static inline
#include "impactc_dense.c"

#define MAX 4096

#include "check_input.h"

static int read_int(void) { return (int)read_number(); }

/* rows x cols into a matrix with leading dimension rows + 1 (the padding NaN: never read) */
static void read_matrix(double* M, int rows, int cols) {
  int i, j;
  for (j = 0; j < cols; ++j) {
    for (i = 0; i < rows; ++i) M[i + j * (rows + 1)] = read_number();
    M[rows + j * (rows + 1)] = 0.0 / 0.0;
  }
}

static void print_matrix(const double* M, int rows, int cols) {
  int i, j;
  for (j = 0; j < cols; ++j)
    for (i = 0; i < rows; ++i) printf("%.17g ", M[i + j * (rows + 1)]);
  printf("\n");
}

static double A[MAX], B[MAX], C[MAX], x[MAX], y[MAX];

int main(void) {
  char word[16];
  while (scanf("%15s", word) == 1) {
    if (strcmp(word, "gemm") == 0) {
      int ta = read_int(), tb = read_int(), m = read_int(), n = read_int(), k = read_int();
      double alpha = read_number(), beta = read_number();
      int ar = ta ? k : m, ac = ta ? m : k, br = tb ? n : k, bc = tb ? k : n;
      read_matrix(A, ar, ac);
      read_matrix(B, br, bc);
      read_matrix(C, m, n);
      ic_gemm(ta, tb, m, n, k, alpha, A, ar + 1, B, br + 1, beta, C, m + 1);
      print_matrix(C, m, n);
    } else if (strcmp(word, "symmetric") == 0) {
      int n = read_int(), k = read_int();
      read_matrix(A, k, n);
      read_matrix(B, k, n);
      ic_gemm_tn_symmetric(n, k, A, k + 1, B, k + 1, C, n + 1);
      print_matrix(C, n, n);
    } else if (strcmp(word, "symmetric_add") == 0) {
      int n = read_int(), k = read_int();
      read_matrix(A, k, n);
      read_matrix(B, k, n);
      read_matrix(C, n, n);
#ifdef IC_LARGE_BLOCKS
      ic_gemm_tn_symmetric_add(n, k, A, k + 1, B, k + 1, C, n + 1);
#else
      ic_gemm_tn(n, n, k, 1.0, A, k + 1, B, k + 1, 1.0, C, n + 1);
#endif
      print_matrix(C, n, n);
    } else if (strcmp(word, "gemv_t") == 0 || strcmp(word, "gemv_n") == 0) {
      int m = read_int(), n = read_int(), i, transposed = word[5] == 't';
      int n_in = transposed ? m : n, n_out = transposed ? n : m;
      double alpha = read_number(), beta = read_number();
      read_matrix(A, m, n);
      for (i = 0; i < n_in; ++i) x[i] = read_number();
      for (i = 0; i < n_out; ++i) y[i] = read_number();
      if (transposed) ic_gemv_t(m, n, alpha, A, m + 1, x, beta, y);
      else ic_gemv_n(m, n, alpha, A, m + 1, x, beta, y);
      for (i = 0; i < n_out; ++i) printf("%.17g ", y[i]);
      printf("\n");
    } else {
      fprintf(stderr, "unknown operation %s\n", word);
      return 2;
    }
  }
  return 0;
}
