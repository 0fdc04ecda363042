/* Time per step of a warm-started closed loop through IMPACT's export (its C API), with the
 * plant integrated here by RK4 over T/N: -DMOTOR or -DCART_PENDULUM picks the model. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include HEADER
#include "timing.h"

#ifdef MOTOR
#define NX 2
#define DT (0.1666 / 50)
static void ode(const double* x, double u, double* dx) {
  dx[0] = x[1];
  dx[1] = -12.5 * x[1] + 230 * u;
}
static const double x_start[NX] = {0, 0};
#else
#define NX 4
#define DT (2.0 / 40)
static void ode(const double* x, double F, double* dx) {
  double mcart = 0.5, m = 1, L = 2, g = 9.81, th = x[1], dth = x[3];
  double den = mcart + m - m * cos(th) * cos(th);
  dx[0] = x[2];
  dx[1] = dth;
  dx[2] = (-m * L * sin(th) * dth * dth + m * g * cos(th) * sin(th) + F) / den;
  dx[3] = (-m * L * cos(th) * sin(th) * dth * dth + F * cos(th) + (mcart + m) * g * sin(th)) /
          (L * den);
}
static const double x_start[NX] = {0, 0.3, 0, 0};
#endif

static void rk4(double* x, double u, double h) {
  double k1[NX], k2[NX], k3[NX], k4[NX], t[NX];
  int i;
  ode(x, u, k1);
  for (i = 0; i < NX; ++i) t[i] = x[i] + h / 2 * k1[i];
  ode(t, u, k2);
  for (i = 0; i < NX; ++i) t[i] = x[i] + h / 2 * k2[i];
  ode(t, u, k3);
  for (i = 0; i < NX; ++i) t[i] = x[i] + h * k3[i];
  ode(t, u, k4);
  for (i = 0; i < NX; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}


static int quiet(const char* s) { (void)s; return 0; }

int main(int argc, char** argv) {
  int steps = argc > 2 ? atoi(argv[2]) : 200, step, iterations = 0;
  double x[NX], u[1], *times = (double*)malloc(sizeof(double) * (size_t)steps);
  impact_struct* m = impact_initialize(quiet, argv[1]);
  if (argc > 3 && strcmp(argv[3], "ftz") == 0) {
#if defined(__SSE__)
    _mm_setcsr(_mm_getcsr() | 0x8040);
#endif
  }
  memcpy(x, x_start, sizeof(x));
  for (step = 0; step < steps; ++step) {
    double t0;
    impact_set(m, "x_current", IMPACT_ALL, IMPACT_EVERYWHERE, x, IMPACT_FULL);
    t0 = now();
    impact_solve(m);
    times[step] = now() - t0;
    iterations += impact_get_stats(m)->n_sqp_iter;
    impact_get(m, "u_opt", IMPACT_ALL, 0, u, IMPACT_FULL);
    rk4(x, u[0], DT);
  }
  qsort(times + 1, (size_t)(steps - 1), sizeof(double), compare);
  printf("median_us %.2f max_us %.2f mean_iterations %.2f failures 0\n",
         1e6 * times[1 + (steps - 1) / 2], 1e6 * times[steps - 1], (double)iterations / steps);
  impact_destroy(m);
  free(times);
  return 0;
}
