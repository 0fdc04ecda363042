/* Drives the motor's three S-functions as Simulink would (initialize sizes, sample times,
 * start, outputs and updates over a closed loop, terminate) and checks them against the C API.
 * Run under AddressSanitizer and UndefinedBehaviorSanitizer. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "simstruc.h"

#define mdlInitializeSizes mpc_InitializeSizes
#define mdlInitializeSampleTimes mpc_InitializeSampleTimes
#define mdlStart mpc_Start
#define mdlOutputs mpc_Outputs
#define mdlTerminate mpc_Terminate
#include "motor_sfunction.c"
#undef S_FUNCTION_NAME
#undef S_FUNCTION_LEVEL
#undef MDL_START
#undef mdlInitializeSizes
#undef mdlInitializeSampleTimes
#undef mdlStart
#undef mdlOutputs
#undef mdlTerminate

#define mdlInitializeSizes plant_InitializeSizes
#define mdlInitializeSampleTimes plant_InitializeSampleTimes
#define mdlInitializeConditions plant_InitializeConditions
#define mdlStart plant_Start
#define mdlOutputs plant_Outputs
#define mdlUpdate plant_Update
#define mdlTerminate plant_Terminate
#include "motor_plant_sfunction.c"
#undef S_FUNCTION_NAME
#undef S_FUNCTION_LEVEL
#undef MDL_START
#undef MDL_UPDATE
#undef MDL_INITIALIZE_CONDITIONS
#undef mdlInitializeSizes
#undef mdlInitializeSampleTimes
#undef mdlInitializeConditions
#undef mdlStart
#undef mdlOutputs
#undef mdlUpdate
#undef mdlTerminate

#define mdlInitializeSizes cost_InitializeSizes
#define mdlInitializeSampleTimes cost_InitializeSampleTimes
#define mdlStart cost_Start
#define mdlOutputs cost_Outputs
#define mdlTerminate cost_Terminate
#include "motor_cost_sfunction.c"

static int failures = 0;
#define CHECK(what, condition) do { \
    if (condition) printf("ok %s\n", what); \
    else { printf("FAIL %s\n", what); ++failures; } } while (0)

typedef struct {
  SimStruct S;
  double* in[MAX_PORTS];
  double* out[MAX_PORTS];
} block_t;

static void wire(block_t* b) {
  int i;
  for (i = 0; i < b->S.n_in; ++i) {
    b->in[i] = (double*)calloc((size_t)b->S.in_width[i], sizeof(double));
    b->S.in_signal[i] = b->in[i];
  }
  for (i = 0; i < b->S.n_out; ++i) {
    b->out[i] = (double*)calloc((size_t)b->S.out_width[i], sizeof(double));
    b->S.out_signal[i] = b->out[i];
  }
}

static void unwire(block_t* b) {
  int i;
  for (i = 0; i < b->S.n_in; ++i) free(b->in[i]);
  for (i = 0; i < b->S.n_out; ++i) free(b->out[i]);
}

static void parameters_from(block_t* mpc, motor_struct* ref) {
  /* ports 1..5: x_s, u_s, Q, R, Qf at their defaults */
  const char* pools[] = {"x_s", "u_s", "Q", "R", "Qf"};
  int i;
  for (i = 0; i < 5; ++i) motor_get(ref, pools[i], IMPACT_ALL, IMPACT_EVERYWHERE, mpc->in[i + 1],
                                    IMPACT_FULL);
}

int main(void) {
  double ts_value = 0.1666 / 50, x0_value[2] = {0, 0};
  mxArray ts = {&ts_value, 1}, x0 = {x0_value, 2};
  block_t mpc, mpc2, plant, cost;
  motor_struct* ref = motor_initialize(NULL, NULL);
  motor_struct* ref2 = motor_initialize(NULL, NULL);
  double u_ref[1], x[2], traj[102], x_s2[2] = {-1, 0};
  int step, same = 1, same2 = 1, objective_ok = 1, differ = 0, i;
  memset(&mpc, 0, sizeof(mpc));
  memset(&mpc2, 0, sizeof(mpc2));
  memset(&plant, 0, sizeof(plant));
  memset(&cost, 0, sizeof(cost));

  mpc.S.params_given = 1;
  mpc.S.params[0] = &ts;
  mpc_InitializeSizes(&mpc.S);
  CHECK("mpc ports", mpc.S.n_in == 7 && mpc.S.n_out == 4 && mpc.S.in_width[0] == 2 &&
        mpc.S.in_width[3] == 4 && mpc.S.in_width[6] == 1 && mpc.S.out_width[0] == 1 &&
        mpc.S.out_width[1] == 102 && mpc.S.out_width[2] == 50 && mpc.S.out_width[3] == 3);
  mpc_InitializeSampleTimes(&mpc.S);
  CHECK("mpc sample time", mpc.S.sample_time == ts_value);
  wire(&mpc);
  mpc_Start(&mpc.S);
  CHECK("mpc started", mpc.S.pwork[0] != NULL && mpc.S.error == NULL);
  parameters_from(&mpc, ref);

  mpc2 = mpc;  /* a second block of the same library: its own controller */
  memset(mpc2.S.pwork, 0, sizeof(mpc2.S.pwork));
  wire(&mpc2);
  mpc_Start(&mpc2.S);
  parameters_from(&mpc2, ref);
  mpc2.in[1][0] = x_s2[0];
  mpc2.in[1][1] = x_s2[1];
  motor_set(ref2, "x_s", IMPACT_ALL, 0, x_s2, IMPACT_FULL);
  CHECK("two blocks, two controllers", mpc2.S.pwork[0] != mpc.S.pwork[0]);

  plant.S.params_given = 2;
  plant.S.params[0] = &ts;
  plant.S.params[1] = &x0;
  plant_InitializeSizes(&plant.S);
  CHECK("plant ports", plant.S.n_in == 1 && plant.S.n_out == 1 && plant.S.n_disc == 2);
  plant_InitializeSampleTimes(&plant.S);
  wire(&plant);
  plant_InitializeConditions(&plant.S);
  plant_Start(&plant.S);

  cost.S.params_given = 1;
  cost.S.params[0] = &ts;
  cost_InitializeSizes(&cost.S);
  CHECK("cost ports", cost.S.n_in == 2 && cost.S.in_width[0] == 102 && cost.S.out_width[0] == 1);
  cost_InitializeSampleTimes(&cost.S);
  CHECK("cost sample time", cost.S.sample_time == ts_value);
  wire(&cost);
  cost_Start(&cost.S);

  for (step = 0; step < 100; ++step) {
    plant_Outputs(&plant.S, 0);
    memcpy(mpc.in[0], plant.out[0], sizeof(double) * 2);
    memcpy(mpc2.in[0], plant.out[0], sizeof(double) * 2);
    mpc_Outputs(&mpc.S, 0);
    mpc_Outputs(&mpc2.S, 0);
    /* the same through the C API */
    memcpy(x, plant.out[0], sizeof(x));
    motor_set(ref, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
    motor_solve(ref);
    motor_get(ref, "u_opt", IMPACT_ALL, 0, u_ref, IMPACT_FULL);
    same = same && mpc.out[0][0] == u_ref[0] && mpc.out[3][0] == motor_get_stats(ref)->status &&
           mpc.out[3][1] == motor_get_stats(ref)->iterations;
    motor_get(ref, "x_opt", IMPACT_ALL, IMPACT_EVERYWHERE, traj, IMPACT_FULL);
    for (i = 0; i < 102; ++i) same = same && mpc.out[1][i] == traj[i];
    motor_set(ref2, "x_current", IMPACT_ALL, 0, x, IMPACT_FULL);
    motor_solve(ref2);
    motor_get(ref2, "u_opt", IMPACT_ALL, 0, u_ref, IMPACT_FULL);
    same2 = same2 && mpc2.out[0][0] == u_ref[0];
    differ = differ || mpc2.out[0][0] != mpc.out[0][0];
    memcpy(cost.in[0], mpc.out[1], sizeof(double) * 102);
    memcpy(cost.in[1], mpc.out[2], sizeof(double) * 50);
    cost_Outputs(&cost.S, 0);
    objective_ok = objective_ok && fabs(cost.out[0][0] - motor_get_stats(ref)->objective) <=
                   1e-9 * (1 + fabs(cost.out[0][0]));
    plant.in[0][0] = mpc.out[0][0];
    plant_Update(&plant.S, 0);
  }
  CHECK("mpc block equals the C API over 100 steps", same);
  CHECK("second block equals its own C API run", same2);
  CHECK("the two blocks do not share memory", differ);
  CHECK("cost block gives the objective", objective_ok);
  CHECK("closed loop reaches the target", fabs(plant.S.disc[0] + 3) < 0.2);
  mpc_Terminate(&mpc.S);
  mpc_Terminate(&mpc2.S);
  plant_Terminate(&plant.S);
  cost_Terminate(&cost.S);
  CHECK("terminated", mpc.S.pwork[0] == NULL && plant.S.pwork[0] == NULL);
  unwire(&mpc);
  unwire(&mpc2);
  unwire(&plant);
  unwire(&cost);
  motor_destroy(ref);
  motor_destroy(ref2);
  printf("%d failures\n", failures);
  return failures;
}
