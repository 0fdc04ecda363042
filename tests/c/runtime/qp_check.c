/* Drives the runtime's QP solver on a problem read from stdin: a cold solve (interior point,
 * polished), then a warm one from its active set; prints both, for tests/test_runtime.py.
 *
 * Input: N, then nx[0..N], nu[0..N], ng[0..N]; then for k = 0..N: R S Q r q (column-major),
 * for k < N: A B b, then lb ub of the nu + nx + ng entries, then D C (ng x nu, ng x nx).
 * Output per solve: "solve cold|warm|empty status S ipm I as A back B checks C factored F
 * kept K" (B: updates taken back as inconsistent; C: the solution's own checks run; F: the
 * stages' factorizations; K: those of them that kept their rows' QR), then per stage "u ...", "x ...",
 * "lam ...", "mu ...". */
#include <stdio.h>
#include <stdlib.h>

#include "impactc_dense.c"
#include "impactc_riccati.c"
#include "impactc_qp.c"

#include "check_input.h"

static void print_vector(const char* label, const double* x, int n) {
  int i;
  printf("%s", label);
  for (i = 0; i < n; ++i) printf(" %.17g", x[i]);
  printf("\n");
}

static void report(const ic_qp* qp, const char* label, int status) {
  int k;
  printf("solve %s status %d ipm %d as %d back %d checks %d factored %d kept %d\n", label,
         status, qp->stats.iterations, qp->stats.active_set_iterations, qp->stats.take_backs,
         qp->stats.checks, qp->stats.stages_factored, qp->stats.rows_kept);
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    print_vector("u", s->u, s->nu);
    print_vector("x", s->x, s->nx);
    print_vector("lam", s->lam, s->nx);
    print_vector("mu", s->mu, s->nc);
  }
}

int main(void) {
  int N = (int)read_number(), k, status;
  int* nx = (int*)calloc((size_t)N + 1, sizeof(int));
  int* nu = (int*)calloc((size_t)N + 1, sizeof(int));
  int* ng = (int*)calloc((size_t)N + 1, sizeof(int));
  ic_qp qp;
  ic_qp_stage* stages = (ic_qp_stage*)calloc((size_t)N + 1, sizeof(ic_qp_stage));
  ic_lq_stage* lq_stages = (ic_lq_stage*)calloc((size_t)N + 1, sizeof(ic_lq_stage));
  ic_arena arena;
  arena.capd = 8000000;
  arena.capi = 400000;
  arena.d = (double*)calloc((size_t)arena.capd, sizeof(double));
  arena.i = (int*)calloc((size_t)arena.capi, sizeof(int));
  arena.nd = arena.ni = arena.failed = 0;
  for (k = 0; k <= N; ++k) nx[k] = (int)read_number();
  for (k = 0; k <= N; ++k) nu[k] = (int)read_number();
  for (k = 0; k <= N; ++k) ng[k] = (int)read_number();
  if (ic_qp_setup(&qp, N, nx, nu, ng, stages, lq_stages, &arena) != 0) {
    printf("setup failed\n");
    return 1;
  }
  for (k = 0; k <= N; ++k) {
    ic_qp_stage* s = &stages[k];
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
    read_into(s->lb, s->nc);
    read_into(s->ub, s->nc);
    read_into(s->D, s->ng * s->nu);
    read_into(s->C, s->ng * s->nx);
  }
  status = ic_qp_solve(&qp, 0);
  report(&qp, "cold", status);
  status = ic_qp_solve(&qp, 1);
  report(&qp, "warm", status);
  for (k = 0; k <= N; ++k) {
    int c;
    for (c = 0; c < stages[k].nc; ++c) stages[k].active[c] = 0;
  }
  status = ic_qp_solve(&qp, 1);
  report(&qp, "empty", status);
  free(nx);
  free(nu);
  free(ng);
  free(stages);
  free(lq_stages);
  free(arena.d);
  free(arena.i);
  return 0;
}
