/* The runtime's memory macros (impactc_runtime.h) against what its setup functions take, for
 * the stage sizes given on the command line: N then nx nu ng per stage (N + 1 of them), nps.
 * Prints "doubles USED MACRO ints USED MACRO". */
#include <stdio.h>
#include <stdlib.h>

#include "impactc_dense.c"
#include "impactc_riccati.c"
#include "impactc_qp.c"

#include "impactc_sqp.c"

int main(int argc, char** argv) {
  int N = atoi(argv[1]), k, nps = atoi(argv[2 + 3 * (N + 1)]), L = 1, nxm = 0, num = 0;
  int *nx = (int*)calloc((size_t)N + 1, sizeof(int)), *nu = (int*)calloc((size_t)N + 1,
                                                                          sizeof(int));
  int *ng = (int*)calloc((size_t)N + 1, sizeof(int));
  long doubles = 0, ints = 0;
  ic_sqp sqp;
  ic_arena a;
  ic_sqp_stage* s = (ic_sqp_stage*)calloc((size_t)N + 1, sizeof(ic_sqp_stage));
  ic_qp_stage* q = (ic_qp_stage*)calloc((size_t)N + 1, sizeof(ic_qp_stage));
  ic_lq_stage* l = (ic_lq_stage*)calloc((size_t)N + 1, sizeof(ic_lq_stage));
  (void)argc;
  for (k = 0; k <= N; ++k) {
    nx[k] = atoi(argv[2 + 3 * k]);
    nu[k] = atoi(argv[3 + 3 * k]);
    ng[k] = atoi(argv[4 + 3 * k]);
    if (nx[k] + nu[k] + ng[k] > L) L = nx[k] + nu[k] + ng[k];
    if (nx[k] > nxm) nxm = nx[k];
    if (nu[k] > num) num = nu[k];
  }
  for (k = 0; k <= N; ++k) {
    int nn = k < N ? nx[k + 1] : 0;
    doubles += IC_STAGE_DOUBLES(nx[k], nu[k], ng[k], nn, nps, L);
    ints += IC_STAGE_INTS(nx[k], nu[k], ng[k], nn, L);
  }
  doubles += IC_GLOBAL_DOUBLES(nxm, num, L);
  ints += IC_GLOBAL_INTS(nxm, num, L);
  a.capd = (int)doubles;
  a.capi = (int)ints;
  a.d = (double*)calloc((size_t)doubles, sizeof(double));
  a.i = (int*)calloc((size_t)ints, sizeof(int));
  a.nd = a.ni = a.failed = 0;
  if (ic_sqp_setup(&sqp, N, nx, nu, ng, nps, s, q, l, &a) != 0) {
    printf("setup failed: the macros are too small\n");
    return 1;
  }
  printf("doubles %d %ld ints %d %ld\n", a.nd, doubles, a.ni, ints);
  free(nx);
  free(nu);
  free(ng);
  free(s);
  free(q);
  free(l);
  free(a.d);
  free(a.i);
  return 0;
}
