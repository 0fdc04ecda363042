/* impactc runtime: its types and the size of its memory.
 *
 * The runtime is hand-written C99 (no heap, no recursion, libm only), copied as is into every
 * exported folder. Its .c files are included into the controller's own translation unit, so
 * that all its functions are internal (static) and two controllers never share a symbol; this
 * header is also included by the controller's public header, whose struct holds the memory
 * (sized at compile time by the macros at the end). */
#ifndef IMPACTC_RUNTIME_H
#define IMPACTC_RUNTIME_H

/* The precision: double, or float where IC_SINGLE is defined (the exported folder's
 * <name>_config.h defines it for `precision: single`). In single precision the math functions
 * are the float ones (impactc_float_math.h: sqrt of a float is sqrtf) and the folder's Makefile
 * compiles with -fsingle-precision-constant, so that no operation falls back to double (on a
 * Cortex-M4F, a library call each). Every tolerance below is written in terms of the type's
 * epsilon: those at double scale (1e-14, 1e-11) are below float's epsilon. */
#include <float.h>
#ifdef __FAST_MATH__
#error "impactc's runtime needs IEEE arithmetic: -ffast-math removes its NaN and infinity tests"
#endif
#ifdef IC_SINGLE
#include "impactc_float_math.h"
typedef float ic_real;
#define IC_EPS FLT_EPSILON
#define IC_INF HUGE_VALF
#define IC_SQRT_EPS 3.4526698e-4f /* sqrt(FLT_EPSILON) */
#define IC_EPS23 2.4233828e-5f    /* FLT_EPSILON^(2/3) */
/* the default tolerances of the SQP's residuals and of its QPs: stationarity at 3 sqrt(eps)
 * (the dual residual of a float solve stalls near 1e-4 on the cart pendulum) */
#define IC_TOL_STATIONARITY_DEFAULT 1e-3f
#define IC_TOL_DEFAULT 1e-4f
#define IC_QP_TOL_DEFAULT 1e-6f
#define ic_pow powf
#else
#include <math.h>
typedef double ic_real;
#define IC_EPS DBL_EPSILON
#define IC_INF HUGE_VAL
#define IC_SQRT_EPS 1.4901161193847656e-8 /* sqrt(DBL_EPSILON) */
#define IC_EPS23 3.6706604e-11            /* DBL_EPSILON^(2/3) */
#define IC_TOL_STATIONARITY_DEFAULT 1e-8
#define IC_TOL_DEFAULT 1e-8
#define IC_QP_TOL_DEFAULT 1e-10
#define ic_pow pow
#endif

/* The runtime's functions are static: internal to the controller's translation unit. Not
 * inline, which would have the compiler consider inlining all of them everywhere (twice the
 * compile time, for a few percent of speed); IC_INLINE marks the small ones a hot loop calls,
 * IC_API the entry points a program may use only some of (inline spares it the warnings
 * about the others). */
#ifndef IC_STATIC
#define IC_STATIC static
#endif
#define IC_INLINE static inline
#define IC_API static inline

/* NaN-sticky maximum and minimum, inlined (libm's fmax is a call, and drops a NaN: a NaN
 * residual must fail its test against a tolerance) */
IC_INLINE ic_real ic_max(ic_real a, ic_real b) { return a > b || a != a ? a : b; }
IC_INLINE ic_real ic_min(ic_real a, ic_real b) { return a < b || a != a ? a : b; }

/* a direction of a pivot below this (relative) is rank deficient: 9e-12 in double */
#define IC_RANK_TOL (IC_EPS23 / 4)
/* constraint rows inconsistent beyond this (relative) are infeasible: 1.5e-8 in double */
#define IC_CONSISTENCY_TOL IC_SQRT_EPS
/* a Cholesky pivot below this, relative to its column's own size, is not positive: 1.4e-14 */
#define IC_PIVOT_TOL (64 * IC_EPS)
/* a factorization whose every pivot kept this much of its own size (Cholesky's of its
 * diagonal, a QR's of its first) solves to about IC_EPS / IC_WELL_CONDITIONED, well inside
 * the QP's check of its solution (1e3 x its tolerance): the check is skipped */
#define IC_WELL_CONDITIONED IC_SQRT_EPS

enum { IC_OK = 0, IC_NOT_CONVEX = 1, IC_INCONSISTENT = 2 };

typedef struct {
  int nx, nu, nxn;   /* sizes of x_k and u_k, and of x_{k+1} (0 for the last stage) */
  /* the stage's data, set by the caller before factor (matrices) and solve (vectors) */
  ic_real *R, *S, *Q, *A, *B;          /* nu x nu, nu x nx, nx x nx, nxn x nx, nxn x nu;
                                       * B follows A in memory: [A B] is one nxn x (nx + nu) */
  ic_real *r, *q, *b;                  /* nu, nx, nxn */
  int ne;                             /* equality rows of this stage */
  ic_real *Eu, *Ex, *e;                /* ne x nu, ne x nx (leading dimension ld_rows), ne */
  /* the factorization */
  int m, rank, mh, rank_h;            /* stacked rows, their rank in u, rows propagated */
  int box;                            /* every row fixes one control: the fast path */
  ic_real *Quu, *Qux, *K, *P, *Lyy;    /* nu x nu, nu x nx, nu x nx, nx x nx, (nu-rank)^2 */
  ic_real *Fu, *tau, *Qh, *X12;        /* QR of Gu' (nu x m) and its reflectors, Q2 (nu x free) */
  ic_real *H, *C3;                     /* the constraint-to-go (mh x nx), dependent rows */
  int *perm, *perm_h;                 /* pivots of the QR of Gu' and of the propagated rows */
  ic_real conditioning;               /* this stage's share of ic_lq.conditioning */
  ic_real conditioning_rows;          /* ... of it, its rows' QR and propagation's */
  ic_real* G;                         /* nu x nx: the part of K that the rows fix */
  /* the vectors of a solve */
  ic_real *k, *p, *h, *qu, *g, *hfull; /* nu, nx, mh, nu, m, m */
  /* the solution */
  ic_real *u, *x, *lam, *mu, *nu_h;    /* nu, nx, nx (costate of this stage's x), ne, mh */
} ic_lq_stage;

typedef struct {
  int N;
  int ld_rows;             /* leading dimension of Eu, Ex (the most rows a stage can have) */
  ic_lq_stage* stages;     /* N + 1 of them */
  ic_real* work;            /* scratch: at least 4 * (max m) + 4 * (max nx + max nu) doubles */
  ic_real* work_mat;        /* scratch: (max m) * (max nx + max nu) doubles */
  /* the x_0 problem: minimize 1/2 x'P_0 x + p_0'x  s.t.  H_0 x + h_0 = 0 */
  ic_real *F0, *tau0, *Q0, *L0;   /* QR of H_0' (nx x mh), Q (nx x nx), chol of the rest */
  int *perm0;
  int rank0;
  /* the last factorization's least pivot relative to its own size: Cholesky's d_j / a_jj,
   * a QR's last kept |r_jj| / |r_11| (1: none smaller; near 0: nearly singular) */
  ic_real conditioning;
  int rows_kept;           /* the last factorization's stages that kept their rows' QR */
} ic_lq;

typedef struct {
  ic_real* d;
  int nd, capd;
  int* i;
  int ni, capi;
  int failed;
} ic_arena;

enum {
  IC_QP_SOLVED = 0, IC_QP_MAX_ITER = 1, IC_QP_INFEASIBLE = 2, IC_QP_NOT_CONVEX = 3,
  IC_QP_NOT_FINITE = 4
};
/* what an entry is: bounded below, above, both, or an equality */
#define IC_HAS_LOWER 1
#define IC_HAS_UPPER 2
#define IC_IS_EQUAL 4
#define IC_IS_SOFT 8
/* an active set entry: inactive, at its lower bound, at its upper bound */
#define IC_AT_LOWER 1
#define IC_AT_UPPER 2

typedef struct {
  int nx, nu, nxn, ng, nc;              /* nc = nu + nx + ng entries */
  ic_real *R, *S, *Q, *r, *q, *A, *B, *b;
  ic_real *lb, *ub;                      /* bounds of every entry: u's, x's, the rows' */
  ic_real *D, *C;                        /* the rows: ng x nu, ng x nx (leading dimension ng) */
  /* the solution: primal, the costate of x_k, the multiplier of every entry */
  ic_real *u, *x, *lam, *mu;
  /* the interior point's per-entry state */
  ic_real *y;
  /* each entry's two sides (0: y - lb >= 0, 1: ub - y >= 0): slack t and multiplier z, and for
   * a soft entry its l1 slack s and the multiplier w of s >= 0; their steps; the residual */
  ic_real *t[2], *z[2], *s[2], *w[2], *dt[2], *dz[2], *ds[2], *dw[2], *res[2];
  ic_real *soft;                         /* the l1 weight of a soft entry (0: hard) */
  ic_real *wrk;
  ic_real *du, *dx, *dlam, *dnu, *nu_eq;
  /* the recursion's own R, S, Q, r, q, b: the interior point's, with its barrier terms (an
   * active-set solve points the recursion at the QP's data instead, no copy) */
  ic_real *lq_R, *lq_S, *lq_Q, *lq_r, *lq_q, *lq_b;
  int *kind, *active;
  int *joined;                           /* 1: the entry joined the active set in its last
                                          * update (taken back if that made it inconsistent) */
  int *factored;                         /* 1: the entry is a row of the recursion's last
                                          * factorization (an equality or active) */
} ic_qp_stage;

/* what a QP solve may do: the caller's, kept from solve to solve */
typedef struct {
  int max_iter;            /* the interior point's iterations */
  int max_active_set;      /* the active set's updates from a warm start */
  ic_real tol;
} ic_qp_options;

/* what the last solve did, reset by each */
typedef struct {
  int iterations, active_set_iterations, used_ipm;
  int take_backs;          /* active-set updates taken back as inconsistent (see ic_qp.c) */
  int checks;              /* the solution's own checks run (where nearly singular) */
  int stages_factored;     /* the recursion's stage factorizations: an active-set update
                            * refactors the stages up to its last change alone */
  int rows_kept;           /* stage factorizations that kept their rows' QR (the interior
                            * point's after its first: its rows are the equalities throughout) */
  int verified;            /* the solution is the active set's, its factorization positive
                            * definite: the reduced Hessian's inertia is right */
} ic_qp_stats;

typedef struct {
  int N;
  ic_qp_stage* stages;     /* the stages' dimensions, data, solution and their workspace */
  ic_lq lq;                /* the recursion's workspace */
  ic_qp_options options;
  ic_qp_stats stats;
  int any_soft;            /* some entry is soft (the elastic mode): no active set then */
  int factored;            /* the recursion holds a factorization of this QP's active set
                            * (its rows the stages' `factored` entries) */
} ic_qp;

/* The problem an SQP solves, stage by stage: the glue of an exported controller (or a test)
 * fills these. Each returns 0 on success.
 *   parameters(ctx, k, p, ps)                      stage k's parameters from p
 *   bounds(ctx, k, ps, lbx, ubx, lbu, ubu, lg, ug)
 *   eval(ctx, k, x, u, ps, F, &l, g)               dynamics, cost, constraints
 *   linearize(ctx, k, x, u, ps, qs, F, &l, g)      the same, with their first derivatives in
 *                                                  the QP stage: A, B, r, q, D, C
 *   hessian(ctx, k, x, u, ps, lam, mu_g, sigma, qs)  R, S, Q: the Hessian of the Lagrangian
 *                                                  sigma l + lam'F + mu_g'g (or an
 *                                                  approximation, as the glue chooses)
 *   hessian_gn(...)                                the same, Gauss-Newton (the objective's
 *                                                  own Hessian alone), or NULL: for
 *                                                  options.hessian 2
 *   now()                                          seconds of a monotonic clock; NULL: none
 *   reads(ctx, k, &entries)                        how many entries of ps stage k's
 *                                                  linearization reads, and which; NULL:
 *                                                  all (a hot solve keeps a stage's
 *                                                  linearization where these, x and u are
 *                                                  unchanged) */
typedef struct {
  void* ctx;
  void (*parameters)(void* ctx, int k, const ic_real* p, ic_real* ps);
  int (*bounds)(void* ctx, int k, const ic_real* ps, ic_real* lbx, ic_real* ubx, ic_real* lbu,
                ic_real* ubu, ic_real* lg, ic_real* ug);
  int (*eval)(void* ctx, int k, const ic_real* x, const ic_real* u, const ic_real* ps, ic_real* F,
              ic_real* l, ic_real* g);
  int (*linearize)(void* ctx, int k, const ic_real* x, const ic_real* u, const ic_real* ps,
                   ic_qp_stage* qs, ic_real* F, ic_real* l, ic_real* g);
  int (*hessian)(void* ctx, int k, const ic_real* x, const ic_real* u, const ic_real* ps,
                 const ic_real* lam, const ic_real* mu_g, ic_real sigma, ic_qp_stage* qs);
  int (*hessian_gn)(void* ctx, int k, const ic_real* x, const ic_real* u, const ic_real* ps,
                    const ic_real* lam, const ic_real* mu_g, ic_real sigma, ic_qp_stage* qs);
  ic_real (*now)(void);
  int (*reads)(void* ctx, int k, const int** entries);
} ic_ocp;

#define IC_FILTER_SIZE 32

enum {
  IC_SQP_SOLVED = 0, IC_SQP_MAX_ITER = 1, IC_SQP_NOT_FINITE = 2, IC_SQP_ERROR = 3,
  IC_SQP_INFEASIBLE = 4, IC_SQP_LINE_SEARCH = 5, IC_SQP_TIME = 6, IC_SQP_RTI = 7
};

/* The arrays of an SQP stage with nx, nu, ng, the next stage's nx (nn) and nps parameters:
 * X(name, size) for each, the one list that both the struct's memory (IC_SQP_STAGE_DOUBLES)
 * and ic_sqp_setup are made from. */
#define IC_SQP_STAGE_ARRAYS(X, nx, nu, ng, nn, nps) \
  X(x, nx) X(u, nu) X(ps, nps)           /* the iterate and the stage's parameters */ \
  X(x_try, nx) X(u_try, nu)              /* a line search's trial point */ \
  X(F, nn) X(g, ng) X(F_try, nn) X(g_try, ng)  /* dynamics and rows there */ \
  X(lam, nn)                             /* multiplier of this stage's dynamics */ \
  X(mu, (nx) + (nu) + (ng))              /* of its entries: u, x, rows (CasADi's signs) */ \
  X(lbx, nx) X(ubx, nx) X(lbu, nu) X(ubu, nu) X(lg, ng) X(ug, ng) \
  X(x_good, nx) X(u_good, nu) X(lam_good, nn) X(mu_good, (nx) + (nu) + (ng)) \
  X(dx0, nx) X(du0, nu) X(lam0, nx) X(mu0, (nx) + (nu) + (ng))  /* a kept step */ \
  X(x_ref, nx) X(u_ref, nu) X(lam_ref, nn) X(mu_ref, (nx) + (nu) + (ng)) \
  X(dx_ref, nx) X(du_ref, nu) X(lam_qp_ref, nx) X(mu_qp_ref, (nx) + (nu) + (ng)) \
  X(x_unit, nx) X(u_unit, nu)            /* the physical size of one unit of each entry */ \
  X(x_lin, nx) X(u_lin, nu) X(ps_lin, nps)  /* where the stage was last linearized */

typedef struct {
  ic_real l, l_try;               /* the cost at the iterate, at the trial */
  /* the derivatives in the QP stage (and F, l, g) are those at x_lin, u_lin, ps_lin, with
   * the cost scaled by the SQP's linearized_scale: a hot solve starts where the last one
   * ended, and its stages whose point and parameters did not change keep them */
  int linearized;
#define IC_SQP_STAGE_POINTER(name, size) ic_real* name;
  IC_SQP_STAGE_ARRAYS(IC_SQP_STAGE_POINTER, 0, 0, 0, 0, 0)
#undef IC_SQP_STAGE_POINTER
} ic_sqp_stage;

typedef struct {
  ic_real tol_stationarity, tol_feasibility, tol_complementarity;
  int max_iter;
  ic_real max_time;         /* seconds; 0: no limit */
  int rti;                 /* one QP per solve, no line search */
  int hessian;             /* what the glue's hessian is: 1 exact (regularized where
                            * indefinite), 0 Gauss-Newton; 2: both, hessian_gn for the first
                            * IC_SQP_GN_ITERATIONS iteration(s) of a hot solve, the exact one
                            * after them and in a cold solve */
  int shift;               /* a hot start shifts the trajectory by one stage */
  int print_level;         /* 1: a line per iteration through print */
} ic_sqp_options;

typedef struct {
  int status, iterations, qp_iterations;
  /* how often the globalization's mechanisms acted: feasibility restorations, accepted
   * second-order corrections, watchdogs started, QPs solved l1-elastically */
  int restorations, corrections, watchdogs, elastic;
  ic_real objective, primal, dual, complementarity, regularization;
  ic_real time_derivatives, time_qp, time_globalization;
} ic_sqp_stats;

typedef struct {
  int N, nps;              /* stages, and the size of each stage's parameters */
  ic_ocp ocp;
  ic_sqp_stage* stages;
  ic_qp qp;
  ic_sqp_options options;
  ic_sqp_stats stats;
  ic_real multiplier_max, reg_last, last_alpha;  /* the largest multiplier of this solve */
  ic_real objective_scale;  /* the cost is multiplied by it (its gradient's size at the start) */
  ic_real linearized_scale; /* the scale of the cost in the stages' kept linearizations */
  int have_good, warm_qp, last_qp_status;
  int hot;                 /* this solve started from the last one's solution (warm_qp) */
  int (*print)(const char* format, ...);  /* where print_level sends its lines (or NULL) */
  int elastic;             /* the last step's QP was solved in the elastic mode */
  int residuals_partial;   /* stats' residuals stopped at the first stage past the primal
                            * tolerance (dual and complementarity then unknown, IC_INF) */
  /* the filter of the line search: (infeasibility, objective) pairs no iterate may be worse
   * than in both; the largest infeasibility allowed, and below theta_min the objective may
   * lead (an f-type step) */
  ic_real filter_theta[IC_FILTER_SIZE], filter_phi[IC_FILTER_SIZE], theta_max, theta_min;
  int filter_size;
  /* the watchdog: after `shortened` steps shorter than 1 in a row, full steps are taken for
   * a few iterations (watchdog > 0 counts them), judged against the iterate kept in *_ref */
  int shortened, watchdog;
  ic_real watchdog_theta, watchdog_phi, watchdog_slope;
  char mark;               /* how the last step was taken, for print_level 1 */
} ic_sqp;

/* ---- the memory of ic_sqp_setup, per stage and once: each stage's arrays are one X-macro
 * list (X(name, size), in the order the setup cuts them) that both the setup and the sizes
 * below are made from, so that the two cannot disagree (tests/c/runtime/memory_check.c
 * checks them all the same) ---- */
#define IC_M1(n) ((n) > 0 ? (n) : 1)
/* the recursion's stage with nx_, nu_, the next stage's nx (nn_), ld_ rows of room for its
 * own rows, ne_ of them at most; B is not in it: it follows A, in A's array */
#define IC_LQ_STAGE_ARRAYS(X, nx_, nu_, nn_, ld_, ne_) \
  X(R, (nu_) * (nu_)) X(S, (nu_) * (nx_)) X(Q, (nx_) * (nx_)) X(A, (nn_) * ((nx_) + (nu_))) \
  X(r, nu_) X(q, nx_) X(b, nn_)                          /* the stage's data */ \
  X(Eu, (ld_) * (nu_)) X(Ex, (ld_) * (nx_)) X(e, ne_)    /* its own rows */ \
  X(Quu, (nu_) * (nu_)) X(Qux, (nu_) * (nx_)) X(K, (nu_) * (nx_)) X(P, (nx_) * (nx_)) \
  X(Lyy, (nu_) * (nu_)) X(Fu, (nu_) * ((ne_) + (nn_))) X(tau, (nu_) + 1) X(Qh, (nu_) * (nu_)) \
  X(X12, (nu_) * ((ne_) + (nn_))) X(G, (nu_) * (nx_)) X(H, (nx_) * (nx_)) \
  X(C3, (nx_) * ((ne_) + (nn_))) \
  X(k, nu_) X(p, nx_) X(h, nx_) X(qu, nu_) X(g, (ne_) + (nn_)) X(hfull, (ne_) + (nn_)) \
  X(u, nu_) X(x, nx_) X(lam, nx_) X(mu, ne_) X(nu_h, nx_)
#define IC_LQ_STAGE_INT_ARRAYS(X, nx_, nu_, nn_, ld_, ne_) \
  X(perm, (ne_) + (nn_)) X(perm_h, (ne_) + (nn_))
/* the QP's stage with nx_, nu_, ng_ rows, the next stage's nx (nn_), nc_ = nu_ + nx_ + ng_
 * entries; B follows A in A's array; each entry's two sides' arrays ([0], [1]) are listed as
 * pairs (Y2: name, side, size) */
#define IC_QP_STAGE_ARRAYS(X, Y2, nx_, nu_, ng_, nn_, nc_) \
  X(R, (nu_) * (nu_)) X(S, (nu_) * (nx_)) X(Q, (nx_) * (nx_)) X(r, nu_) X(q, nx_) \
  X(A, (nn_) * ((nx_) + (nu_))) X(b, nn_) X(lb, nc_) X(ub, nc_) X(D, (ng_) * (nu_)) \
  X(C, (ng_) * (nx_)) X(u, nu_) X(x, nx_) X(lam, nx_) X(mu, nc_) X(y, nc_) \
  Y2(t, 0, nc_) Y2(z, 0, nc_) Y2(s, 0, nc_) Y2(w, 0, nc_) Y2(dt, 0, nc_) Y2(dz, 0, nc_) \
  Y2(ds, 0, nc_) Y2(dw, 0, nc_) Y2(res, 0, nc_) \
  Y2(t, 1, nc_) Y2(z, 1, nc_) Y2(s, 1, nc_) Y2(w, 1, nc_) Y2(dt, 1, nc_) Y2(dz, 1, nc_) \
  Y2(ds, 1, nc_) Y2(dw, 1, nc_) Y2(res, 1, nc_) \
  X(soft, nc_) X(wrk, 2 * (nc_) + (nu_) + (nx_)) X(du, nu_) X(dx, nx_) X(dlam, nx_) \
  X(dnu, nc_) X(nu_eq, nc_)
#define IC_QP_STAGE_INT_ARRAYS(X, nx_, nu_, ng_, nn_, nc_) X(kind, nc_) X(active, nc_) \
  X(joined, nc_) X(factored, nc_)
#define IC_STAGE_SIZE(name, size) + IC_M1(size)
#define IC_STAGE_SIZE2(name, side, size) + IC_M1(size)
/* a stage with nx, nu, ng, the next stage's nx (nn), nps stage parameters, and L the most
 * entries (nu + nx + ng) of any stage (the recursion's room for rows) */
#define IC_LQ_STAGE_DOUBLES(nx, nu, nn, L) \
  (0 IC_LQ_STAGE_ARRAYS(IC_STAGE_SIZE, nx, nu, nn, L, L))
#define IC_LQ_STAGE_INTS(nx, nu, nn, L) (0 IC_LQ_STAGE_INT_ARRAYS(IC_STAGE_SIZE, nx, nu, nn, L, L))
#define IC_QP_STAGE_DOUBLES(nx, nu, ng, nn) \
  (0 IC_QP_STAGE_ARRAYS(IC_STAGE_SIZE, IC_STAGE_SIZE2, nx, nu, ng, nn, (nu) + (nx) + (ng)))
#define IC_QP_STAGE_INTS(nx, nu, ng, nn) \
  (0 IC_QP_STAGE_INT_ARRAYS(IC_STAGE_SIZE, nx, nu, ng, nn, (nu) + (nx) + (ng)))
#define IC_SQP_STAGE_SIZE(name, size) + IC_M1(size)
#define IC_SQP_STAGE_DOUBLES(nx, nu, ng, nn, nps) \
  (0 IC_SQP_STAGE_ARRAYS(IC_SQP_STAGE_SIZE, nx, nu, ng, nn, nps))
#define IC_STAGE_DOUBLES(nx, nu, ng, nn, nps, L) \
  (IC_LQ_STAGE_DOUBLES(nx, nu, nn, L) + IC_QP_STAGE_DOUBLES(nx, nu, ng, nn) + \
   IC_SQP_STAGE_DOUBLES(nx, nu, ng, nn, nps))
#define IC_STAGE_INTS(nx, nu, ng, nn, L) \
  (IC_LQ_STAGE_INTS(nx, nu, nn, L) + IC_QP_STAGE_INTS(nx, nu, ng, nn))
/* once: the recursion's scratch and the x_0 problem, for the largest nx, nu and L */
#define IC_GLOBAL_DOUBLES(nx, nu, L) \
  (IC_M1(6 * ((L) + 2 * (nx) + (nu)) * ((nx) + (nu) + 2) + 64) + \
   IC_M1(((L) + (nx) + 1) * ((nx) + (nu) + 1)) + IC_M1((nx) * (nx)) * 3 + IC_M1((nx) + 1))
#define IC_GLOBAL_INTS(nx, nu, L) (IC_M1(nx))

#endif /* IMPACTC_RUNTIME_H */
