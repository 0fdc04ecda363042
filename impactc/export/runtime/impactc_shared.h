/* impactc runtime: the functions that one of its translation units calls in another.
 *
 * By default the runtime is included into one translation unit and every function is static.
 * An exported controller compiles it as translation units of their own instead, side by side:
 * the QP (impactc_dense.c, impactc_riccati.c, impactc_qp.c), the SQP (impactc_sqp.c) and the
 * controller's API (the cart pendulum's API and runtime took 3 s at -O2 as one unit; the QP
 * alone takes 1.7 s, the SQP 0.9 s). Such a controller defines IC_PREFIX, its own prefix,
 * before it includes the runtime in each: the functions below are then external under names
 * that begin with it, so that two controllers linked into one program still share no symbol,
 * and declared here for the units that call them. Without IC_PREFIX they stay static. */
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
#define ic_sqp_setup IC_PASTE(IC_PREFIX, ic_sqp_setup)
#define ic_sqp_load IC_PASTE(IC_PREFIX, ic_sqp_load)
#define ic_sqp_solve IC_PASTE(IC_PREFIX, ic_sqp_solve)
#define ic_sqp_prepare IC_PASTE(IC_PREFIX, ic_sqp_prepare)
#define ic_sqp_feedback IC_PASTE(IC_PREFIX, ic_sqp_feedback)
#define ic_sqp_converged IC_PASTE(IC_PREFIX, ic_sqp_converged)
#define ic_sqp_keep_good IC_PASTE(IC_PREFIX, ic_sqp_keep_good)
#define ic_sqp_recover IC_PASTE(IC_PREFIX, ic_sqp_recover)
#define ic_sqp_shift IC_PASTE(IC_PREFIX, ic_sqp_shift)
#define ic_sqp_reset_multipliers IC_PASTE(IC_PREFIX, ic_sqp_reset_multipliers)
#define IC_SHARED
/* the SQP's entry points (impactc_runtime.h makes them static inline in one unit) */
#undef IC_API
#define IC_API

/* impactc_riccati.c: n numbers from the arena */
ic_real* ic_take(ic_arena* a, int n);
/* impactc_qp.c: a stage entry's value at (u, x); the QP's setup, solve and stationarity */
ic_real ic_entry_value(const ic_qp_stage* s, int c, const ic_real* u, const ic_real* x);
int ic_qp_setup(ic_qp* qp, int N, const int* nx, const int* nu, const int* ng,
                ic_qp_stage* stages, ic_lq_stage* lq_stages, ic_arena* a);
int ic_qp_solve(ic_qp* qp, int warm);
ic_real ic_qp_stationarity(ic_qp* qp);
/* impactc_sqp.c */
int ic_sqp_setup(ic_sqp* sqp, int N, const int* nx, const int* nu, const int* ng, int nps,
                 ic_sqp_stage* stages, ic_qp_stage* qp_stages, ic_lq_stage* lq_stages,
                 ic_arena* a);
int ic_sqp_load(ic_sqp* sqp, const ic_real* p);
int ic_sqp_solve(ic_sqp* sqp, const ic_real* p);
int ic_sqp_prepare(ic_sqp* sqp, const ic_real* p);
int ic_sqp_feedback(ic_sqp* sqp, const ic_real* p);
int ic_sqp_converged(const ic_sqp* sqp);
void ic_sqp_keep_good(ic_sqp* sqp);
int ic_sqp_recover(ic_sqp* sqp);
void ic_sqp_shift(ic_sqp* sqp);
void ic_sqp_reset_multipliers(ic_sqp* sqp);
#else
#define IC_SHARED IC_STATIC
#endif

#endif
