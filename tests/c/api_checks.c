/* The C API's contract on the motor controller: pools, ids, stages, flags, starts, errors.
 * Every check prints "ok <what>" or "FAIL <what>"; the exit code counts the failures. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#define IMPACT_USE_MOTOR
#include "motor.h"

static int failures = 0;
static char last_message[512];

static int sink(const char* format, ...);

#include <stdarg.h>
static int sink(const char* format, ...) {
  va_list args;
  va_start(args, format);
  vsnprintf(last_message, sizeof(last_message), format, args);
  va_end(args);
  return 0;
}

#define CHECK(what, condition) do { \
    if (condition) printf("ok %s\n", what); \
    else { printf("FAIL %s\n", what); ++failures; } } while (0)

int main(void) {
  double v[200], w[200], x[2] = {0.5, -1.0};
  int rows = 0, cols = 0;
  long long sz_arg, sz_res, sz_iw, sz_w;
  static const double* arg[MOTOR_SZ_ARG];
  static double* res[MOTOR_SZ_RES];
  static long long iw[MOTOR_SZ_IW + 1];
  static double work[MOTOR_SZ_W + 1];
  impact_struct* m = impact_initialize(sink, NULL);  /* the generic names of the paper */
  CHECK("initialize", m != NULL);
  CHECK("not solved yet", motor_get_stats(m)->status == IMPACT_NOT_SOLVED);

  /* sizes and introspection */
  CHECK("dimensions", motor_get_nx(m) == 2 && motor_get_nu(m) == 1 && motor_get_nz(m) == 0 &&
        motor_get_N(m) == 50 && motor_get_np(m) == 14);
  CHECK("id count", motor_get_id_count(m, "x_opt") == 2 && motor_get_id_count(m, "p") == 6);
  CHECK("id names", strcmp(motor_get_id_from_index(m, "x_opt", 1), "omega") == 0 &&
        strcmp(motor_get_id_from_index(m, "p", 3), "Q") == 0);
  CHECK("id out of range", motor_get_id_from_index(m, "x_opt", 2) == NULL);
  motor_get_size(m, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, IMPACT_FULL, &rows, &cols);
  CHECK("size x_opt everywhere", rows == 2 && cols == 51);
  motor_get_size(m, "u_opt", "v", 3, IMPACT_FULL, &rows, &cols);
  CHECK("size u_opt one id one stage", rows == 1 && cols == 1);
  motor_get_size(m, "p", "Q", IMPACT_EVERYWHERE, IMPACT_FULL, &rows, &cols);
  CHECK("size of a matrix parameter", rows == 4 && cols == 1);
  motor_get_size(m, "p", IMPACT_ALL, 0, IMPACT_FULL, &rows, &cols);
  CHECK("size of all parameters", rows == 14 && cols == 1);

  /* parameters: through "p" with an id, and as pools of their own */
  motor_get(m, "x_s", IMPACT_ALL, 0, v, IMPACT_FULL);
  CHECK("default parameter", v[0] == -3 && v[1] == 0);
  v[0] = -2;
  v[1] = NAN;  /* NaN leaves an entry untouched */
  CHECK("set a parameter pool", motor_set(m, "x_s", IMPACT_ALL, 0, v, IMPACT_FULL) == 0);
  motor_get(m, "p", "x_s", 0, w, IMPACT_FULL);
  CHECK("NaN leaves the entry", w[0] == -2 && w[1] == 0);
  CHECK("x_current is x_meas", motor_set(m, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL) == 0 &&
        motor_get(m, "x_meas", IMPACT_ALL, 0, w, IMPACT_FULL) == 0 && w[0] == 0.5 && w[1] == -1);
  CHECK("x_current by name", motor_get(m, "x_current", "motor.omega", 0, w, IMPACT_FULL) == 0 &&
        w[0] == -1);

  /* errors: negative codes and a message, never a crash */
  CHECK("bad pool", motor_set(m, "x_curent", IMPACT_ALL, 0, x, IMPACT_FULL) == IMPACT_ERR_POOL &&
        strstr(last_message, "unknown pool 'x_curent'") != NULL);
  CHECK("bad id", motor_get(m, "x_opt", "thetaa", 0, v, IMPACT_FULL) == IMPACT_ERR_ID &&
        strstr(last_message, "thetaa") != NULL);
  CHECK("bad parameter id", motor_get(m, "p", "nope", 0, v, IMPACT_FULL) == IMPACT_ERR_ID);
  CHECK("stage too large", motor_get(m, "x_opt", IMPACT_ALL, 51, v, IMPACT_FULL) ==
        IMPACT_ERR_STAGE);
  CHECK("negative stage", motor_get(m, "u_opt", IMPACT_ALL, -5, v, IMPACT_FULL) ==
        IMPACT_ERR_STAGE);
  CHECK("u stage N", motor_get(m, "u_opt", IMPACT_ALL, 50, v, IMPACT_FULL) == IMPACT_ERR_STAGE);
  CHECK("bad flags", motor_get(m, "x_opt", IMPACT_ALL, 0, v, 64) == IMPACT_ERR_FLAGS);
  CHECK("full and hrep", motor_get(m, "x_opt", IMPACT_ALL, 0, v, IMPACT_FULL | IMPACT_HREP) ==
        IMPACT_ERR_FLAGS);
  CHECK("read only", motor_set(m, "x_opt", IMPACT_ALL, 0, v, IMPACT_FULL) == IMPACT_ERR_READ_ONLY);
  CHECK("fixed T is read only", motor_set(m, "T", IMPACT_ALL, 0, v, IMPACT_FULL) ==
        IMPACT_ERR_READ_ONLY);
  CHECK("null data", motor_get(m, "x_opt", IMPACT_ALL, 0, NULL, IMPACT_FULL) ==
        IMPACT_ERR_ARGUMENT);
  CHECK("null pool", motor_get(m, NULL, IMPACT_ALL, 0, v, IMPACT_FULL) == IMPACT_ERR_ARGUMENT);
  CHECK("null controller", motor_solve(NULL) == IMPACT_ERR_ARGUMENT);

  /* solve, then the layouts of a trajectory */
  CHECK("solve", impact_solve(m) == IMPACT_SUCCESS && motor_get_stats(m)->iterations >= 1);
  motor_get(m, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, v, IMPACT_FULL);
  motor_get(m, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, w, IMPACT_FULL | IMPACT_ROW_MAJOR);
  CHECK("row major is the transpose", v[2 * 7 + 1] == w[51 * 1 + 7] && v[0] == 0.5);
  motor_get(m, "x_opt", "omega", IMPACT_EVERYWHERE, w, IMPACT_FULL);
  CHECK("one id everywhere", w[7] == v[2 * 7 + 1]);
  motor_get(m, "x_opt", IMPACT_ALL, 7, w, IMPACT_FULL);
  CHECK("one stage", w[0] == v[14] && w[1] == v[15]);
  CHECK("T of a fixed horizon", motor_get(m, "T", IMPACT_ALL, 0, w, IMPACT_FULL) == 0 &&
        fabs(w[0] - 0.1666) < 1e-15);

  /* starts: a hot start from the solution takes no step */
  impact_solve(m);
  CHECK("hot start converges at once", motor_get_stats(m)->iterations == 0);
  v[0] = 1;
  motor_set(m, "u_initial_guess", IMPACT_ALL, IMPACT_EVERYWHERE, v, IMPACT_HREP);
  motor_get(m, "u_initial_guess", IMPACT_ALL, 49, w, IMPACT_FULL);
  CHECK("hrep fills every stage", w[0] == 1);
  impact_solve(m);
  CHECK("a set guess cold starts", motor_get_stats(m)->iterations >= 1);
  motor_freshstart(m);
  motor_get(m, "u_initial_guess", IMPACT_ALL, 49, w, IMPACT_FULL);
  CHECK("freshstart resets the guess", w[0] == 0);
  motor_coldstart(m);
  CHECK("coldstart solves", motor_solve(m) == IMPACT_SUCCESS);
  motor_hotstart(m);

  /* caller-owned work memory */
  CHECK("work sizes", motor_work(m, &sz_arg, &sz_res, &sz_iw, &sz_w) == 0 &&
        sz_arg == MOTOR_SZ_ARG && sz_w == MOTOR_SZ_W);
  CHECK("set_work", motor_set_work(m, arg, res, iw, work) == 0);
  motor_coldstart(m);
  CHECK("solve with caller's work", motor_solve(m) == IMPACT_SUCCESS);
  CHECK("print_problem", motor_print_problem(m) == 0);

  /* recovery: after a refused and an absurd measurement, the next valid solve is a fresh
   * controller's (the motor's problem is a convex QP: one optimum) */
  {
    double absurd[2] = {1e300, 0}, infinite[2] = {INFINITY, 0}, good[2] = {0.3, 0.1};
    double u_fresh = 0, u_after = 1;
    impact_struct* fresh = impact_initialize(sink, NULL);
    motor_set(fresh, "x_current", IMPACT_ALL, 0, good, IMPACT_FULL);
    CHECK("a fresh controller solves", motor_solve(fresh) == IMPACT_SUCCESS);
    motor_get(fresh, "u_opt", IMPACT_ALL, 0, &u_fresh, IMPACT_FULL);
    CHECK("set refuses an infinite state",
          motor_set(m, "x_current", IMPACT_ALL, 0, infinite, IMPACT_FULL) != 0);
    motor_set(m, "x_current", IMPACT_ALL, 0, absurd, IMPACT_FULL);
    CHECK("an absurd state does not pass for solved", motor_solve(m) != IMPACT_SUCCESS);
    motor_set(m, "x_current", IMPACT_ALL, 0, good, IMPACT_FULL);
    CHECK("the next valid solve succeeds", motor_solve(m) == IMPACT_SUCCESS);
    motor_get(m, "u_opt", IMPACT_ALL, 0, &u_after, IMPACT_FULL);
    CHECK("and equals a fresh controller's", fabs(u_after - u_fresh) < 1e-8);
    impact_destroy(fresh);
  }
  impact_destroy(m);
  printf("%d failures\n", failures);
  return failures;
}
