/* Counts heap use while the motor controller runs a closed loop: link with
 * -Wl,--wrap=malloc -Wl,--wrap=calloc -Wl,--wrap=realloc -Wl,--wrap=free */
#include <stdio.h>
#include <stdlib.h>

#include "motor.h"

void* __real_malloc(size_t size);
void* __real_calloc(size_t n, size_t size);
void* __real_realloc(void* p, size_t size);
void __real_free(void* p);

static int counting = 0;
static long allocations = 0;

void* __wrap_malloc(size_t size) { if (counting) ++allocations; return __real_malloc(size); }
void* __wrap_calloc(size_t n, size_t size) {
  if (counting) ++allocations;
  return __real_calloc(n, size);
}
void* __wrap_realloc(void* p, size_t size) {
  if (counting) ++allocations;
  return __real_realloc(p, size);
}
void __wrap_free(void* p) { if (counting) ++allocations; __real_free(p); }

int main(void) {
  double x[2] = {0, 0}, u[1], x_next[2];
  int step, failures = 0;
  long during;
  motor_struct* m;
  counting = 1;
  m = motor_initialize(NULL, NULL);
  printf("allocations in initialize: %ld\n", allocations);
  allocations = 0;
  for (step = 0; step < 100; ++step) {
    motor_set(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
    failures += motor_solve(m) != 0;
    motor_get(m, "u_opt", IMPACT_ALL, 0, u, IMPACT_FULL);
    motor_simulate(m, x, u, x_next);
    x[0] = x_next[0];
    x[1] = x_next[1];
  }
  during = allocations;
  counting = 0;
  motor_destroy(m);
  printf("allocations during 100 closed-loop steps: %ld\n", during);
  printf("failed solves: %d\n", failures);
  return 0;
}
