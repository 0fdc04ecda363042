/* What both timing programs share: a monotonic clock and a comparison for qsort. */
#ifndef IMPACTC_BENCH_TIMING_H
#define IMPACTC_BENCH_TIMING_H
#include <time.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int compare(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}
#endif
