/* A stand-in for the few parts of Simulink's run-time that impactc's S-functions use, so that
 * they can be driven and checked without MATLAB. Not Simulink: just enough SimStruct. */
#ifndef IMPACTC_TEST_SIMSTRUC_H
#define IMPACTC_TEST_SIMSTRUC_H

#include <stddef.h>

typedef double real_T;
typedef int int_T;

typedef struct {
  double* pr;
  size_t n;
} mxArray;

#define MAX_PORTS 32

typedef struct SimStruct_tag {
  int params_expected, params_given;
  const mxArray* params[4];
  int n_in, n_out, n_pwork, n_disc, options;
  int in_width[MAX_PORTS], out_width[MAX_PORTS];
  const double* in_signal[MAX_PORTS];
  double* out_signal[MAX_PORTS];
  void* pwork[4];
  double sample_time, offset_time;
  double disc[64];
  const char* error;
} SimStruct;

#define SS_OPTION_EXCEPTION_FREE_CODE 1
#define mxGetPr(a) ((a)->pr)
#define ssSetNumSFcnParams(S, n) ((S)->params_expected = (n))
#define ssGetNumSFcnParams(S) ((S)->params_expected)
#define ssGetSFcnParamsCount(S) ((S)->params_given)
#define ssSetSFcnParamTunable(S, i, v) ((void)(S), (void)(i), (void)(v))
#define ssGetSFcnParam(S, i) ((S)->params[i])
#define ssSetNumInputPorts(S, n) ((S)->n_in = (n), (n) <= MAX_PORTS)
#define ssSetNumOutputPorts(S, n) ((S)->n_out = (n), (n) <= MAX_PORTS)
#define ssSetInputPortWidth(S, i, w) ((S)->in_width[i] = (w))
#define ssSetOutputPortWidth(S, i, w) ((S)->out_width[i] = (w))
#define ssSetInputPortDirectFeedThrough(S, i, v) ((void)(S), (void)(i), (void)(v))
#define ssSetInputPortRequiredContiguous(S, i, v) ((void)(S), (void)(i), (void)(v))
#define ssSetNumSampleTimes(S, n) ((void)(S), (void)(n))
#define ssSetNumPWork(S, n) ((S)->n_pwork = (n))
#define ssSetNumDiscStates(S, n) ((S)->n_disc = (n))
#define ssSetOptions(S, o) ((S)->options = (o))
#define ssSetSampleTime(S, i, t) ((void)(i), (S)->sample_time = (t))
#define ssSetOffsetTime(S, i, t) ((void)(i), (S)->offset_time = (t))
#define ssGetPWork(S) ((S)->pwork)
#define ssSetErrorStatus(S, m) ((S)->error = (m))
#define ssGetInputPortSignal(S, i) ((const void*)(S)->in_signal[i])
#define ssGetOutputPortRealSignal(S, i) ((S)->out_signal[i])
#define ssGetRealDiscStates(S) ((S)->disc)

#endif
