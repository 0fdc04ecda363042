/* A closed loop through an exported controller, printing every number at full precision.
 * Compiled per problem with -DPREFIX=<name> -DHEADER='"<name>.h"'. Usage: run_loop STEPS */
#include <stdio.h>
#include <stdlib.h>

#include HEADER

#define CAT(a, b) a##_##b
#define XCAT(a, b) CAT(a, b)
#define API(f) XCAT(PREFIX, f)

int main(int argc, char** argv) {
  int steps = argc > 1 ? atoi(argv[1]) : 1;
  int nx, nu, N, step, i, rows, cols, has_x_current;
  double *x, *x_next, *u, *traj;
  API(struct)* m = API(initialize)(NULL, NULL);
  if (!m) return 1;
  nx = API(get_nx)(m);
  nu = API(get_nu)(m);
  N = API(get_N)(m);
  x = (double*)calloc((size_t)nx, sizeof(double));
  x_next = (double*)calloc((size_t)nx, sizeof(double));
  u = (double*)calloc((size_t)nu, sizeof(double));
  traj = (double*)calloc((size_t)(nx * (N + 1) + 1), sizeof(double));
  has_x_current = API(get)(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL) == 0;
  for (step = 0; step < steps; ++step) {
    const API(stats)* s;
    if (has_x_current) API(set)(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
    API(solve)(m);
    s = API(get_stats)(m);
    API(get)(m, "u_opt", IMPACT_ALL, 0, u, IMPACT_FULL);
    printf("step %d status %d iterations %d objective %.17g u", step, s->status, s->iterations,
           s->objective);
    for (i = 0; i < nu; ++i) printf(" %.17g", u[i]);
    printf("\n");
    if (step == 0) {
      API(get_size)(m, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, IMPACT_FULL, &rows, &cols);
      API(get)(m, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, traj, IMPACT_FULL);
      printf("x_opt");
      for (i = 0; i < rows * cols; ++i) printf(" %.17g", traj[i]);
      printf("\n");
      API(get)(m, "T", IMPACT_ALL, 0, traj, IMPACT_FULL);
      printf("T %.17g\n", traj[0]);
    }
    API(simulate)(m, x, u, x_next);
    for (i = 0; i < nx; ++i) x[i] = x_next[i];
    printf("x");
    for (i = 0; i < nx; ++i) printf(" %.17g", x[i]);
    printf("\n");
  }
  API(destroy)(m);
  free(x);
  free(x_next);
  free(u);
  free(traj);
  return 0;
}
