/* impactc's SQP on a hand-written toy OCP, through the callbacks of an ic_ocp (no CasADi):
 * every status and the globalization's mechanisms, each scenario named on the command line.
 *
 *   x_{k+1} = x_k + h (a sin x_k + u_k),   |u_k| <= umax,   x_0 = x0
 *   minimize sum_k 1/2 (x_k - xr)^2 + 1/2 r u_k^2  +  1/2 wN (x_N - xr)^2
 *   and at k = N a row: x_N = xN (equality), or x_N^3 = 1 (its linearization at 0 has no
 *   solution), or none
 *
 * Prints "status S iterations I restorations R corrections C watchdogs W elastic E objective F
 * xN X", or "setup failed". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "impactc_dense.c"
#include "impactc_riccati.c"
#include "impactc_qp.c"
#include "impactc_sqp.c"

#define N 20

typedef struct {
  double h, a, r, wN, xr, x0, umax, xN;
  int row;        /* 0: none, 1: x_N = xN, 2: x_N^3 = 1 */
  int lie;        /* eval's cost says every step away from u = 0 costs (a failed line search) */
  int nan_after;  /* evaluations after which eval returns NaN (0: never) */
  int evals;
  double clock, tick;  /* a clock that advances by tick at each reading */
  int exact_calls, gn_calls;  /* stage Hessians evaluated, exact and Gauss-Newton */
  int lin_calls;              /* stage linearizations evaluated */
} toy;

static toy T;

static double toy_now(void) {
  T.clock += T.tick;
  return T.clock;
}

/* ps[0] shifts the reference; ps[1] is read by nothing */
static void toy_parameters(void* ctx, int k, const double* p, double* ps) {
  (void)ctx; (void)k;
  ps[0] = p[0];
  ps[1] = p[1];
}

static int toy_reads(void* ctx, int k, const int** entries) {
  static const int read[1] = {0};
  (void)ctx; (void)k;
  *entries = read;
  return 1;
}

static int toy_bounds(void* ctx, int k, const double* ps, double* lbx, double* ubx,
                      double* lbu, double* ubu, double* lg, double* ug) {
  (void)ctx; (void)ps;
  lbx[0] = k == 0 ? T.x0 : -HUGE_VAL;
  ubx[0] = k == 0 ? T.x0 : HUGE_VAL;
  if (k < N) {
    lbu[0] = -T.umax;
    ubu[0] = T.umax;
  }
  if (k == N && T.row) {
    lg[0] = ug[0] = T.row == 1 ? T.xN : 1.0;
  }
  return 0;
}

static double toy_cost(int k, const double* x, const double* u, const double* ps) {
  double e = x[0] - T.xr - ps[0];
  return k < N ? 0.5 * e * e + 0.5 * T.r * u[0] * u[0] : 0.5 * T.wN * e * e;
}

static double toy_row(const double* x) {
  return T.row == 1 ? x[0] : x[0] * x[0] * x[0];
}

static int toy_eval(void* ctx, int k, const double* x, const double* u, const double* ps,
                    double* F, double* l, double* g) {
  (void)ctx;
  ++T.evals;
  *l = toy_cost(k, x, u, ps);
  if (T.lie && k < N) *l += 1e3 * fabs(u[0]);
  if (k < N) F[0] = x[0] + T.h * (T.a * sin(x[0]) + u[0]);
  if (k == N && T.row) g[0] = toy_row(x);
  if (T.nan_after && T.evals > T.nan_after) *l = 0.0 / (T.evals > 0 ? 0.0 : 1.0);
  return 0;
}

static int toy_linearize(void* ctx, int k, const double* x, const double* u, const double* ps,
                         ic_qp_stage* qs, double* F, double* l, double* g) {
  double e = x[0] - T.xr - ps[0];
  ++T.lin_calls;
  toy_eval(ctx, k, x, u, ps, F, l, g);
  if (T.lie && k < N) *l -= 1e3 * fabs(u[0]);  /* the derivatives know nothing of it */
  qs->q[0] = k < N ? e : T.wN * e;
  if (k < N) {
    qs->r[0] = T.r * u[0];
    qs->A[0] = 1.0 + T.h * T.a * cos(x[0]);
    qs->B[0] = T.h;
  }
  if (k == N && T.row) qs->C[0] = T.row == 1 ? 1.0 : 3.0 * x[0] * x[0];
  return 0;
}

static int toy_hessian(void* ctx, int k, const double* x, const double* u, const double* ps,
                       const double* lam, const double* mu_g, double sigma, ic_qp_stage* qs) {
  (void)ctx; (void)u; (void)ps;
  ++T.exact_calls;
  qs->Q[0] = sigma * (k < N ? 1.0 : T.wN);
  if (k < N) {
    qs->Q[0] += lam[0] * -T.h * T.a * sin(x[0]);
    qs->R[0] = sigma * T.r;
    qs->S[0] = 0.0;
  }
  if (k == N && T.row == 2) qs->Q[0] += mu_g[0] * 6.0 * x[0];
  return 0;
}

/* the cost's Hessian alone: the dynamics' and the row's curvature dropped */
static int toy_hessian_gn(void* ctx, int k, const double* x, const double* u, const double* ps,
                          const double* lam, const double* mu_g, double sigma, ic_qp_stage* qs) {
  (void)ctx; (void)x; (void)u; (void)ps; (void)lam; (void)mu_g;
  ++T.gn_calls;
  qs->Q[0] = sigma * (k < N ? 1.0 : T.wN);
  if (k < N) {
    qs->R[0] = sigma * T.r;
    qs->S[0] = 0.0;
  }
  return 0;
}

/* The auto Hessian: a cold solve from x0 = 0, then a hot one from x0 = x0_hot (the last
 * solution and its multipliers kept): which Hessians each evaluated, and the hot solve's
 * result (to be compared with an exact cold solve from x0_hot) */
static void auto_scenario(ic_sqp* sqp, double x0_hot) {
  double p[2] = {0.0, 0.0};
  int status;
  sqp->options.hessian = 2;
  sqp->ocp.hessian_gn = toy_hessian_gn;
  status = ic_sqp_solve(sqp, p);
  printf("cold status %d iterations %d exact %d gn %d\n", status, sqp->stats.iterations,
         T.exact_calls, T.gn_calls);
  T.exact_calls = T.gn_calls = 0;
  T.x0 = x0_hot;
  status = ic_sqp_solve(sqp, p);
  printf("hot status %d iterations %d exact %d gn %d objective %.17g\n", status,
         sqp->stats.iterations, T.exact_calls, T.gn_calls, sqp->stats.objective);
}

/* A hot solve keeps the linearization of every stage whose point and read parameters did
 * not change: linearizations evaluated by a cold solve, then by hot ones with nothing
 * changed, an unread parameter changed, a read one changed, and x_0 moved */
static void kept_scenario(ic_sqp* sqp) {
  double p[2] = {0.0, 0.0};
  const char* names[5] = {"cold", "same", "unread", "read", "moved"};
  int i, status;
  sqp->ocp.reads = toy_reads;
  for (i = 0; i < 5; ++i) {
    if (i == 2) p[1] = 5.0;
    if (i == 3) p[0] = 0.2;
    if (i == 4) T.x0 = 0.1;
    T.lin_calls = 0;
    status = ic_sqp_solve(sqp, p);
    printf("%s status %d iterations %d lin %d objective %.17g\n", names[i], status,
           sqp->stats.iterations, T.lin_calls, sqp->stats.objective);
  }
}

static void defaults(void) {
  memset(&T, 0, sizeof(T));
  T.h = 0.1;
  T.a = 1.0;
  T.r = 0.1;
  T.wN = 10.0;
  T.xr = 1.0;
  T.x0 = 0.0;
  T.umax = 2.0;
  T.tick = 1e-6;
}

int main(int argc, char** argv) {
  static int nx[N + 1], nu[N + 1], ng[N + 1];
  static ic_sqp_stage s[N + 1];
  static ic_qp_stage q[N + 1];
  static ic_lq_stage l[N + 1];
  static double memory[400000];
  static int imemory[40000];
  const char* scenario = argc > 1 ? argv[1] : "solve";
  ic_sqp sqp;
  ic_arena a;
  double p[2] = {0.0, 0.0};
  int k, status;
  defaults();
  if (!strcmp(scenario, "infeasible")) T.row = 1, T.xN = 5.0, T.umax = 0.1;
  if (!strcmp(scenario, "first_qp_infeasible")) T.row = 2;
  if (!strcmp(scenario, "terminal")) T.row = 1, T.xN = 1.5;
  if (!strcmp(scenario, "line_search")) T.lie = 1, T.x0 = 0.5;
  if (!strcmp(scenario, "nan")) T.nan_after = 3 * (N + 1);
  if (!strcmp(scenario, "unstable")) T.a = 8.0, T.x0 = 0.1, T.xr = 0.0, T.row = 1, T.xN = 0.0;
  if (!strcmp(scenario, "runaway")) T.a = 12.0, T.x0 = 0.2, T.xr = 0.0, T.row = 1, T.xN = 0.0;
  for (k = 0; k <= N; ++k) {
    nx[k] = 1;
    nu[k] = k < N ? 1 : 0;
    ng[k] = k == N && T.row ? 1 : 0;
  }
  a.d = memory;
  a.capd = (int)(sizeof(memory) / sizeof(memory[0]));
  a.i = imemory;
  a.capi = (int)(sizeof(imemory) / sizeof(imemory[0]));
  a.nd = a.ni = a.failed = 0;
  if (ic_sqp_setup(&sqp, N, nx, nu, ng, 2, s, q, l, &a) != 0) {
    printf("setup failed\n");
    return 1;
  }
  sqp.ocp.ctx = &T;
  sqp.ocp.parameters = toy_parameters;
  sqp.ocp.bounds = toy_bounds;
  sqp.ocp.eval = toy_eval;
  sqp.ocp.linearize = toy_linearize;
  sqp.ocp.hessian = toy_hessian;
  sqp.ocp.now = toy_now;
  sqp.print = argc > 2 ? printf : 0;
  sqp.options.print_level = argc > 2 ? atoi(argv[2]) : 0;
  if (!strcmp(scenario, "max_iter_0")) sqp.options.max_iter = 0;
  if (!strcmp(scenario, "max_iter_1")) sqp.options.max_iter = 1;
  if (!strcmp(scenario, "unstable_max_iter_0")) sqp.options.max_iter = 0;
  if (!strcmp(scenario, "max_time")) sqp.options.max_time = 1e-9, T.tick = 1.0;
  for (k = 0; k <= N; ++k) {
    /* the unstable cases from states far off; the lying one from its own trajectory (it is
     * feasible: only the objective can lead, and every step makes it worse) */
    s[k].x[0] = !strncmp(scenario, "unstable", 8) || !strcmp(scenario, "runaway") ?
                3.0 * (k % 2 ? 1 : -1) : 0.0;
    if (T.lie) s[k].x[0] = k == 0 ? T.x0 : s[k - 1].x[0] + T.h * T.a * sin(s[k - 1].x[0]);
    if (k < N) s[k].u[0] = 0.0;
  }
  ic_sqp_reset_multipliers(&sqp);
  if (!strcmp(scenario, "kept")) {
    kept_scenario(&sqp);
    return 0;
  }
  if (!strncmp(scenario, "auto_", 5)) {  /* auto_X: the hot solve from x0 = X */
    auto_scenario(&sqp, atof(scenario + 5));
    return 0;
  }
  if (!strncmp(scenario, "exact_", 6)) T.x0 = atof(scenario + 6);  /* its reference */
  status = ic_sqp_solve(&sqp, p);
  printf("status %d iterations %d restorations %d corrections %d watchdogs %d elastic %d "
         "objective %.17g xN %.17g primal %.17g dual %.17g comp %.17g\n", status,
         sqp.stats.iterations, sqp.stats.restorations, sqp.stats.corrections,
         sqp.stats.watchdogs, sqp.stats.elastic, sqp.stats.objective, s[N].x[0],
         sqp.stats.primal, sqp.stats.dual, sqp.stats.complementarity);
  return 0;
}
