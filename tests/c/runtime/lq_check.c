/* Drives the runtime's generalized Riccati recursion on a problem read from stdin and prints
 * its solution, for tests/test_runtime.py to compare with a dense KKT solve.
 *
 * Input: N ne_max, then nx[0..N], nu[0..N], ne[0..N]; then for k = 0..N: R S Q r q
 * (column-major), for k < N: A B b, then the ne rows, each as Eu Ex e (nu + nx + 1 numbers).
 * Output: "status S", then per stage lines "u ...", "x ...", "lam ...", "mu ...". */
#include <stdio.h>
#include <stdlib.h>

#include "impactc_dense.c"
#include "impactc_riccati.c"

#include "check_input.h"

static void print_vector(const char* label, const double* x, int n) {
  int i;
  printf("%s", label);
  for (i = 0; i < n; ++i) printf(" %.17g", x[i]);
  printf("\n");
}

int main(void) {
  int N = (int)read_number(), ne_max = (int)read_number(), k, i, j, status;
  int* nx = (int*)calloc((size_t)N + 1, sizeof(int));
  int* nu = (int*)calloc((size_t)N + 1, sizeof(int));
  int* ne = (int*)calloc((size_t)N + 1, sizeof(int));
  ic_lq lq;
  ic_lq_stage* stages = (ic_lq_stage*)calloc((size_t)N + 1, sizeof(ic_lq_stage));
  ic_arena arena;
  arena.capd = 8000000;
  arena.capi = 400000;
  arena.d = (double*)calloc((size_t)arena.capd, sizeof(double));
  arena.i = (int*)calloc((size_t)arena.capi, sizeof(int));
  arena.nd = arena.ni = arena.failed = 0;
  for (k = 0; k <= N; ++k) nx[k] = (int)read_number();
  for (k = 0; k <= N; ++k) nu[k] = (int)read_number();
  for (k = 0; k <= N; ++k) ne[k] = (int)read_number();
  status = ic_lq_setup(&lq, N, nx, nu, ne_max, stages, &arena);
  if (status != 0) printf("status setup\n");
  for (k = 0; k <= N && status == 0; ++k) {
    ic_lq_stage* s = &stages[k];
    read_into(s->R, s->nu * s->nu);
    read_into(s->S, s->nu * s->nx);
    read_into(s->Q, s->nx * s->nx);
    read_into(s->r, s->nu);
    read_into(s->q, s->nx);
    if (k < N) {
      read_into(s->A, s->nxn * s->nx);
      read_into(s->B, s->nxn * s->nu);
      read_into(s->b, s->nxn);
    }
    s->ne = ne[k];
    for (i = 0; i < s->ne; ++i) {
      for (j = 0; j < s->nu; ++j) s->Eu[i + j * lq.ld_rows] = read_number();
      for (j = 0; j < s->nx; ++j) s->Ex[i + j * lq.ld_rows] = read_number();
      s->e[i] = read_number();
    }
  }
  if (status == 0) {
    status = ic_lq_factor(&lq);
    if (status == IC_OK) status = ic_lq_solve(&lq);
    printf("status %d\n", status);
  } else {
    status = -1;  /* the setup's refusal, printed above */
  }
  if (status == IC_OK) {
    for (k = 0; k <= N; ++k) {
      print_vector("u", stages[k].u, stages[k].nu);
      print_vector("x", stages[k].x, stages[k].nx);
      print_vector("lam", stages[k].lam, stages[k].nx);
      print_vector("mu", stages[k].mu, stages[k].ne);
    }
  }
  free(nx);
  free(nu);
  free(ne);
  free(stages);
  free(arena.d);
  free(arena.i);
  return status == -1;
}
