/* Two exported controllers in one program: prefixed symbols, separate memory. */
#include <stdio.h>

#include "motor.h"
#include "pendulum.h"

int main(void) {
  double x[2] = {0.1, 0}, u1[1], u2[1], xp[4] = {0.5, 0, 0, 0}, v[1];
  motor_struct* a = motor_initialize(NULL, NULL);
  motor_struct* b = motor_initialize(NULL, NULL);
  pendulum_struct* c = pendulum_initialize(NULL, NULL);
  int ok = a && b && c;
  motor_set(a, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
  ok = ok && motor_solve(a) == 0 && pendulum_solve(c) == 0;
  motor_get(a, "u_opt", IMPACT_ALL, 0, u1, IMPACT_FULL);
  /* b was never told x: it solves from x_meas = 0, and must not see a's data */
  ok = ok && motor_solve(b) == 0;
  motor_get(b, "u_opt", IMPACT_ALL, 0, u2, IMPACT_FULL);
  pendulum_get(c, "x_opt", "pos", 0, v, IMPACT_FULL);
  printf("motor a u0 %.17g\nmotor b u0 %.17g\npendulum pos0 %.17g\n", u1[0], u2[0], v[0]);
  motor_destroy(a);
  motor_destroy(b);
  pendulum_destroy(c);
  (void)xp;
  return ok ? 0 : 1;
}
