/* impactc runtime: SQP for the stage-form OCP, over the stage QP solver.
 *
 * The problem comes through the callbacks of an ic_ocp (impactc_runtime.h): the generated glue
 * of an exported controller, or a test's hand-written problem.
 *
 * Globalization: a filter line search (Waechter and Biegler 2006, as Ipopt and FATROP). A trial
 * point is acceptable when no earlier iterate was better in both the infeasibility theta
 * (|gaps|_1 + the violations of the rows and the states' bounds) and the objective, and when it
 * decreases theta or the objective enough; where the iterate is nearly feasible (theta below
 * theta_min) and the step a descent direction, Armijo's condition on the objective decides
 * instead (an f-type step). A rejected full step gets up to four second-order corrections
 * against the Maratos effect. After a few shortened steps in a row a watchdog takes full steps
 * for a few iterations, judged against the iterate it started from, and returns there if they
 * did not pay. Where the line search finds no acceptable step above its smallest length, or
 * the QP has no solution even l1-elastically, a feasibility restoration phase minimizes theta
 * (with a proximity term, as Ipopt's) until the filter accepts a point; a restoration that
 * converges to a point of nonzero infeasibility is the only way to the status "infeasible".
 * Hessians that the QP finds indefinite are regularized by a multiple of the identity, with
 * Ipopt's schedule of increases and decreases (its inertia correction); the objective is
 * scaled by its gradient's size at the start (Ipopt's gradient-based scaling).
 *
 * Convergence is decided on the KKT residuals of the problem as the glue gives it and, where
 * the entries have physical units (x_unit, u_unit), of the problem in those units: a huge
 * multiplier does not make a residual look small (Ipopt's scaling, by the mean multiplier over
 * 100). Only a converged solve is IC_SQP_SOLVED: an iteration or time limit, a failed line
 * search or a non-finite value never is, whatever the residuals say. */

#include "impactc_shared.h"

/* ---- pieces ---- */

IC_STATIC int ic_sqp_relinearize(ic_sqp* sqp);

IC_INLINE int ic_all_finite(int n, const ic_real* v) {
  int i;
  for (i = 0; i < n; ++i) if (!(v[i] - v[i] == 0.0)) return 0;
  return 1;
}

IC_STATIC ic_real ic_sqp_now(const ic_sqp* sqp) {
  return sqp->ocp.now ? sqp->ocp.now() : 0.0;
}

/* The iterate inside its bounds: every step then keeps it there (the bounds are the QP's). */
IC_STATIC void ic_sqp_project(ic_sqp* sqp) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) s->u[i] = fmin(fmax(s->u[i], s->lbu[i]), s->ubu[i]);
    for (i = 0; i < IC_NX(q->nx); ++i) s->x[i] = fmin(fmax(s->x[i], s->lbx[i]), s->ubx[i]);
  }
}

IC_API int ic_sqp_load(ic_sqp* sqp, const ic_real* p) {
  int k;
  const ic_ocp* o = &sqp->ocp;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    o->parameters(o->ctx, k, p, s->ps);
    if (o->bounds(o->ctx, k, s->ps, s->lbx, s->ubx, s->lbu, s->ubu, s->lg, s->ug))
      return IC_SQP_ERROR;
  }
  return IC_SQP_SOLVED;
}

IC_INLINE int ic_same(int n, const ic_real* a, const ic_real* b) {
  int i;
  for (i = 0; i < n; ++i) if (!(a[i] == b[i])) return 0;
  return 1;
}

/* Is stage k's kept linearization that of its iterate, cost scale and the parameters it
 * reads? (Exact equality: a deterministic function gives the same bits again.) */
IC_STATIC int ic_sqp_kept_linearization(const ic_sqp* sqp, int k) {
  const ic_sqp_stage* s = &sqp->stages[k];
  const ic_qp_stage* q = &sqp->qp.stages[k];
  const ic_ocp* o = &sqp->ocp;
  const int* entries;
  int i, n;
  if (!s->linearized || sqp->linearized_scale != sqp->objective_scale ||
      !ic_same(IC_NX(q->nx), s->x, s->x_lin) || !ic_same(q->nu, s->u, s->u_lin))
    return 0;
  if (!o->reads) return ic_same(sqp->nps, s->ps, s->ps_lin);
  n = o->reads(o->ctx, k, &entries);
  for (i = 0; i < n; ++i) if (!(s->ps[entries[i]] == s->ps_lin[entries[i]])) return 0;
  return 1;
}

/* Every stage's linearization is stale (something else wrote the gradients) */
IC_STATIC void ic_sqp_forget_linearizations(ic_sqp* sqp) {
  int k;
  for (k = 0; k <= sqp->N; ++k) sqp->stages[k].linearized = 0;
}

/* Linearize every stage at the iterate: values and first derivatives (the cost scaled); a
 * stage linearized at this very point already keeps what it has */
IC_STATIC int ic_sqp_linearize(ic_sqp* sqp) {
  int k, i;
  ic_real t0 = ic_sqp_now(sqp), sf = sqp->objective_scale;
  const ic_ocp* o = &sqp->ocp;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    if (ic_sqp_kept_linearization(sqp, k)) continue;
    s->linearized = 0;
    if (o->linearize(o->ctx, k, s->x, s->u, s->ps, q, s->F, &s->l, s->g)) return IC_SQP_ERROR;
    s->l *= sf;
    for (i = 0; i < q->nu; ++i) q->r[i] *= sf;
    for (i = 0; i < IC_NX(q->nx); ++i) q->q[i] *= sf;
    ic_copy(IC_NX(q->nx), s->x, s->x_lin);
    ic_copy(q->nu, s->u, s->u_lin);
    ic_copy(sqp->nps, s->ps, s->ps_lin);
    s->linearized = 1;
  }
  sqp->linearized_scale = sf;
  sqp->stats.time_derivatives += ic_sqp_now(sqp) - t0;
  return IC_SQP_SOLVED;
}

/* In the auto mode (options.hessian 2), the first iteration of a hot solve (from the last
 * solution, its multipliers kept) takes the Gauss-Newton Hessian: a warm-started MPC step
 * mostly converges in it, without the exact Hessian's evaluation (a third of the chain's
 * step). A solve that needs more goes on with the exact Hessian's quadratic rate (more
 * Gauss-Newton iterations cost more than they save: the cart pendulum's loop at N 200 took
 * 3.54 SQP iterations a step with 3 of them, 2.54 with 1, 2.04 exact; at N 40 1.41, 1.13 and
 * 1.11); a cold solve (from a guess, far from any solution: Gauss-Newton's first
 * steps there can lead to another local optimum than the exact Hessian's) takes the exact
 * one throughout. */
#define IC_SQP_GN_ITERATIONS 1

/* The Hessian of every stage at the iterate, with the current multipliers */
IC_STATIC int ic_sqp_hessian(ic_sqp* sqp) {
  int k;
  ic_real t0 = ic_sqp_now(sqp);
  const ic_ocp* o = &sqp->ocp;
  int (*hessian)(void*, int, const ic_real*, const ic_real*, const ic_real*, const ic_real*,
                 const ic_real*, ic_real, ic_qp_stage*) = o->hessian;
  /* the iteration count is the step's own (1 for the first) */
  if (sqp->options.hessian == 2 && o->hessian_gn && sqp->hot &&
      sqp->stats.iterations <= IC_SQP_GN_ITERATIONS)
    hessian = o->hessian_gn;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    if (hessian(o->ctx, k, s->x, s->u, s->ps, s->lam, s->mu + q->nu + IC_NX(q->nx),
                sqp->objective_scale, q))
      return IC_SQP_ERROR;
  }
  sqp->stats.time_derivatives += ic_sqp_now(sqp) - t0;
  return IC_SQP_SOLVED;
}

/* The QP of the step: bounds and rows relative to the iterate, the dynamics' gaps */
IC_STATIC void ic_sqp_qp_vectors(ic_sqp* sqp) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) {
      q->lb[i] = s->lbu[i] - s->u[i];
      q->ub[i] = s->ubu[i] - s->u[i];
      if (s->lbu[i] == s->ubu[i]) q->lb[i] = q->ub[i];  /* an equality stays one */
    }
    for (i = 0; i < IC_NX(q->nx); ++i) {
      q->lb[q->nu + i] = s->lbx[i] - s->x[i];
      q->ub[q->nu + i] = s->ubx[i] - s->x[i];
      if (s->lbx[i] == s->ubx[i]) q->lb[q->nu + i] = q->ub[q->nu + i];
    }
    for (i = 0; i < q->ng; ++i) {
      q->lb[q->nu + IC_NX(q->nx) + i] = s->lg[i] - s->g[i];
      q->ub[q->nu + IC_NX(q->nx) + i] = s->ug[i] - s->g[i];
      if (s->lg[i] == s->ug[i]) q->lb[q->nu + IC_NX(q->nx) + i] = q->ub[q->nu + IC_NX(q->nx) + i];
    }
    if (k < sqp->N) {
      const ic_sqp_stage* n = &sqp->stages[k + 1];
      for (i = 0; i < q->nxn; ++i) q->b[i] = s->F[i] - n->x[i];
    }
  }
}

/* a nonnegative distance to a bound, 0 within the bound's rounding */
IC_INLINE ic_real ic_gap(ic_real distance, ic_real bound) {
  return distance > 2 * IC_EPS * (1.0 + fabs(bound)) ? distance : 0.0;
}

/* the violation of a value against its bounds */
IC_INLINE ic_real ic_violation(ic_real v, ic_real lo, ic_real hi) {
  return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
}

/* an entry's value, bounds and physical unit: c < nu a control, then the states, then rows */
IC_STATIC void ic_sqp_entry(const ic_sqp_stage* s, const ic_qp_stage* q, int c, ic_real* v,
                            ic_real* lo, ic_real* hi, ic_real* unit) {
  if (c < q->nu) {
    *v = s->u[c], *lo = s->lbu[c], *hi = s->ubu[c], *unit = s->u_unit[c];
  } else if (c < q->nu + IC_NX(q->nx)) {
    c -= q->nu;
    *v = s->x[c], *lo = s->lbx[c], *hi = s->ubx[c], *unit = s->x_unit[c];
  } else {
    c -= q->nu + IC_NX(q->nx);
    *v = s->g[c], *lo = s->lg[c], *hi = s->ug[c], *unit = 1.0;
  }
}

/* KKT residuals at the iterate, from the linearization (its gradients and Jacobians) and the
 * current multipliers, of the problem in the solver's variables and in physical units (each
 * entry times its unit; a multiplier divided by it), each scaled as Ipopt scales them: the
 * stationarity by the mean multiplier over 100 (at least 1). The worse of the two counts. The
 * objective's scaling is undone: the residuals are of the problem as the glue gives it. */
IC_STATIC void ic_sqp_residuals_of(ic_sqp* sqp, int whole) {
  int k, i, j, n_mult = 0;
  ic_real primal = 0.0, comp = 0.0, dual = 0.0, dual_unit = 0.0, mult = 0.0, mult_unit = 0.0;
  ic_real sf = sqp->objective_scale, s_d, s_d_unit;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_real* gu = q->wrk;          /* the stationarity residual, u then x */
    ic_real* gx = q->wrk + q->nu;
    ic_copy(q->nu, q->r, gu);
    ic_copy(IC_NX(q->nx), q->q, gx);
    if (k < sqp->N) {
      const ic_sqp_stage* n = &sqp->stages[k + 1];
      ic_gemv_t(q->nxn, q->nu, 1.0, q->B, q->nxn, s->lam, 1.0, gu);
      ic_gemv_t(q->nxn, IC_NX(q->nx), 1.0, q->A, q->nxn, s->lam, 1.0, gx);
      for (i = 0; i < q->nxn; ++i, ++n_mult) {
        ic_real gap = fabs(s->F[i] - n->x[i]);
        primal = ic_max(primal, ic_max(gap, gap * n->x_unit[i]));
        mult += fabs(s->lam[i]);
        mult_unit += fabs(s->lam[i]) / n->x_unit[i];
      }
    }
    if (k > 0) {
      const ic_sqp_stage* prev = &sqp->stages[k - 1];
      for (i = 0; i < IC_NX(q->nx); ++i) gx[i] -= prev->lam[i];
    }
    for (i = 0; i < q->nu; ++i) gu[i] += s->mu[i];
    for (i = 0; i < IC_NX(q->nx); ++i) gx[i] += s->mu[q->nu + i];
    for (j = 0; j < q->ng; ++j) {
      ic_real mj = s->mu[q->nu + IC_NX(q->nx) + j];
      for (i = 0; i < q->nu; ++i) gu[i] += q->D[j + i * q->ng] * mj;
      for (i = 0; i < IC_NX(q->nx); ++i) gx[i] += q->C[j + i * q->ng] * mj;
    }
    for (i = 0; i < q->nu; ++i) {
      dual = ic_max(dual, fabs(gu[i]));
      dual_unit = ic_max(dual_unit, fabs(gu[i]) / s->u_unit[i]);
    }
    for (i = 0; i < IC_NX(q->nx); ++i) {
      dual = ic_max(dual, fabs(gx[i]));
      dual_unit = ic_max(dual_unit, fabs(gx[i]) / s->x_unit[i]);
    }
    /* feasibility, and complementarity: a multiplier times the distance to the bound it
     * pushes against (the same in either units) */
    for (i = 0; i < q->nc; ++i, ++n_mult) {
      ic_real m = s->mu[i], v, lo, hi, unit, violation;
      ic_sqp_entry(s, q, i, &v, &lo, &hi, &unit);
      violation = ic_violation(v, lo, hi);
      primal = ic_max(primal, ic_max(violation, violation * unit));
      mult += fabs(m);
      mult_unit += fabs(m) / unit;
      /* a distance below the bound's own rounding (an iterate on its bound, up to the last
       * bit) is none: with a large multiplier it would otherwise stall the test */
      if (m > 0) comp = ic_max(comp, hi < IC_INF ? m * ic_gap(hi - v, hi) : m);
      if (m < 0) comp = ic_max(comp, lo > -IC_INF ? -m * ic_gap(v - lo, lo) : -m);
    }
    if (!whole && !(primal <= sqp->options.tol_feasibility)) {
      /* not converged whatever the rest: the start of a hot solve, its new x_current in
       * stage 0's bounds, learns it at the first stage (the motor's residual test was
       * 11 % of its instructions, half of them there) */
      sqp->residuals_partial = 1;
      sqp->stats.primal = primal;
      sqp->stats.dual = sqp->stats.complementarity = IC_INF;
      return;
    }
  }
  sqp->residuals_partial = 0;
  /* the multipliers and the stationarity in the objective's own scale */
  s_d = ic_max(100.0, n_mult ? mult / sf / n_mult : 0.0) / 100.0;
  s_d_unit = ic_max(100.0, n_mult ? mult_unit / sf / n_mult : 0.0) / 100.0;
  sqp->stats.primal = primal;
  sqp->stats.dual = ic_max(dual / sf / s_d, dual_unit / sf / s_d_unit);
  sqp->stats.complementarity = comp / sf / s_d;
}

IC_STATIC void ic_sqp_residuals(ic_sqp* sqp) {
  ic_sqp_residuals_of(sqp, 1);
}

/* At a solve's start, as far as the convergence test needs them (all of them where a line
 * per iteration prints them): a hot solve's new x_current fails it at the first stage. The
 * iterate and its multipliers then stay as they are until the next residuals or the end of
 * the solve, which completes them (ic_sqp_complete_residuals). */
IC_STATIC void ic_sqp_start_residuals(ic_sqp* sqp) {
  ic_sqp_residuals_of(sqp, sqp->options.print_level > 0);
}

/* All of them, where the start's stopped early */
IC_STATIC void ic_sqp_complete_residuals(ic_sqp* sqp) {
  if (sqp->residuals_partial) ic_sqp_residuals_of(sqp, 1);
}

IC_API int ic_sqp_converged(const ic_sqp* sqp) {
  const ic_sqp_stats* st = &sqp->stats;
  return st->primal <= sqp->options.tol_feasibility &&
         st->dual <= sqp->options.tol_stationarity &&
         st->complementarity <= sqp->options.tol_complementarity;
}

/* print_level 3: the QP in the input format of tests/c/runtime/qp_check.c, for debugging */
IC_STATIC void ic_qp_dump(const ic_qp* qp, int (*print)(const char* format, ...)) {
  int k, i;
  print("QPDUMP %d\n", qp->N);
  for (k = 0; k <= qp->N; ++k) print("%d ", IC_NX(qp->stages[k].nx));
  for (k = 0; k <= qp->N; ++k) print("%d ", qp->stages[k].nu);
  for (k = 0; k <= qp->N; ++k) print("%d ", qp->stages[k].ng);
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    const ic_real* parts[12];
    int sizes[12], p;
    parts[0] = s->R; sizes[0] = s->nu * s->nu;
    parts[1] = s->S; sizes[1] = s->nu * IC_NX(s->nx);
    parts[2] = s->Q; sizes[2] = IC_NX(s->nx) * IC_NX(s->nx);
    parts[3] = s->r; sizes[3] = s->nu;
    parts[4] = s->q; sizes[4] = IC_NX(s->nx);
    parts[5] = s->A; sizes[5] = k < qp->N ? s->nxn * IC_NX(s->nx) : 0;
    parts[6] = s->B; sizes[6] = k < qp->N ? s->nxn * s->nu : 0;
    parts[7] = s->b; sizes[7] = k < qp->N ? s->nxn : 0;
    parts[8] = s->lb; sizes[8] = s->nc;
    parts[9] = s->ub; sizes[9] = s->nc;
    parts[10] = s->D; sizes[10] = s->ng * s->nu;
    parts[11] = s->C; sizes[11] = s->ng * IC_NX(s->nx);
    for (p = 0; p < 12; ++p) {
      for (i = 0; i < sizes[p]; ++i) print("%.17g ", parts[p][i]);
    }
  }
  print("\nQPEND\n");
}

/* The step's curvature d'Hd (H as the QP has it, regularization included), and the same with
 * H's diagonal magnitudes alone: a size of the curvature that any scaling of the variables
 * keeps. */
IC_STATIC ic_real ic_sqp_curvature(const ic_sqp* sqp, ic_real* diagonal) {
  int k, i;
  ic_real c = 0.0;
  *diagonal = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_real* t = sqp->qp.stages[k].wrk;  /* [R S; S' Q] [du; dx] */
    ic_gemv_n(q->nu, q->nu, 1.0, q->R, q->nu, q->u, 0.0, t);
    ic_gemv_n(q->nu, IC_NX(q->nx), 1.0, q->S, q->nu, q->x, 1.0, t);
    ic_gemv_t(q->nu, IC_NX(q->nx), 1.0, q->S, q->nu, q->u, 0.0, t + q->nu);
    ic_gemv_n(IC_NX(q->nx), IC_NX(q->nx), 1.0, q->Q, IC_NX(q->nx), q->x, 1.0, t + q->nu);
    c += ic_dot(q->nu, q->u, t) + ic_dot(IC_NX(q->nx), q->x, t + q->nu);
    for (i = 0; i < q->nu; ++i) *diagonal += fabs(q->R[i + i * q->nu]) * q->u[i] * q->u[i];
    for (i = 0; i < IC_NX(q->nx); ++i)
      *diagonal += fabs(q->Q[i + i * IC_NX(q->nx)]) * q->x[i] * q->x[i];
  }
  return c;
}

/* The elastic mode: every entry but u's bounds and x_0's equalities soft, with weight (or
 * hard again with weight 0). */
IC_STATIC void ic_sqp_elastic(ic_sqp* sqp, ic_real weight) {
  int k, c;
  for (k = 0; k <= sqp->N; ++k) {
    ic_qp_stage* q = &sqp->qp.stages[k];
    for (c = 0; c < q->nc; ++c) {
      int pinned = k == 0 && c < q->nu + IC_NX(q->nx) && q->lb[c] == q->ub[c];
      q->soft[c] = c < q->nu || pinned ? 0.0 : weight;
    }
  }
}

/* H += delta I on every stage */
IC_STATIC void ic_sqp_shift_hessian(ic_sqp* sqp, ic_real delta) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) q->R[i + i * q->nu] += delta;
    for (i = 0; i < IC_NX(q->nx); ++i) q->Q[i + i * IC_NX(q->nx)] += delta;
  }
}

/* the inertia correction's schedule (Ipopt's): the first shift, the factors up and down */
#define IC_REG_FIRST 1e-4
#define IC_REG_UP_FIRST 100.0
#define IC_REG_UP 8.0
#define IC_REG_DOWN (1.0 / 3.0)
#define IC_REG_MIN 1e-20
#define IC_REG_MAX 1e20

/* The step's QP, its Hessian regularized by a multiple of the identity while the QP finds it
 * not convex on the constraints' null space; where the solution was not verified by the
 * active set (an interior point's, whose barrier can hide negative curvature), also while the
 * step has clearly negative curvature. A QP with no solution is solved again l1-elastically,
 * with a weight above the multipliers seen so far. */
IC_STATIC int ic_sqp_step_qp(ic_sqp* sqp) {
  int status, elastic = 0;
  ic_real t0 = ic_sqp_now(sqp), reg = 0.0;
  for (;;) {
    ic_real diagonal, curvature;
    if (sqp->options.print_level > 2 && sqp->print) ic_qp_dump(&sqp->qp, sqp->print);
    status = ic_qp_solve(&sqp->qp, sqp->warm_qp);
    sqp->stats.qp_iterations += sqp->qp.stats.iterations + sqp->qp.stats.active_set_iterations;
    if (sqp->options.print_level > 1 && sqp->print) {
      sqp->print("     QP %d (reg %.1e%s): interior point %d, active set %d; stationarity %.2e\n",
                 status, reg, sqp->qp.any_soft ? ", elastic" : "", sqp->qp.stats.iterations,
                 sqp->qp.stats.active_set_iterations, ic_qp_stationarity(&sqp->qp));
    }
    if (status == IC_QP_MAX_ITER && !(ic_qp_stationarity(&sqp->qp) <= 64 * IC_SQRT_EPS)) {
      /* no usable step: a QP at the edge of infeasibility, as the elastic mode handles */
      status = IC_QP_INFEASIBLE;
    }
    if (status == IC_QP_SOLVED || status == IC_QP_MAX_ITER) {
      curvature = ic_sqp_curvature(sqp, &diagonal);
      if (sqp->qp.stats.verified || sqp->options.rti) break;
      if (curvature >= -4 * IC_EPS23 * diagonal) break;
    } else if (status == IC_QP_INFEASIBLE && !elastic) {
      elastic = 1;
      ++sqp->stats.elastic;
      ic_sqp_elastic(sqp, ic_max(1e3, 10.0 * sqp->multiplier_max));
      continue;
    } else if (status != IC_QP_NOT_CONVEX) {
      break;
    }
    {
      ic_real next = reg > 0.0 ? (sqp->reg_last > 0.0 ? IC_REG_UP : IC_REG_UP_FIRST) * reg :
                    sqp->reg_last > 0.0 ? ic_max(IC_REG_MIN, IC_REG_DOWN * sqp->reg_last) :
                    IC_REG_FIRST;
      if (next > IC_REG_MAX) {
        status = IC_QP_NOT_CONVEX;
        break;
      }
      ic_sqp_shift_hessian(sqp, next - reg);
      reg = next;
    }
  }
  if (elastic) ic_sqp_elastic(sqp, 0.0);
  sqp->elastic = elastic;
  if (status == IC_QP_SOLVED || status == IC_QP_MAX_ITER) sqp->reg_last = reg;
  sqp->stats.regularization = reg;
  sqp->stats.time_qp += ic_sqp_now(sqp) - t0;
  sqp->last_qp_status = status;
  if (status == IC_QP_SOLVED || status == IC_QP_MAX_ITER) sqp->warm_qp = 1;
  return status;
}

/* the infeasibility theta = |gaps|_1 + the rows' and the states' bounds' violations, and the
 * (scaled) objective *cost, at the iterate or at the trial */
IC_STATIC ic_real ic_sqp_infeasibility(const ic_sqp* sqp, int trial, ic_real* cost) {
  int k, i;
  ic_real f = 0.0, theta = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_real* F = trial ? s->F_try : s->F;
    const ic_real* g = trial ? s->g_try : s->g;
    const ic_real* x = trial ? s->x_try : s->x;
    f += trial ? s->l_try : s->l;
    if (k < sqp->N) {
      const ic_real* xn = trial ? sqp->stages[k + 1].x_try : sqp->stages[k + 1].x;
      for (i = 0; i < q->nxn; ++i) theta += fabs(F[i] - xn[i]);
    }
    for (i = 0; i < q->ng; ++i) theta += ic_violation(g[i], s->lg[i], s->ug[i]);
    for (i = 0; i < IC_NX(q->nx); ++i) theta += ic_violation(x[i], s->lbx[i], s->ubx[i]);
  }
  *cost = f;
  return theta;
}

/* the trial point w + alpha d, evaluated */
IC_STATIC int ic_sqp_evaluate_trial(ic_sqp* sqp, ic_real alpha) {
  int k, i;
  const ic_ocp* o = &sqp->ocp;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) s->u_try[i] = s->u[i] + alpha * q->u[i];
    for (i = 0; i < IC_NX(q->nx); ++i) s->x_try[i] = s->x[i] + alpha * q->x[i];
  }
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    if (o->eval(o->ctx, k, s->x_try, s->u_try, s->ps, s->F_try, &s->l_try, s->g_try))
      return IC_SQP_ERROR;
    s->l_try *= sqp->objective_scale;
  }
  return IC_SQP_SOLVED;
}

/* Accept the trial point (a step of length alpha): the multipliers move as far towards the
 * QP's (which are full multipliers, not steps). An elastic QP's are its penalty's weight where
 * an entry was violated, not the problem's: after its step they start again from zero. */
IC_STATIC void ic_sqp_accept(ic_sqp* sqp, ic_real alpha) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(q->nu, s->u_try, s->u);
    ic_copy(IC_NX(q->nx), s->x_try, s->x);
    if (sqp->elastic) {
      ic_fill(q->nxn, 0.0, s->lam);
      ic_fill(q->nc, 0.0, s->mu);
      continue;
    }
    if (k < sqp->N) {
      const ic_real* lam_qp = sqp->qp.stages[k + 1].lam;
      for (i = 0; i < q->nxn; ++i) s->lam[i] += alpha * (lam_qp[i] - s->lam[i]);
    }
    for (i = 0; i < q->nc; ++i) s->mu[i] += alpha * (q->mu[i] - s->mu[i]);
  }
}

/* n values of live into kept (keep = 1), or back from kept (keep = 0) */
IC_INLINE void ic_keep(int n, ic_real* live, ic_real* kept, int keep) {
  if (keep) ic_copy(n, live, kept);
  else ic_copy(n, kept, live);
}

/* The QP's step and multipliers into the stages' keep (keep = 1), or back from it (0) */
IC_STATIC void ic_sqp_keep_step(ic_sqp* sqp, int keep) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_keep(IC_NX(q->nx), q->x, s->dx0, keep);
    ic_keep(q->nu, q->u, s->du0, keep);
    ic_keep(IC_NX(q->nx), q->lam, s->lam0, keep);
    ic_keep(q->nc, q->mu, s->mu0, keep);
  }
}

/* The iterate, its multipliers and the QP's step into the reference (keep = 1: a watchdog's
 * start, a restoration's), or back from it */
IC_STATIC void ic_sqp_keep_reference(ic_sqp* sqp, int keep) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_keep(IC_NX(q->nx), s->x, s->x_ref, keep);
    ic_keep(q->nu, s->u, s->u_ref, keep);
    ic_keep(q->nxn, s->lam, s->lam_ref, keep);
    ic_keep(q->nc, s->mu, s->mu_ref, keep);
    ic_keep(IC_NX(q->nx), q->x, s->dx_ref, keep);
    ic_keep(q->nu, q->u, s->du_ref, keep);
    ic_keep(IC_NX(q->nx), q->lam, s->lam_qp_ref, keep);
    ic_keep(q->nc, q->mu, s->mu_qp_ref, keep);
  }
}

/* A second-order correction (Nocedal and Wright, 18.3): the same QP with the constraints'
 * values at the trial point, c(w + d) - J d, against the Maratos effect (a full step that the
 * merit rejects because of the constraints' curvature, near the solution). The step it
 * corrects is the QP's solution d; the trial's values are in F_try, g_try. */
IC_STATIC int ic_sqp_correction_qp(ic_sqp* sqp) {
  int k, i, status;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_real* Jd = q->wrk;
    if (k < sqp->N) {
      ic_qp_stage* qn = &sqp->qp.stages[k + 1];
      const ic_sqp_stage* n = &sqp->stages[k + 1];
      /* c(w + d) - J d, with c = F - x_next and J d = A dx + B du - dx_next */
      ic_gemv_n(q->nxn, IC_NX(q->nx), 1.0, q->A, q->nxn, q->x, 0.0, Jd);
      ic_gemv_n(q->nxn, q->nu, 1.0, q->B, q->nxn, q->u, 1.0, Jd);
      for (i = 0; i < q->nxn; ++i) q->b[i] = s->F_try[i] - n->x_try[i] - (Jd[i] - qn->x[i]);
    }
    ic_gemv_n(q->ng, IC_NX(q->nx), 1.0, q->C, q->ng, q->x, 0.0, Jd);
    ic_gemv_n(q->ng, q->nu, 1.0, q->D, q->ng, q->u, 1.0, Jd);
    for (i = 0; i < q->ng; ++i) {
      ic_real g = s->g_try[i] - Jd[i];
      q->lb[q->nu + IC_NX(q->nx) + i] = s->lg[i] - g;
      q->ub[q->nu + IC_NX(q->nx) + i] = s->lg[i] == s->ug[i] ? s->lg[i] - g : s->ug[i] - g;
    }
  }
  status = ic_qp_solve(&sqp->qp, 1);
  sqp->stats.qp_iterations += sqp->qp.stats.iterations + sqp->qp.stats.active_set_iterations;
  return status;
}

/* the filter's margins, the switching condition's exponents, the smallest step's factor
 * (Ipopt's defaults); the second-order corrections; the watchdog */
#define IC_GAMMA_THETA 1e-5
#define IC_GAMMA_PHI 1e-5
#define IC_GAMMA_ALPHA 0.05
#define IC_ETA 1e-4
#define IC_S_THETA 1.1
#define IC_S_PHI 2.3
#define IC_DELTA 1.0
#define IC_ALPHA_FLOOR (IC_EPS23 / 32)  /* where alpha_min is 0 (a feasible point): 1e-12 */
#define IC_SOC_MAX 4
#define IC_KAPPA_SOC 0.99
#define IC_WATCHDOG_TRIGGER 3
#define IC_WATCHDOG_TRIALS 5
#define IC_WATCHDOG_GROWTH 1e3

IC_STATIC int ic_sqp_filter_accepts(const ic_sqp* sqp, ic_real theta, ic_real phi) {
  int i;
  if (!(theta == theta && phi == phi) || theta > sqp->theta_max) return 0;
  for (i = 0; i < sqp->filter_size; ++i) {
    if (theta >= sqp->filter_theta[i] && phi >= sqp->filter_phi[i]) return 0;
  }
  return 1;
}

IC_STATIC void ic_sqp_filter_add(ic_sqp* sqp, ic_real theta, ic_real phi) {
  int i, j = 0;
  /* drop the entries the new one dominates, then add it (the oldest goes when full) */
  for (i = 0; i < sqp->filter_size; ++i) {
    if (!(sqp->filter_theta[i] >= theta && sqp->filter_phi[i] >= phi)) {
      sqp->filter_theta[j] = sqp->filter_theta[i];
      sqp->filter_phi[j] = sqp->filter_phi[i];
      ++j;
    }
  }
  if (j == IC_FILTER_SIZE) {
    for (i = 1; i < j; ++i) {
      sqp->filter_theta[i - 1] = sqp->filter_theta[i];
      sqp->filter_phi[i - 1] = sqp->filter_phi[i];
    }
    --j;
  }
  sqp->filter_theta[j] = theta;
  sqp->filter_phi[j] = phi;
  sqp->filter_size = j + 1;
}

/* Is the trial (theta_try, phi_try) a step of length alpha from (theta, phi) with the
 * objective's slope along the step that the filter accepts? *f_type: it was judged by the
 * objective alone (Armijo), so that the filter is not augmented. */
IC_STATIC int ic_sqp_acceptable(const ic_sqp* sqp, ic_real theta, ic_real phi, ic_real slope,
                                ic_real alpha, ic_real theta_try, ic_real phi_try, int* f_type) {
  *f_type = theta <= sqp->theta_min && slope < 0 &&
            alpha * ic_pow(-slope, IC_S_PHI) > IC_DELTA * ic_pow(theta, IC_S_THETA);
  if (!ic_sqp_filter_accepts(sqp, theta_try, phi_try)) return 0;
  if (*f_type) return phi_try <= phi + IC_ETA * alpha * slope;
  if (theta_try <= (1 - IC_GAMMA_THETA) * theta || phi_try <= phi - IC_GAMMA_PHI * theta)
    return 1;
  /* flat: feasible, and nothing left to decrease */
  return theta == 0.0 && theta_try == 0.0 && fabs(phi_try - phi) <= 64 * IC_EPS * (1.0 + fabs(phi));
}

/* the shortest step the line search tries before it calls a restoration (Ipopt's) */
IC_STATIC ic_real ic_sqp_alpha_min(const ic_sqp* sqp, ic_real theta, ic_real slope) {
  ic_real a = IC_GAMMA_THETA;
  if (slope < 0) {
    a = ic_min(a, IC_GAMMA_PHI * theta / -slope);
    if (theta <= sqp->theta_min)
      a = ic_min(a, IC_DELTA * ic_pow(theta, IC_S_THETA) / ic_pow(-slope, IC_S_PHI));
  }
  return IC_GAMMA_ALPHA * a;
}

/* the objective's directional derivative along the QP's step, and the largest multiplier */
IC_STATIC ic_real ic_sqp_slope(ic_sqp* sqp) {
  int k;
  ic_real slope = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    slope += ic_dot(q->nu, q->r, q->u) + ic_dot(IC_NX(q->nx), q->q, q->x);
    if (k < sqp->N) sqp->multiplier_max = ic_max(sqp->multiplier_max,
                                               ic_norm_inf(q->nxn, sqp->qp.stages[k + 1].lam));
    sqp->multiplier_max = ic_max(sqp->multiplier_max, ic_norm_inf(q->nc, q->mu));
  }
  return slope;
}

IC_STATIC void ic_sqp_trace(const ic_sqp* sqp, ic_real alpha, const char* kind, ic_real theta_try,
                            ic_real phi_try, ic_real theta, ic_real phi, ic_real slope, int accept) {
  if (sqp->options.print_level > 1 && sqp->print) {
    sqp->print("     alpha %.3e%s: theta %.6e objective %.10e (at the iterate %.6e %.10e, "
               "slope %.3e) %s\n", alpha, kind, theta_try, phi_try, theta, phi, slope,
               accept ? "accepted" : "rejected");
  }
}

/* Up to IC_SOC_MAX second-order corrections of the rejected full step; 1 if one of them is
 * accepted (its trial is in the stages then), else 0 with the QP's step as it was. */
IC_STATIC int ic_sqp_corrections(ic_sqp* sqp, ic_real theta, ic_real phi, ic_real slope,
                                 ic_real theta_try, int* f_type) {
  int p;
  ic_real previous = theta_try, phi_try;
  ic_sqp_keep_step(sqp, 1);
  for (p = 0; p < IC_SOC_MAX; ++p) {
    int accept;
    if (ic_sqp_correction_qp(sqp) != IC_QP_SOLVED) break;
    if (ic_sqp_evaluate_trial(sqp, 1.0) != IC_SQP_SOLVED) break;
    theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
    accept = ic_sqp_acceptable(sqp, theta, phi, slope, 1.0, theta_try, phi_try, f_type);
    ic_sqp_trace(sqp, 1.0, " corrected", theta_try, phi_try, theta, phi, slope, accept);
    if (accept) return ++sqp->stats.corrections, 1;
    if (!(theta_try <= IC_KAPPA_SOC * previous)) break;
    previous = theta_try;
  }
  ic_sqp_keep_step(sqp, 0);
  ic_sqp_qp_vectors(sqp);
  return 0;
}

/* One accepted step: the filter augmented after an h-type step, the iterate moved */
IC_STATIC void ic_sqp_take(ic_sqp* sqp, ic_real alpha, int f_type, ic_real theta, ic_real phi) {
  if (!f_type) ic_sqp_filter_add(sqp, (1 - IC_GAMMA_THETA) * theta, phi - IC_GAMMA_PHI * theta);
  ic_sqp_accept(sqp, alpha);
  sqp->last_alpha = alpha;
  sqp->shortened = alpha < 1.0 ? sqp->shortened + 1 : 0;
}

/* The filter line search: backtracking from the full step (second-order corrections of a
 * rejected full step first), until a trial is acceptable; IC_SQP_LINE_SEARCH below the
 * shortest step, where a restoration takes over. */
IC_STATIC int ic_sqp_backtrack(ic_sqp* sqp, ic_real theta, ic_real phi, ic_real slope) {
  ic_real alpha = 1.0, alpha_min = ic_sqp_alpha_min(sqp, theta, slope);
  for (;;) {
    ic_real phi_try, theta_try;
    int f_type, accept;
    if (ic_sqp_evaluate_trial(sqp, alpha) != IC_SQP_SOLVED) return IC_SQP_ERROR;
    theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
    accept = ic_sqp_acceptable(sqp, theta, phi, slope, alpha, theta_try, phi_try, &f_type);
    ic_sqp_trace(sqp, alpha, "", theta_try, phi_try, theta, phi, slope, accept);
    if (!accept && alpha == 1.0 && !sqp->elastic && !(theta_try < theta)) {
      accept = ic_sqp_corrections(sqp, theta, phi, slope, theta_try, &f_type);
      if (accept) sqp->mark = 'c';
    }
    if (accept) {
      ic_sqp_take(sqp, alpha, f_type, theta, phi);
      return IC_SQP_SOLVED;
    }
    alpha *= 0.5;
    if (alpha < alpha_min || alpha < IC_ALPHA_FLOOR) return IC_SQP_LINE_SEARCH;
  }
}

/* May the watchdog go to a trial point it does not accept: finite, and its infeasibility
 * within IC_WATCHDOG_GROWTH of where it started? (Full steps through a strongly nonlinear
 * problem can run far away: then the watchdog gives up early.) */
IC_STATIC int ic_sqp_watchdog_may(const ic_sqp* sqp, ic_real theta_try, ic_real phi_try) {
  return theta_try <= IC_WATCHDOG_GROWTH * ic_max(sqp->watchdog_theta, sqp->theta_min) &&
         phi_try - phi_try == 0.0;
}

/* Back to where the watchdog started (its full steps did not pay, or one had no QP step),
 * and a normal line search from there along the step it kept */
IC_STATIC int ic_sqp_watchdog_back(ic_sqp* sqp) {
  int status;
  sqp->watchdog = -1;
  ic_sqp_keep_reference(sqp, 0);
  if ((status = ic_sqp_relinearize(sqp)) != IC_SQP_SOLVED) return status;
  ic_sqp_qp_vectors(sqp);
  sqp->mark = 'W';
  return ic_sqp_backtrack(sqp, sqp->watchdog_theta, sqp->watchdog_phi, sqp->watchdog_slope);
}

/* the full step's trial, evaluated: is it a point the watchdog may start with? */
IC_STATIC int ic_sqp_full_step_finite(ic_sqp* sqp, ic_real theta) {
  ic_real phi_try, theta_try;
  if (ic_sqp_evaluate_trial(sqp, 1.0) != IC_SQP_SOLVED) return 0;
  theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
  return theta_try <= IC_WATCHDOG_GROWTH * ic_max(theta, sqp->theta_min) &&
         phi_try - phi_try == 0.0;
}

/* The line search of an iteration, with the watchdog: after IC_WATCHDOG_TRIGGER shortened
 * steps in a row, the full step is taken unjudged, and so are the next ones up to
 * IC_WATCHDOG_TRIALS, until one is acceptable against the iterate the watchdog started from;
 * if none is, back there, and a normal line search from it. */
IC_STATIC int ic_sqp_line_search(ic_sqp* sqp) {
  int status = IC_SQP_SOLVED;
  ic_real t0 = ic_sqp_now(sqp), phi, theta, slope = ic_sqp_slope(sqp);
  theta = ic_sqp_infeasibility(sqp, 0, &phi);
  sqp->mark = ' ';
  if (sqp->watchdog > 0) {
    ic_real phi_try, theta_try;
    int f_type, accept;
    if (ic_sqp_evaluate_trial(sqp, 1.0) != IC_SQP_SOLVED) return IC_SQP_ERROR;
    theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
    accept = ic_sqp_acceptable(sqp, sqp->watchdog_theta, sqp->watchdog_phi,
                               sqp->watchdog_slope, 1.0, theta_try, phi_try, &f_type);
    ic_sqp_trace(sqp, 1.0, " watchdog", theta_try, phi_try, sqp->watchdog_theta,
                 sqp->watchdog_phi, sqp->watchdog_slope, accept);
    if (accept || (sqp->watchdog < IC_WATCHDOG_TRIALS && ic_sqp_watchdog_may(sqp, theta_try,
                                                                             phi_try))) {
      if (accept) {
        ic_sqp_filter_add(sqp, (1 - IC_GAMMA_THETA) * sqp->watchdog_theta,
                          sqp->watchdog_phi - IC_GAMMA_PHI * sqp->watchdog_theta);
      }
      sqp->watchdog = accept ? 0 : sqp->watchdog + 1;
      sqp->shortened = 0;
      sqp->mark = 'w';
      ic_sqp_accept(sqp, 1.0);
      sqp->last_alpha = 1.0;
    } else {
      status = ic_sqp_watchdog_back(sqp);
    }
  } else if (sqp->watchdog == 0 && sqp->shortened >= IC_WATCHDOG_TRIGGER && !sqp->elastic &&
             ic_sqp_full_step_finite(sqp, theta)) {
    ic_sqp_keep_reference(sqp, 1);
    sqp->watchdog_theta = theta;
    sqp->watchdog_phi = phi;
    sqp->watchdog_slope = slope;
    sqp->watchdog = 1;
    ++sqp->stats.watchdogs;
    sqp->shortened = 0;
    sqp->mark = 'w';
    ic_sqp_accept(sqp, 1.0);
    sqp->last_alpha = 1.0;
  } else {
    status = ic_sqp_backtrack(sqp, theta, phi, slope);
    if (status == IC_SQP_SOLVED && sqp->watchdog < 0) sqp->watchdog = 0;
  }
  sqp->stats.time_globalization += ic_sqp_now(sqp) - t0;
  return status;
}

IC_API void ic_sqp_keep_good(ic_sqp* sqp) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(IC_NX(q->nx), s->x, s->x_good);
    ic_copy(q->nu, s->u, s->u_good);
    ic_copy(q->nxn, s->lam, s->lam_good);
    ic_copy(q->nc, s->mu, s->mu_good);
  }
  sqp->have_good = 1;
}

/* After a failure: back to the last good solution (the caller falls back to its guess when
 * there is none). Returns 1 if there was one. */
IC_API int ic_sqp_recover(ic_sqp* sqp) {
  int k;
  if (!sqp->have_good) return 0;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(IC_NX(q->nx), s->x_good, s->x);
    ic_copy(q->nu, s->u_good, s->u);
    ic_copy(q->nxn, s->lam_good, s->lam);
    ic_copy(q->nc, s->mu_good, s->mu);
  }
  return 1;
}

/* The iterate and multipliers shifted by one stage (a hot start of a closed loop whose sample
 * time is one interval); the last stage keeps its values. */
IC_API void ic_sqp_shift(ic_sqp* sqp) {
  int k;
  for (k = 0; k < sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_sqp_stage* n = &sqp->stages[k + 1];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_qp_stage* qn = &sqp->qp.stages[k + 1];
    if (IC_NX(q->nx) == IC_NX(qn->nx)) ic_copy(IC_NX(q->nx), n->x, s->x);
    if (q->nu == qn->nu) ic_copy(q->nu, n->u, s->u);
    if (q->nxn == qn->nxn && k + 1 < sqp->N) ic_copy(q->nxn, n->lam, s->lam);
    if (q->nc == qn->nc) ic_copy(q->nc, n->mu, s->mu);
  }
}

IC_API void ic_sqp_reset_multipliers(ic_sqp* sqp) {
  int k, c;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_fill(q->nxn, 0.0, s->lam);
    ic_fill(q->nc, 0.0, s->mu);
    ic_fill(q->nc, 0.0, q->mu);
    for (c = 0; c < q->nc; ++c) q->active[c] = 0;
  }
  sqp->warm_qp = 0;
}

/* ---- the feasibility restoration ---- */

/* the proximity weight's first value and its decrease per iteration; the violations' weight;
 * the decrease of theta that ends it */
#define IC_RESTORATION_ZETA 1e-2
#define IC_RESTORATION_ZETA_MIN 1e-8
#define IC_RESTORATION_RHO 1.0
#define IC_RESTORATION_KAPPA 0.9

/* The trial of a restoration step: the controls (and x_0) moved by alpha times the QP's step,
 * the states simulated from them, x_{k+1} = F(x_k, u_k), so that every gap is zero; theta is
 * then the rows' and the states' bounds' violations alone. */
IC_STATIC int ic_sqp_simulate_trial(ic_sqp* sqp, ic_real alpha) {
  int k, i;
  const ic_ocp* o = &sqp->ocp;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) s->u_try[i] = s->u[i] + alpha * q->u[i];
    if (k == 0) for (i = 0; i < IC_NX(q->nx); ++i) s->x_try[i] = s->x[i] + alpha * q->x[i];
    if (o->eval(o->ctx, k, s->x_try, s->u_try, s->ps, s->F_try, &s->l_try, s->g_try))
      return IC_SQP_ERROR;
    s->l_try *= sqp->objective_scale;
    if (k < sqp->N) {
      if (!ic_all_finite(q->nxn, s->F_try)) return IC_SQP_NOT_FINITE;
      ic_copy(q->nxn, s->F_try, sqp->stages[k + 1].x_try);
    }
  }
  return IC_SQP_SOLVED;
}

/* The restoration's QP at the iterate: the gaps' linearization kept exactly, every row and
 * state bound l1-soft with weight rho, and zeta/2 |D (w + d - w_R)|^2 for the objective, with
 * D = 1 / max(1, |w_R|) (Ipopt's). It always has a solution: the dynamics from x_0 take any
 * control within its bounds. */
IC_STATIC int ic_sqp_restoration_qp(ic_sqp* sqp, ic_real zeta) {
  int k, i, status;
  ic_sqp_forget_linearizations(sqp);  /* the proximity's gradients replace the cost's */
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    ic_fill(q->nu * q->nu, 0.0, q->R);
    ic_fill(q->nu * IC_NX(q->nx), 0.0, q->S);
    ic_fill(IC_NX(q->nx) * IC_NX(q->nx), 0.0, q->Q);
    for (i = 0; i < q->nu; ++i) {
      ic_real d = 1.0 / ic_max(1.0, fabs(s->u_ref[i]));
      q->R[i + i * q->nu] = zeta * d * d;
      q->r[i] = zeta * d * d * (s->u[i] - s->u_ref[i]);
    }
    for (i = 0; i < IC_NX(q->nx); ++i) {
      ic_real d = 1.0 / ic_max(1.0, fabs(s->x_ref[i]));
      q->Q[i + i * IC_NX(q->nx)] = zeta * d * d;
      q->q[i] = zeta * d * d * (s->x[i] - s->x_ref[i]);
    }
  }
  ic_sqp_qp_vectors(sqp);
  ic_sqp_elastic(sqp, IC_RESTORATION_RHO);
  status = ic_qp_solve(&sqp->qp, 0);
  ic_sqp_elastic(sqp, 0.0);
  sqp->stats.qp_iterations += sqp->qp.stats.iterations + sqp->qp.stats.active_set_iterations;
  return status;
}

/* the rows' and states' violations of the linearization after the QP's step (the gaps' are
 * zero: the QP keeps them) */
IC_STATIC ic_real ic_sqp_linear_violation(const ic_sqp* sqp) {
  int k, i;
  ic_real theta = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < IC_NX(q->nx); ++i)
      theta += ic_violation(s->x[i] + q->x[i], s->lbx[i], s->ubx[i]);
    for (i = 0; i < q->ng; ++i) {
      ic_real v = s->g[i] + ic_entry_value(q, q->nu + IC_NX(q->nx) + i, q->u, q->x);
      theta += ic_violation(v, s->lg[i], s->ug[i]);
    }
  }
  return theta;
}

/* zeta/2 |D (w - w_R)|^2 at the iterate or at the trial */
IC_STATIC ic_real ic_sqp_proximity(const ic_sqp* sqp, int trial, ic_real zeta) {
  int k, i;
  ic_real sum = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_real* x = trial ? s->x_try : s->x;
    const ic_real* u = trial ? s->u_try : s->u;
    for (i = 0; i < q->nu; ++i) {
      ic_real d = (u[i] - s->u_ref[i]) / ic_max(1.0, fabs(s->u_ref[i]));
      sum += d * d;
    }
    for (i = 0; i < IC_NX(q->nx); ++i) {
      ic_real d = (x[i] - s->x_ref[i]) / ic_max(1.0, fabs(s->x_ref[i]));
      sum += d * d;
    }
  }
  return 0.5 * zeta * sum;
}

/* the trial point becomes the iterate (its multipliers are not the problem's: left alone) */
IC_STATIC void ic_sqp_move_to_trial(ic_sqp* sqp) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(q->nu, s->u_try, s->u);
    ic_copy(IC_NX(q->nx), s->x_try, s->x);
  }
}

/* Is the iterate one the main iterations can go on from: theta decreased enough since the
 * restoration began (or feasible), and acceptable to the filter? */
IC_STATIC int ic_sqp_restored(const ic_sqp* sqp, ic_real theta_R) {
  ic_real phi, theta = ic_sqp_infeasibility(sqp, 0, &phi);
  return (theta <= IC_RESTORATION_KAPPA * theta_R || theta <= sqp->options.tol_feasibility) &&
         ic_sqp_filter_accepts(sqp, theta, phi);
}

/* Minimize theta from the iterate, where the line search or the QP failed. First the states
 * are simulated from the controls (every gap closed: multiple shooting's own projection onto
 * the dynamics); then, while the rows or the states' bounds are violated, steps of the
 * restoration's QP, each trial simulated again, with an Armijo line search on theta plus the
 * proximity term. It ends where a point decreases theta by IC_RESTORATION_KAPPA and the filter
 * (with the failing iterate in it) accepts it: IC_SQP_SOLVED, the main iterations go on from
 * there with new multipliers. One that cannot decrease theta any more, the dynamics holding,
 * at a point that is not feasible, is the evidence of local infeasibility: IC_SQP_INFEASIBLE. */
IC_STATIC int ic_sqp_restoration(ic_sqp* sqp, ic_real start) {
  int k, status;
  ic_real phi_R, theta_R = ic_sqp_infeasibility(sqp, 0, &phi_R), zeta = IC_RESTORATION_ZETA;
  ++sqp->stats.restorations;
  ic_sqp_filter_add(sqp, theta_R, phi_R);
  sqp->watchdog = 0;
  sqp->shortened = 0;
  sqp->mark = 'r';
  /* the simulation from the iterate's controls: the QP's step set to zero */
  for (k = 0; k <= sqp->N; ++k) {
    ic_fill(sqp->qp.stages[k].nu, 0.0, sqp->qp.stages[k].u);
    ic_fill(IC_NX(sqp->qp.stages[k].nx), 0.0, sqp->qp.stages[k].x);
  }
  if ((status = ic_sqp_simulate_trial(sqp, 0.0)) == IC_SQP_SOLVED) {
    ic_real phi_try, theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
    if (theta_try < theta_R) ic_sqp_move_to_trial(sqp);
  } else if (status != IC_SQP_NOT_FINITE) {
    return status;
  }
  if ((status = ic_sqp_relinearize(sqp)) != IC_SQP_SOLVED) return status;
  ic_sqp_keep_reference(sqp, 1);
  for (;;) {
    ic_real phi, theta = ic_sqp_infeasibility(sqp, 0, &phi), predicted, merit, alpha = 1.0;
    if (ic_sqp_restored(sqp, theta_R)) break;
    if (sqp->stats.iterations >= sqp->options.max_iter) return IC_SQP_MAX_ITER;
    if (sqp->options.max_time > 0 && ic_sqp_now(sqp) - start > sqp->options.max_time)
      return IC_SQP_TIME;
    ++sqp->stats.iterations;
    status = ic_sqp_restoration_qp(sqp, zeta);
    if (status != IC_QP_SOLVED && status != IC_QP_MAX_ITER)
      return status == IC_QP_NOT_FINITE ? IC_SQP_NOT_FINITE : IC_SQP_ERROR;
    predicted = theta - ic_sqp_linear_violation(sqp);
    if (sqp->options.print_level > 0 && sqp->print) {
      sqp->print("%4dr %14.8e %10.3e predicted decrease %.3e, zeta %.1e\n",
                 sqp->stats.iterations, phi / sqp->objective_scale, theta, predicted, zeta);
    }
    if (!(predicted > IC_SQRT_EPS / 16 * ic_max(1.0, theta))) {
      /* a stationary point of the violations, with the dynamics holding */
      return theta <= sqp->options.tol_feasibility ? IC_SQP_SOLVED : IC_SQP_INFEASIBLE;
    }
    merit = theta + ic_sqp_proximity(sqp, 0, zeta);
    for (;;) {
      ic_real phi_try, theta_try;
      status = ic_sqp_simulate_trial(sqp, alpha);
      if (status == IC_SQP_SOLVED) {
        theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
        if (theta_try + ic_sqp_proximity(sqp, 1, zeta) <= merit - IC_ETA * alpha * predicted)
          break;
      } else if (status != IC_SQP_NOT_FINITE) {
        return status;
      }
      alpha *= 0.5;
      if (alpha < IC_ALPHA_FLOOR) return IC_SQP_LINE_SEARCH;
    }
    ic_sqp_move_to_trial(sqp);
    if ((status = ic_sqp_relinearize(sqp)) != IC_SQP_SOLVED) return status;
    sqp->last_alpha = alpha;
    zeta = ic_max(IC_RESTORATION_ZETA_MIN, 0.1 * zeta);
  }
  ic_sqp_reset_multipliers(sqp);
  ic_sqp_residuals(sqp);
  return IC_SQP_SOLVED;
}

/* ---- the solve ---- */

IC_STATIC void ic_sqp_clear_stats(ic_sqp* sqp) {
  ic_sqp_stats* st = &sqp->stats;
  sqp->hot = sqp->warm_qp;  /* reset with the multipliers; set by a QP solved since */
  st->iterations = st->qp_iterations = 0;
  st->restorations = st->corrections = st->watchdogs = st->elastic = 0;
  st->time_derivatives = st->time_qp = st->time_globalization = 0.0;
  st->primal = st->dual = st->complementarity = IC_INF;
  st->regularization = 0.0;
  sqp->residuals_partial = 0;
  sqp->multiplier_max = 0.0;
  sqp->filter_size = 0;
  sqp->theta_max = IC_INF;
  sqp->theta_min = 0.0;
  sqp->shortened = sqp->watchdog = 0;
  sqp->mark = ' ';
}

IC_STATIC int ic_sqp_linearize_objective(ic_sqp* sqp) {
  int k, status;
  ic_sqp_stats* st = &sqp->stats;
  if ((status = ic_sqp_linearize(sqp)) != IC_SQP_SOLVED) return status;
  st->objective = 0.0;
  for (k = 0; k <= sqp->N; ++k) st->objective += sqp->stages[k].l;
  st->objective /= sqp->objective_scale;
  if (!(st->objective - st->objective == 0.0)) return IC_SQP_NOT_FINITE;
  return IC_SQP_SOLVED;
}

IC_STATIC int ic_sqp_relinearize(ic_sqp* sqp) {
  int status = ic_sqp_linearize_objective(sqp);
  if (status == IC_SQP_SOLVED) ic_sqp_residuals(sqp);
  return status;
}

/* The multipliers times factor: between solves they are kept in the problem's own units,
 * within one in those of its scaled objective. */
IC_STATIC void ic_sqp_scale_multipliers(ic_sqp* sqp, ic_real factor) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_scale(q->nxn, factor, s->lam);
    ic_scale(q->nc, factor, s->mu);
  }
}

/* The end of a solve: the multipliers back in the problem's units, a success kept */
IC_STATIC int ic_sqp_finish(ic_sqp* sqp, int status) {
  ic_sqp_complete_residuals(sqp);
  ic_sqp_scale_multipliers(sqp, 1.0 / sqp->objective_scale);
  sqp->objective_scale = 1.0;
  if (status == IC_SQP_SOLVED) ic_sqp_keep_good(sqp);
  return sqp->stats.status = status;
}

/* The objective's scale: 100 over its gradient's largest entry at the start, at most 1
 * (Ipopt's gradient-based scaling), so that the regularization, the elastic weight and the
 * filter's margins meet a cost of a known size. */
IC_STATIC void ic_sqp_scale_objective(ic_sqp* sqp) {
  int k;
  ic_real largest = 0.0, scale;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    largest = ic_max(largest, ic_max(ic_norm_inf(q->nu, q->r), ic_norm_inf(IC_NX(q->nx), q->q)));
  }
  scale = largest > 100.0 && largest < IC_INF ? 100.0 / largest : 1.0;
  if (scale == 1.0) return;
  sqp->objective_scale = sqp->linearized_scale = scale;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    s->l *= scale;
    ic_scale(q->nu, scale, q->r);
    ic_scale(IC_NX(q->nx), scale, q->q);
  }
  ic_sqp_scale_multipliers(sqp, scale);
}

/* Parameters, bounds, a finite start within its bounds, its linearization and residuals */
IC_STATIC int ic_sqp_start(ic_sqp* sqp, const ic_real* p) {
  int k, status;
  if ((status = ic_sqp_load(sqp, p)) != IC_SQP_SOLVED) return status;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_sqp_stage* s = &sqp->stages[k];
    if (!ic_all_finite(IC_NX(q->nx), s->x) || !ic_all_finite(q->nu, s->u) ||
        !ic_all_finite(q->nxn, s->lam) || !ic_all_finite(q->nc, s->mu)) {
      return IC_SQP_NOT_FINITE;
    }
  }
  ic_sqp_project(sqp);
  sqp->objective_scale = 1.0;
  if ((status = ic_sqp_linearize_objective(sqp)) == IC_SQP_SOLVED) {
    ic_real cost, theta;
    ic_sqp_scale_objective(sqp);
    ic_sqp_start_residuals(sqp);
    theta = ic_sqp_infeasibility(sqp, 0, &cost);
    sqp->theta_max = 1e4 * ic_max(1.0, theta);
    sqp->theta_min = 1e-4 * ic_max(1.0, theta);
  }
  return status;
}

/* One step: the QP, then the line search (or, in real-time iterations, the full step); a QP
 * without a solution, or a line search without an acceptable step, goes to the restoration. */
IC_STATIC int ic_sqp_step(ic_sqp* sqp, int full_step, ic_real start) {
  int status;
  if ((status = ic_sqp_hessian(sqp)) != IC_SQP_SOLVED) return status;
  ic_sqp_qp_vectors(sqp);
  status = ic_sqp_step_qp(sqp);
  if (status == IC_QP_NOT_FINITE) return IC_SQP_NOT_FINITE;
  if (status != IC_QP_SOLVED && status != IC_QP_MAX_ITER) {
    if (full_step) return status == IC_QP_INFEASIBLE ? IC_SQP_INFEASIBLE : IC_SQP_ERROR;
    status = sqp->watchdog > 0 ? ic_sqp_watchdog_back(sqp) : IC_SQP_LINE_SEARCH;
  } else if (full_step) {
    if ((status = ic_sqp_evaluate_trial(sqp, 1.0)) != IC_SQP_SOLVED) return status;
    ic_sqp_accept(sqp, 1.0);
    return IC_SQP_SOLVED;
  } else {
    status = ic_sqp_line_search(sqp);
  }
  if (status == IC_SQP_LINE_SEARCH) {
    /* feasible already: a restoration has nothing to restore; the step was no descent */
    ic_real phi, theta = ic_sqp_infeasibility(sqp, 0, &phi);
    return theta <= sqp->options.tol_feasibility ? status : ic_sqp_restoration(sqp, start);
  }
  return status == IC_SQP_SOLVED ? ic_sqp_relinearize(sqp) : status;
}

IC_STATIC void ic_sqp_print_iteration(const ic_sqp* sqp, int it) {
  const ic_sqp_stats* st = &sqp->stats;
  if (sqp->options.print_level <= 0 || !sqp->print) return;
  if (it == 0) sqp->print("  it      objective     primal       dual       comp   alpha"
                          "    reg   qp    qp its\n");
  sqp->print("%4d %14.8e %10.3e %10.3e %10.3e %6.4f%c %6.0e %4d %6d\n", st->iterations,
             st->objective, st->primal, st->dual, st->complementarity, sqp->last_alpha,
             sqp->mark, st->regularization, sqp->last_qp_status, st->qp_iterations);
}

/* Solve from the iterate in the stages (the caller put the start there) with parameters p;
 * the iterate ends at the last accepted point. */
IC_API int ic_sqp_solve(ic_sqp* sqp, const ic_real* p) {
  int it, status;
  ic_real start = ic_sqp_now(sqp);
  ic_sqp_clear_stats(sqp);
  status = ic_sqp_start(sqp, p);
  sqp->last_alpha = 0.0;
  sqp->last_qp_status = 0;
  for (it = 0; status == IC_SQP_SOLVED; ++it) {
    ic_sqp_print_iteration(sqp, it);
    if (ic_sqp_converged(sqp)) break;
    if (sqp->stats.iterations >= sqp->options.max_iter) {
      status = IC_SQP_MAX_ITER;
      break;
    }
    if (sqp->options.max_time > 0 && ic_sqp_now(sqp) - start > sqp->options.max_time) {
      status = IC_SQP_TIME;
      break;
    }
    ++sqp->stats.iterations;
    status = ic_sqp_step(sqp, 0, start);
  }
  return ic_sqp_finish(sqp, status);
}

/* Real-time iterations, in two phases: prepare linearizes at the iterate before the
 * measurement is known (with the parameters then); feedback, once x_current is in p, updates
 * stage 0's bounds, solves the QP and takes the full step: the latency is the QP alone.
 * The status is IC_SQP_RTI (one step, not a claim of convergence), or IC_SQP_SOLVED when the
 * prepared point already met the tolerances. */
IC_API int ic_sqp_prepare(ic_sqp* sqp, const ic_real* p) {
  int status;
  ic_sqp_clear_stats(sqp);
  status = ic_sqp_start(sqp, p);
  ic_sqp_complete_residuals(sqp);  /* the prepared point's stats whole */
  return status == IC_SQP_SOLVED ? (sqp->stats.status = status) : ic_sqp_finish(sqp, status);
}

IC_API int ic_sqp_feedback(ic_sqp* sqp, const ic_real* p) {
  int status;
  ic_sqp_stage* s = &sqp->stages[0];
  const ic_ocp* o = &sqp->ocp;
  if (sqp->stats.status != IC_SQP_SOLVED) return sqp->stats.status;
  if (ic_sqp_converged(sqp)) return ic_sqp_finish(sqp, IC_SQP_SOLVED);
  o->parameters(o->ctx, 0, p, s->ps);
  if (o->bounds(o->ctx, 0, s->ps, s->lbx, s->ubx, s->lbu, s->ubu, s->lg, s->ug))
    return sqp->stats.status = IC_SQP_ERROR;
  status = ic_sqp_step(sqp, 1, 0.0);
  if (status == IC_SQP_SOLVED) {
    sqp->stats.iterations = 1;
    status = IC_SQP_RTI;
  }
  ic_sqp_finish(sqp, IC_SQP_ERROR);  /* the multipliers back; nothing kept as good yet */
  return sqp->stats.status = status;
}

/* ---- memory ---- */

IC_API int ic_sqp_setup(ic_sqp* sqp, int N, const int* nx, const int* nu, const int* ng,
                           int nps, ic_sqp_stage* stages, ic_qp_stage* qp_stages,
                           ic_lq_stage* lq_stages, ic_arena* a) {
  int k, i;
  sqp->N = N;
  sqp->stages = stages;
  sqp->options.tol_stationarity = IC_TOL_STATIONARITY_DEFAULT;
  sqp->options.tol_feasibility = IC_TOL_DEFAULT;
  sqp->options.tol_complementarity = IC_TOL_DEFAULT;
  sqp->options.max_iter = 50;
  sqp->options.max_time = 0.0;
  sqp->options.rti = 0;
  sqp->options.hessian = 1;
  sqp->ocp.hessian_gn = 0;
  sqp->ocp.reads = 0;
  sqp->options.shift = 0;
  sqp->options.print_level = 0;
  sqp->print = 0;
  sqp->have_good = sqp->warm_qp = sqp->hot = 0;
  sqp->residuals_partial = 0;
  sqp->reg_last = 0.0;
  sqp->objective_scale = sqp->linearized_scale = 1.0;
  sqp->nps = nps;
  if (ic_qp_setup(&sqp->qp, N, nx, nu, ng, qp_stages, lq_stages, a) != 0) return -1;
  for (k = 0; k <= N; ++k) {
    ic_sqp_stage* s = &stages[k];
    int n = nx[k], u = nu[k], nn = k < N ? nx[k + 1] : 0, g = ng[k];
#define IC_SQP_STAGE_TAKE(name, size) s->name = ic_take(a, size);
    IC_SQP_STAGE_ARRAYS(IC_SQP_STAGE_TAKE, n, u, g, nn, nps)
#undef IC_SQP_STAGE_TAKE
    if (a->failed) return -1;
    for (i = 0; i < n; ++i) s->x_unit[i] = 1.0;
    for (i = 0; i < u; ++i) s->u_unit[i] = 1.0;
    s->linearized = 0;
  }
  return 0;
}
