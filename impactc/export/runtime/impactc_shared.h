/* impactc runtime: the functions that one of its translation units calls in another.
 *
 * By default the runtime is included into one translation unit and every function is static.
 * An exported controller compiles it as two instead, side by side: the QP (impactc_dense.c,
 * impactc_riccati.c, impactc_qp.c) in one, the SQP (impactc_sqp.c) with the controller's API
 * in the other (the cart pendulum's API and runtime took 3 s at -O2 as one unit, 1.6 and 1.3 s
 * as two). Such a controller defines IC_PREFIX, its own prefix, before it includes the
 * runtime in both: the few functions below are then external under names that begin with
 * it, so that two controllers linked into one program still share no symbol, and declared
 * here for the unit that calls them. Without IC_PREFIX they stay static. */
#ifndef IMPACTC_SHARED_H
#define IMPACTC_SHARED_H

#include "impactc_runtime.h"

#ifdef IC_PREFIX
#define IC_PASTE_(a, b) a##b
#define IC_PASTE(a, b) IC_PASTE_(a, b)
#define ic_take IC_PASTE(IC_PREFIX, ic_take)
#define ic_entry_value IC_PASTE(IC_PREFIX, ic_entry_value)
#define ic_qp_setup IC_PASTE(IC_PREFIX, ic_qp_setup)
#define ic_qp_solve IC_PASTE(IC_PREFIX, ic_qp_solve)
#define ic_qp_stationarity IC_PASTE(IC_PREFIX, ic_qp_stationarity)
#define IC_SHARED

/* impactc_riccati.c: n numbers from the arena */
ic_real* ic_take(ic_arena* a, int n);
/* impactc_qp.c: a stage entry's value at (u, x); the QP's setup, solve and stationarity */
ic_real ic_entry_value(const ic_qp_stage* s, int c, const ic_real* u, const ic_real* x);
int ic_qp_setup(ic_qp* qp, int N, const int* nx, const int* nu, const int* ng,
                ic_qp_stage* stages, ic_lq_stage* lq_stages, ic_arena* a);
int ic_qp_solve(ic_qp* qp, int warm);
ic_real ic_qp_stationarity(ic_qp* qp);
#else
#define IC_SHARED IC_STATIC
#endif

#endif
