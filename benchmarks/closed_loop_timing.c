/* Time per step of a warm-started closed loop through an exported controller.
 * Compiled per problem with -DPREFIX=<name> -DHEADER='"<name>.h"' (POSIX clock for timing).
 * Usage: closed_loop_timing STEPS [ftz]   (ftz: flush denormals to zero, x86 SSE only) */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include HEADER
#include "timing.h"

#define CAT(a, b) a##_##b
#define XCAT(a, b) CAT(a, b)
#define API(f) XCAT(PREFIX, f)


int main(int argc, char** argv) {
  int steps = argc > 1 ? atoi(argv[1]) : 200, step, i, failures = 0, iterations = 0;
  long qp_iterations = 0;
  double total = 0.0;
  double x[64], x_next[64], u[64], *times = (double*)malloc(sizeof(double) * (size_t)steps);
  API(struct)* m = API(initialize)(NULL, NULL);
  if (argc > 2 && strcmp(argv[2], "ftz") == 0) {
#if defined(__SSE__)
    _mm_setcsr(_mm_getcsr() | 0x8040); /* flush to zero, denormals are zero */
#endif
  }
  API(get)(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
  for (step = 0; step < steps; ++step) {
    double t0;
    API(set)(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
    t0 = now();
    {
      int status = API(solve)(m);
      failures += status != 0 && status != 7;  /* 7: a real-time iteration's step, as asked */
    }
    times[step] = now() - t0;
    if (step > 0) {
      iterations += API(get_stats)(m)->iterations;
      qp_iterations += API(get_stats)(m)->qp_iterations;
      total += times[step];
    }
    API(get)(m, "u_opt", IMPACT_ALL, 0, u, IMPACT_FULL);
    API(simulate)(m, x, u, x_next);
    for (i = 0; i < API(get_nx)(m); ++i) x[i] = x_next[i];
  }
  qsort(times + 1, (size_t)(steps - 1), sizeof(double), compare); /* step 0 is a cold start */
  /* the warm steps only: step 0 is a cold start */
  printf("median_us %.2f max_us %.2f mean_iterations %.2f us_per_iteration %.2f "
         "mean_qp_iterations %.2f us_per_qp_iteration %.2f failures %d static_bytes %lu\n",
         1e6 * times[1 + (steps - 1) / 2], 1e6 * times[steps - 1],
         (double)iterations / (steps - 1), iterations ? 1e6 * total / iterations : 0.0,
         (double)qp_iterations / (steps - 1),
         qp_iterations ? 1e6 * total / (double)qp_iterations : 0.0, failures,
         (unsigned long)sizeof(*m));
  API(destroy)(m);
  free(times);
  return 0;
}
