/* impactc runtime: SQP for the stage-form OCP, over the stage QP solver.
 *
 * The problem comes from the generated glue of the exported controller, through these
 * functions (defined before this file is included):
 *   ic_ocp_parameters(ctx, k, p, ps)                    stage k's parameters from p
 *   ic_ocp_bounds(ctx, k, ps, lbx, ubx, lbu, ubu, lg, ug)
 *   ic_ocp_eval(ctx, k, x, u, ps, F, &l, g)             dynamics, cost, constraints
 *   ic_ocp_linearize(ctx, k, x, u, ps, qp_stage, F, &l, g)
 *       the same with their first derivatives, written into the QP stage: A, B, r (grad_u l),
 *       q (grad_x l), D (dg/du), C (dg/dx)
 *   ic_ocp_hessian(ctx, k, x, u, ps, lam, mu_g, sigma, qp_stage)
 *       R, S, Q: the Hessian of the Lagrangian sigma l + lam'F + mu_g'g (or a Gauss-Newton
 *       one, as the glue chooses); needed only when a QP follows, not for a convergence test
 * Each returns 0 on success.
 *
 * Globalization: a filter line search (Waechter and Biegler 2006, as Ipopt and FATROP): a
 * step is taken when it decreases the infeasibility theta (|gaps|_1 + row violations) or the
 * objective enough and no earlier iterate was better in both, with Armijo's condition on the
 * objective where the step is a descent direction and the point nearly feasible; a rejected
 * full step gets one second-order correction; the iterate stays within its bounds; a QP with
 * no solution is solved again l1-elastically. Convergence is
 * decided on the KKT residuals, scaled as Ipopt scales them: stationarity, primal feasibility,
 * complementarity, each against its tolerance. Hessians that the QP finds indefinite are
 * regularized by a multiple of the identity, increased until the recursion is convex (the
 * inertia correction of Ipopt and FATROP). */

IC_STATIC void ic_ocp_parameters(void* ctx, int k, const double* p, double* ps);
IC_STATIC int ic_ocp_bounds(void* ctx, int k, const double* ps, double* lbx, double* ubx,
                            double* lbu, double* ubu, double* lg, double* ug);
IC_STATIC int ic_ocp_eval(void* ctx, int k, const double* x, const double* u, const double* ps,
                          double* F, double* l, double* g);
IC_STATIC int ic_ocp_linearize(void* ctx, int k, const double* x, const double* u,
                               const double* ps, ic_qp_stage* qs, double* F, double* l,
                               double* g);
IC_STATIC int ic_ocp_hessian(void* ctx, int k, const double* x, const double* u,
                             const double* ps, const double* lam, const double* mu_g,
                             double sigma, ic_qp_stage* qs);
IC_STATIC double ic_now(void);
IC_STATIC int ic_sqp_relinearize(ic_sqp* sqp);

/* ---- pieces ---- */

IC_STATIC int ic_all_finite(int n, const double* v) {
  int i;
  for (i = 0; i < n; ++i) if (!(v[i] - v[i] == 0.0)) return 0;
  return 1;
}

/* The iterate inside its bounds: every step then keeps it there (the bounds are the QP's). */
IC_STATIC void ic_sqp_project(ic_sqp* sqp) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) s->u[i] = fmin(fmax(s->u[i], s->lbu[i]), s->ubu[i]);
    for (i = 0; i < q->nx; ++i) s->x[i] = fmin(fmax(s->x[i], s->lbx[i]), s->ubx[i]);
  }
}

IC_STATIC int ic_sqp_load(ic_sqp* sqp, const double* p) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_ocp_parameters(sqp->ctx, k, p, s->ps);
    if (ic_ocp_bounds(sqp->ctx, k, s->ps, s->lbx, s->ubx, s->lbu, s->ubu, s->lg, s->ug))
      return IC_SQP_ERROR;
  }
  return IC_SQP_SOLVED;
}

/* Linearize every stage at the iterate: values and first derivatives */
IC_STATIC int ic_sqp_linearize(ic_sqp* sqp) {
  int k;
  double t0 = ic_now();
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    if (ic_ocp_linearize(sqp->ctx, k, s->x, s->u, s->ps, q, s->F, &s->l, s->g))
      return IC_SQP_ERROR;
  }
  sqp->stats.time_derivatives += ic_now() - t0;
  return IC_SQP_SOLVED;
}

/* The Hessian of every stage at the iterate, with the current multipliers */
IC_STATIC int ic_sqp_hessian(ic_sqp* sqp) {
  int k;
  double t0 = ic_now();
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    if (ic_ocp_hessian(sqp->ctx, k, s->x, s->u, s->ps, s->lam, s->mu + q->nu + q->nx, 1.0, q))
      return IC_SQP_ERROR;
  }
  sqp->stats.time_derivatives += ic_now() - t0;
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
    for (i = 0; i < q->nx; ++i) {
      q->lb[q->nu + i] = s->lbx[i] - s->x[i];
      q->ub[q->nu + i] = s->ubx[i] - s->x[i];
      if (s->lbx[i] == s->ubx[i]) q->lb[q->nu + i] = q->ub[q->nu + i];
    }
    for (i = 0; i < q->ng; ++i) {
      q->lb[q->nu + q->nx + i] = s->lg[i] - s->g[i];
      q->ub[q->nu + q->nx + i] = s->ug[i] - s->g[i];
      if (s->lg[i] == s->ug[i]) q->lb[q->nu + q->nx + i] = q->ub[q->nu + q->nx + i];
    }
    if (k < sqp->N) {
      const ic_sqp_stage* n = &sqp->stages[k + 1];
      for (i = 0; i < q->nxn; ++i) q->b[i] = s->F[i] - n->x[i];
    }
  }
}

/* a nonnegative distance to a bound, 0 within the bound's rounding */
IC_STATIC double ic_gap(double distance, double bound) {
  return distance > 4e-16 * (1.0 + fabs(bound)) ? distance : 0.0;
}

/* the violation of a value against its bounds */
IC_STATIC double ic_violation(double v, double lo, double hi) {
  return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
}

/* KKT residuals at the iterate, from the linearization (its gradients and Jacobians) and the
 * current multipliers, scaled as Ipopt does (by the size of the multipliers). */
IC_STATIC void ic_sqp_residuals(ic_sqp* sqp) {
  int k, i, j, n_mult = 0;
  double primal = 0.0, dual = 0.0, comp = 0.0, mult = 0.0, s_d;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    double* gu = q->wrk;          /* the stationarity residual, u then x */
    double* gx = q->wrk + q->nu;
    ic_copy(q->nu, q->r, gu);
    ic_copy(q->nx, q->q, gx);
    if (k < sqp->N) {
      ic_gemv_t(q->nxn, q->nu, 1.0, q->B, q->nxn, s->lam, 1.0, gu);
      ic_gemv_t(q->nxn, q->nx, 1.0, q->A, q->nxn, s->lam, 1.0, gx);
      for (i = 0; i < q->nxn; ++i)
        primal = ic_max(primal, fabs(s->F[i] - sqp->stages[k + 1].x[i]));
      for (i = 0; i < q->nxn; ++i, ++n_mult) mult += fabs(s->lam[i]);
    }
    if (k > 0) {
      const ic_sqp_stage* prev = &sqp->stages[k - 1];
      for (i = 0; i < q->nx; ++i) gx[i] -= prev->lam[i];
    }
    for (i = 0; i < q->nu; ++i) gu[i] += s->mu[i];
    for (i = 0; i < q->nx; ++i) gx[i] += s->mu[q->nu + i];
    for (j = 0; j < q->ng; ++j) {
      double mj = s->mu[q->nu + q->nx + j];
      for (i = 0; i < q->nu; ++i) gu[i] += q->D[j + i * q->ng] * mj;
      for (i = 0; i < q->nx; ++i) gx[i] += q->C[j + i * q->ng] * mj;
      primal = ic_max(primal, ic_violation(s->g[j], s->lg[j], s->ug[j]));
    }
    for (i = 0; i < q->nu + q->nx; ++i) dual = ic_max(dual, fabs(q->wrk[i]));
    /* complementarity: a multiplier times the distance to the bound it pushes against */
    for (i = 0; i < q->nc; ++i, ++n_mult) {
      double m = s->mu[i], v, lo, hi;
      mult += fabs(m);
      if (i < q->nu) v = s->u[i], lo = s->lbu[i], hi = s->ubu[i];
      else if (i < q->nu + q->nx) v = s->x[i - q->nu], lo = s->lbx[i - q->nu],
                                  hi = s->ubx[i - q->nu];
      else v = s->g[i - q->nu - q->nx], lo = s->lg[i - q->nu - q->nx],
           hi = s->ug[i - q->nu - q->nx];
      if (i < q->nu + q->nx) primal = ic_max(primal, ic_violation(v, lo, hi));
      /* a distance below the bound's own rounding (an iterate on its bound, up to the last
       * bit) is none: with a large multiplier it would otherwise stall the test */
      if (m > 0) comp = ic_max(comp, hi < HUGE_VAL ? m * ic_gap(hi - v, hi) : m);
      if (m < 0) comp = ic_max(comp, lo > -HUGE_VAL ? -m * ic_gap(v - lo, lo) : -m);
    }
  }
  s_d = ic_max(100.0, n_mult ? mult / n_mult : 0.0) / 100.0;
  sqp->stats.primal = primal;
  sqp->stats.dual = dual / s_d;
  sqp->stats.complementarity = comp / s_d;
}

IC_STATIC int ic_sqp_converged(const ic_sqp* sqp) {
  const ic_sqp_stats* st = &sqp->stats;
  return st->primal <= sqp->options.tol_feasibility &&
         st->dual <= sqp->options.tol_stationarity &&
         st->complementarity <= sqp->options.tol_complementarity;
}

/* print_level 3: the QP in the input format of tests/c/runtime/qp_check.c, for debugging */
IC_STATIC void ic_qp_dump(const ic_qp* qp, int (*print)(const char* format, ...)) {
  int k, i;
  print("QPDUMP %d\n", qp->N);
  for (k = 0; k <= qp->N; ++k) print("%d ", qp->stages[k].nx);
  for (k = 0; k <= qp->N; ++k) print("%d ", qp->stages[k].nu);
  for (k = 0; k <= qp->N; ++k) print("%d ", qp->stages[k].ng);
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    const double* parts[12];
    int sizes[12], p;
    parts[0] = s->R; sizes[0] = s->nu * s->nu;
    parts[1] = s->S; sizes[1] = s->nu * s->nx;
    parts[2] = s->Q; sizes[2] = s->nx * s->nx;
    parts[3] = s->r; sizes[3] = s->nu;
    parts[4] = s->q; sizes[4] = s->nx;
    parts[5] = s->A; sizes[5] = k < qp->N ? s->nxn * s->nx : 0;
    parts[6] = s->B; sizes[6] = k < qp->N ? s->nxn * s->nu : 0;
    parts[7] = s->b; sizes[7] = k < qp->N ? s->nxn : 0;
    parts[8] = s->lb; sizes[8] = s->nc;
    parts[9] = s->ub; sizes[9] = s->nc;
    parts[10] = s->D; sizes[10] = s->ng * s->nu;
    parts[11] = s->C; sizes[11] = s->ng * s->nx;
    for (p = 0; p < 12; ++p) {
      for (i = 0; i < sizes[p]; ++i) print("%.17g ", parts[p][i]);
    }
  }
  print("\nQPEND\n");
}

/* The step's curvature d'Hd (H as the QP has it, regularization included) and |d|^2 */
IC_STATIC double ic_sqp_curvature(const ic_sqp* sqp, double* norm2) {
  int k;
  double c = 0.0;
  *norm2 = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    double* t = sqp->qp.stages[k].wrk;  /* [R S; S' Q] [du; dx] */
    ic_gemv_n(q->nu, q->nu, 1.0, q->R, q->nu, q->u, 0.0, t);
    ic_gemv_n(q->nu, q->nx, 1.0, q->S, q->nu, q->x, 1.0, t);
    ic_gemv_t(q->nu, q->nx, 1.0, q->S, q->nu, q->u, 0.0, t + q->nu);
    ic_gemv_n(q->nx, q->nx, 1.0, q->Q, q->nx, q->x, 1.0, t + q->nu);
    c += ic_dot(q->nu, q->u, t) + ic_dot(q->nx, q->x, t + q->nu);
    *norm2 += ic_dot(q->nu, q->u, q->u) + ic_dot(q->nx, q->x, q->x);
  }
  return c;
}

/* The step's QP, regularized by a multiple of the identity while its recursion is not convex
 * or its step has no positive curvature (the inertia-free test of Chiang and Zavala: with it
 * the step is a descent direction of the merit function even where an interior point's
 * barrier hides the Hessian's negative curvature). */
/* The elastic mode: every entry but u's bounds and x_0's equalities soft, with weight
 * (or hard again with weight 0). */
IC_STATIC void ic_sqp_elastic(ic_sqp* sqp, double weight) {
  int k, c;
  for (k = 0; k <= sqp->N; ++k) {
    ic_qp_stage* q = &sqp->qp.stages[k];
    for (c = 0; c < q->nc; ++c) {
      int pinned = k == 0 && c < q->nu + q->nx && q->lb[c] == q->ub[c];
      q->soft[c] = c < q->nu || pinned ? 0.0 : weight;
    }
  }
}

IC_STATIC int ic_sqp_step_qp(ic_sqp* sqp) {
  int status, k, i, attempt, elastic = 0;
  double t0 = ic_now(), reg = 0.0;
  for (attempt = 0; attempt < 16; ++attempt) {
    double norm2, curvature;
    if (sqp->options.print_level > 2 && sqp->print) ic_qp_dump(&sqp->qp, sqp->print);
    status = ic_qp_solve(&sqp->qp, sqp->warm_qp);
    sqp->stats.qp_iterations += sqp->qp.iterations + sqp->qp.active_set_iterations;
    if (sqp->options.print_level > 1 && sqp->print) {
      sqp->print("     QP %d (reg %.1e%s): interior point %d, active set %d; stationarity %.2e\n",
                 status, reg, sqp->qp.any_soft ? ", elastic" : "", sqp->qp.iterations,
                 sqp->qp.active_set_iterations, ic_qp_stationarity(&sqp->qp));
    }
    if (status == IC_QP_MAX_ITER && !(ic_qp_stationarity(&sqp->qp) <= 1e-6)) {
      /* no usable step: a QP at the edge of infeasibility, as the elastic mode handles */
      status = IC_QP_INFEASIBLE;
    }
    if (status == IC_QP_SOLVED || status == IC_QP_MAX_ITER) {
      curvature = ic_sqp_curvature(sqp, &norm2);
      if (curvature >= 1e-10 * norm2 || sqp->options.rti) break;
    } else if (status == IC_QP_INFEASIBLE && !elastic) {
      /* the linearized constraints have no common point: l1-elastic, with a weight above
       * the multipliers seen so far */
      elastic = 1;
      ic_sqp_elastic(sqp, ic_max(1e3, 10.0 * sqp->multiplier_max));
      continue;
    } else if (status != IC_QP_NOT_CONVEX) {
      break;
    }
    {
      double next = reg == 0.0 ? (sqp->reg_last > 0 ? ic_max(1e-8, sqp->reg_last / 3) : 1e-4)
                               : 8.0 * reg;
      for (k = 0; k <= sqp->N; ++k) {
        ic_qp_stage* q = &sqp->qp.stages[k];
        for (i = 0; i < q->nu; ++i) q->R[i + i * q->nu] += next - reg;
        for (i = 0; i < q->nx; ++i) q->Q[i + i * q->nx] += next - reg;
      }
      reg = next;
    }
  }
  if (elastic) ic_sqp_elastic(sqp, 0.0);
  sqp->elastic = elastic;
  sqp->reg_last = reg;
  sqp->stats.regularization = reg;
  sqp->stats.time_qp += ic_now() - t0;
  sqp->last_qp_status = status;
  if (status == IC_QP_SOLVED || status == IC_QP_MAX_ITER) sqp->warm_qp = 1;
  return status;
}

/* the infeasibility theta = |gaps|_1 + the rows' violations, and the objective *cost, at the
 * iterate or at the trial */
IC_STATIC double ic_sqp_infeasibility(const ic_sqp* sqp, int trial, double* cost) {
  int k, i;
  double f = 0.0, theta = 0.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const double* F = trial ? s->F_try : s->F;
    const double* g = trial ? s->g_try : s->g;
    f += trial ? s->l_try : s->l;
    if (k < sqp->N) {
      const double* xn = trial ? sqp->stages[k + 1].x_try : sqp->stages[k + 1].x;
      for (i = 0; i < q->nxn; ++i) theta += fabs(F[i] - xn[i]);
    }
    for (i = 0; i < q->ng; ++i) theta += ic_violation(g[i], s->lg[i], s->ug[i]);
  }
  *cost = f;
  return theta;
}

IC_STATIC int ic_sqp_evaluate_trial(ic_sqp* sqp, double alpha) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    for (i = 0; i < q->nu; ++i) s->u_try[i] = s->u[i] + alpha * q->u[i];
    for (i = 0; i < q->nx; ++i) s->x_try[i] = s->x[i] + alpha * q->x[i];
  }
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    if (ic_ocp_eval(sqp->ctx, k, s->x_try, s->u_try, s->ps, s->F_try, &s->l_try, s->g_try))
      return IC_SQP_ERROR;
  }
  return IC_SQP_SOLVED;
}

/* Accept a step of length alpha: the point, and the multipliers moved as far towards the
 * QP's (which are full multipliers, not steps). */
IC_STATIC void ic_sqp_accept(ic_sqp* sqp, double alpha) {
  int k, i;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(q->nu, s->u_try, s->u);
    ic_copy(q->nx, s->x_try, s->x);
    if (k < sqp->N) {
      const double* lam_qp = sqp->qp.stages[k + 1].lam;
      for (i = 0; i < q->nxn; ++i) s->lam[i] += alpha * (lam_qp[i] - s->lam[i]);
    }
    for (i = 0; i < q->nc; ++i) s->mu[i] += alpha * (q->mu[i] - s->mu[i]);
  }
}

/* The step d and the QP's multipliers into the stages' keep (forward), or back (restore) */
IC_STATIC void ic_sqp_keep_step(ic_sqp* sqp, int restore) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    if (restore) {
      ic_copy(q->nx, s->dx0, q->x);
      ic_copy(q->nu, s->du0, q->u);
      ic_copy(q->nx, s->lam0, q->lam);
      ic_copy(q->nc, s->mu0, q->mu);
    } else {
      ic_copy(q->nx, q->x, s->dx0);
      ic_copy(q->nu, q->u, s->du0);
      ic_copy(q->nx, q->lam, s->lam0);
      ic_copy(q->nc, q->mu, s->mu0);
    }
  }
}

/* A second-order correction (Nocedal and Wright, 18.3): the same QP with the constraints'
 * values at the trial point, c(w + d) - J d, against the Maratos effect (a full step that the
 * merit rejects because of the constraints' curvature, near the solution). The step is in
 * dx0, du0; the trial's values in F_try, g_try. */
IC_STATIC int ic_sqp_correction_qp(ic_sqp* sqp) {
  int k, i, status;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    ic_qp_stage* q = &sqp->qp.stages[k];
    double* Jd = q->wrk;
    if (k < sqp->N) {
      const ic_sqp_stage* n = &sqp->stages[k + 1];
      /* c(w + d) - J d, with c = F - x_next and J d = A dx + B du - dx_next */
      ic_gemv_n(q->nxn, q->nx, 1.0, q->A, q->nxn, s->dx0, 0.0, Jd);
      ic_gemv_n(q->nxn, q->nu, 1.0, q->B, q->nxn, s->du0, 1.0, Jd);
      for (i = 0; i < q->nxn; ++i)
        q->b[i] = s->F_try[i] - n->x_try[i] - (Jd[i] - n->dx0[i]);
    }
    ic_gemv_n(q->ng, q->nx, 1.0, q->C, q->ng, s->dx0, 0.0, Jd);
    ic_gemv_n(q->ng, q->nu, 1.0, q->D, q->ng, s->du0, 1.0, Jd);
    for (i = 0; i < q->ng; ++i) {
      double g = s->g_try[i] - Jd[i];
      q->lb[q->nu + q->nx + i] = s->lg[i] - g;
      q->ub[q->nu + q->nx + i] = s->lg[i] == s->ug[i] ? s->lg[i] - g : s->ug[i] - g;
    }
  }
  status = ic_qp_solve(&sqp->qp, 1);
  sqp->stats.qp_iterations += sqp->qp.iterations + sqp->qp.active_set_iterations;
  return status;
}

/* the filter's margins and the switching condition's exponents (Ipopt's defaults) */
#define IC_GAMMA_THETA 1e-5
#define IC_GAMMA_PHI 1e-5
#define IC_ETA 1e-4
#define IC_S_THETA 1.1
#define IC_S_PHI 2.3
#define IC_DELTA 1.0

IC_STATIC int ic_sqp_filter_accepts(const ic_sqp* sqp, double theta, double phi) {
  int i;
  for (i = 0; i < sqp->filter_size; ++i) {
    if (theta >= sqp->filter_theta[i] && phi >= sqp->filter_phi[i]) return 0;
  }
  return 1;
}

IC_STATIC void ic_sqp_filter_add(ic_sqp* sqp, double theta, double phi) {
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

/* The filter line search: backtracking from the full step (one second-order correction of a
 * rejected full step first), until a trial is acceptable to the filter and decreases theta or
 * the objective enough (or, in an objective-type step, satisfies Armijo's condition). */
IC_STATIC int ic_sqp_line_search(ic_sqp* sqp) {
  int k, corrected = 0, f_type;
  double t0 = ic_now(), slope = 0.0, phi, theta, alpha = 1.0;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    slope += ic_dot(q->nu, q->r, q->u) + ic_dot(q->nx, q->q, q->x);
    if (k < sqp->N) sqp->multiplier_max = ic_max(sqp->multiplier_max,
                                               ic_norm_inf(q->nxn, sqp->qp.stages[k + 1].lam));
    sqp->multiplier_max = ic_max(sqp->multiplier_max, ic_norm_inf(q->nc, q->mu));
  }
  theta = ic_sqp_infeasibility(sqp, 0, &phi);
  for (;;) {
    double phi_try, theta_try;
    int accept = 0;
    if (ic_sqp_evaluate_trial(sqp, alpha) != IC_SQP_SOLVED) return IC_SQP_ERROR;
    theta_try = ic_sqp_infeasibility(sqp, 1, &phi_try);
    /* an objective-type step: a descent direction, and theta small against its decrease */
    f_type = slope < 0 && alpha * pow(-slope, IC_S_PHI) > IC_DELTA * pow(theta, IC_S_THETA);
    if (theta_try == theta_try && phi_try == phi_try && theta_try <= sqp->theta_max &&
        ic_sqp_filter_accepts(sqp, theta_try, phi_try)) {
      if (f_type) accept = phi_try <= phi + IC_ETA * alpha * slope;
      else accept = theta_try <= (1 - IC_GAMMA_THETA) * theta ||
                    phi_try <= phi - IC_GAMMA_PHI * theta;
      if (!accept && theta == 0.0 && theta_try == 0.0)  /* flat: nothing left to decrease */
        accept = fabs(phi_try - phi) <= 1e-14 * (1.0 + fabs(phi));
    }
    if (sqp->options.print_level > 1 && sqp->print) {
      sqp->print("     alpha %.3e%s: theta %.6e objective %.10e (at the iterate %.6e %.10e, "
                 "slope %.3e, %s) %s\n", alpha, corrected == 1 ? " corrected" : "", theta_try,
                 phi_try, theta, phi, slope, f_type ? "f-type" : "h-type",
                 accept ? "accepted" : "rejected");
    }
    if (accept) break;
    if (corrected == 1) {  /* the correction did not help: back to the step, halved */
      ic_sqp_keep_step(sqp, 1);
      ic_sqp_qp_vectors(sqp);
      corrected = 2;
      alpha = 0.5;
      continue;
    }
    if (alpha == 1.0 && !corrected && !sqp->elastic && theta_try >= theta) {
      ic_sqp_keep_step(sqp, 0);
      if (ic_sqp_correction_qp(sqp) == IC_QP_SOLVED) {
        corrected = 1;
        continue;
      }
      ic_sqp_keep_step(sqp, 1);
      ic_sqp_qp_vectors(sqp);
      corrected = 2;
    }
    alpha *= 0.5;
    if (alpha < 1e-10) {
      sqp->stats.time_globalization += ic_now() - t0;
      return IC_SQP_LINE_SEARCH;
    }
  }
  if (!f_type) ic_sqp_filter_add(sqp, (1 - IC_GAMMA_THETA) * theta, phi - IC_GAMMA_PHI * theta);
  ic_sqp_accept(sqp, alpha);
  sqp->last_alpha = alpha;
  sqp->stats.time_globalization += ic_now() - t0;
  return IC_SQP_SOLVED;
}

IC_STATIC void ic_sqp_keep_good(ic_sqp* sqp) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(q->nx, s->x, s->x_good);
    ic_copy(q->nu, s->u, s->u_good);
    ic_copy(q->nxn, s->lam, s->lam_good);
    ic_copy(q->nc, s->mu, s->mu_good);
  }
  sqp->have_good = 1;
}

/* After a failure: back to the last good solution (the caller falls back to its guess when
 * there is none). Returns 1 if there was one. */
IC_STATIC int ic_sqp_recover(ic_sqp* sqp) {
  int k;
  if (!sqp->have_good) return 0;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_copy(q->nx, s->x_good, s->x);
    ic_copy(q->nu, s->u_good, s->u);
    ic_copy(q->nxn, s->lam_good, s->lam);
    ic_copy(q->nc, s->mu_good, s->mu);
  }
  return 1;
}

/* The iterate and multipliers shifted by one stage (a hot start of a closed loop whose sample
 * time is one interval); the last stage keeps its values. */
IC_STATIC void ic_sqp_shift(ic_sqp* sqp) {
  int k;
  for (k = 0; k < sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_sqp_stage* n = &sqp->stages[k + 1];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_qp_stage* qn = &sqp->qp.stages[k + 1];
    if (q->nx == qn->nx) ic_copy(q->nx, n->x, s->x);
    if (q->nu == qn->nu) ic_copy(q->nu, n->u, s->u);
    if (q->nxn == qn->nxn && k + 1 < sqp->N) ic_copy(q->nxn, n->lam, s->lam);
    if (q->nc == qn->nc) ic_copy(q->nc, n->mu, s->mu);
  }
}

IC_STATIC void ic_sqp_reset_multipliers(ic_sqp* sqp) {
  int k;
  for (k = 0; k <= sqp->N; ++k) {
    ic_sqp_stage* s = &sqp->stages[k];
    const ic_qp_stage* q = &sqp->qp.stages[k];
    ic_fill(q->nxn, 0.0, s->lam);
    ic_fill(q->nc, 0.0, s->mu);
    ic_fill(q->nc, 0.0, sqp->qp.stages[k].mu);
    {
      int c;
      for (c = 0; c < q->nc; ++c) sqp->qp.stages[k].active[c] = 0;
    }
  }
  sqp->warm_qp = 0;
}

/* ---- the solve ---- */

IC_STATIC void ic_sqp_clear_stats(ic_sqp* sqp) {
  ic_sqp_stats* st = &sqp->stats;
  st->iterations = st->qp_iterations = 0;
  st->time_derivatives = st->time_qp = st->time_globalization = 0.0;
  st->primal = st->dual = st->complementarity = HUGE_VAL;
  st->regularization = 0.0;
  sqp->multiplier_max = 0.0;
  sqp->filter_size = 0;
  sqp->theta_max = HUGE_VAL;
}

/* Parameters, bounds, a finite start within its bounds, its linearization and residuals */
IC_STATIC int ic_sqp_start(ic_sqp* sqp, const double* p) {
  int k, status;
  if ((status = ic_sqp_load(sqp, p)) != IC_SQP_SOLVED) return status;
  for (k = 0; k <= sqp->N; ++k) {
    const ic_qp_stage* q = &sqp->qp.stages[k];
    const ic_sqp_stage* s = &sqp->stages[k];
    if (!ic_all_finite(q->nx, s->x) || !ic_all_finite(q->nu, s->u) ||
        !ic_all_finite(q->nxn, s->lam) || !ic_all_finite(q->nc, s->mu)) {
      return IC_SQP_NOT_FINITE;
    }
  }
  ic_sqp_project(sqp);
  if ((status = ic_sqp_relinearize(sqp)) == IC_SQP_SOLVED) {
    double cost, theta = ic_sqp_infeasibility(sqp, 0, &cost);
    sqp->theta_max = 1e4 * ic_max(1.0, theta);
  }
  return status;
}

IC_STATIC int ic_sqp_relinearize(ic_sqp* sqp) {
  int k, status;
  ic_sqp_stats* st = &sqp->stats;
  if ((status = ic_sqp_linearize(sqp)) != IC_SQP_SOLVED) return status;
  st->objective = 0.0;
  for (k = 0; k <= sqp->N; ++k) st->objective += sqp->stages[k].l;
  if (!(st->objective - st->objective == 0.0)) return IC_SQP_NOT_FINITE;
  ic_sqp_residuals(sqp);
  return IC_SQP_SOLVED;
}

/* One step: the QP, then the line search (or, in real-time iterations, the full step) */
IC_STATIC int ic_sqp_step(ic_sqp* sqp, int full_step) {
  int status;
  if ((status = ic_sqp_hessian(sqp)) != IC_SQP_SOLVED) return status;
  ic_sqp_qp_vectors(sqp);
  status = ic_sqp_step_qp(sqp);
  if (status == IC_QP_INFEASIBLE) return IC_SQP_INFEASIBLE;
  if (status != IC_QP_SOLVED && status != IC_QP_MAX_ITER)
    return status == IC_QP_NOT_FINITE ? IC_SQP_NOT_FINITE : IC_SQP_ERROR;
  if (!full_step) return ic_sqp_line_search(sqp);
  if ((status = ic_sqp_evaluate_trial(sqp, 1.0)) != IC_SQP_SOLVED) return status;
  ic_sqp_accept(sqp, 1.0);
  return IC_SQP_SOLVED;
}

/* Solve from the iterate in the stages (the caller put the start there) with parameters p;
 * the iterate ends at the last accepted point. */
IC_STATIC int ic_sqp_solve(ic_sqp* sqp, const double* p) {
  int it, status;
  double start = ic_now();
  ic_sqp_clear_stats(sqp);
  status = ic_sqp_start(sqp, p);
  sqp->last_alpha = 0.0;
  sqp->last_qp_status = 0;
  for (it = 0; status == IC_SQP_SOLVED; ++it) {
    sqp->stats.iterations = it;
    if (sqp->options.print_level > 0 && sqp->print) {
      if (it == 0) sqp->print("  it      objective     primal       dual       comp  alpha"
                              "    reg   qp    qp its\n");
      sqp->print("%4d %14.8e %10.3e %10.3e %10.3e %6.4f %6.0e %4d %6d\n", it,
                 sqp->stats.objective, sqp->stats.primal, sqp->stats.dual,
                 sqp->stats.complementarity, sqp->last_alpha, sqp->stats.regularization,
                 sqp->last_qp_status, sqp->stats.qp_iterations);
    }
    if (ic_sqp_converged(sqp)) break;
    if (it >= sqp->options.max_iter) {
      status = IC_SQP_MAX_ITER;
      break;
    }
    if (sqp->options.max_time > 0 && ic_now() - start > sqp->options.max_time) {
      status = IC_SQP_TIME;
      break;
    }
    if ((status = ic_sqp_step(sqp, 0)) == IC_SQP_SOLVED) status = ic_sqp_relinearize(sqp);
  }
  if (status == IC_SQP_SOLVED) ic_sqp_keep_good(sqp);
  return sqp->stats.status = status;
}

/* Real-time iterations, in two phases: prepare linearizes at the iterate before the
 * measurement is known (with the parameters then); feedback, once x_current is in p, updates
 * stage 0's bounds, solves the QP and takes the full step: the latency is the QP alone.
 * The status is IC_SQP_RTI (one step, not a claim of convergence), or IC_SQP_SOLVED when the
 * prepared point already met the tolerances. */
IC_STATIC int ic_sqp_prepare(ic_sqp* sqp, const double* p) {
  ic_sqp_clear_stats(sqp);
  return sqp->stats.status = ic_sqp_start(sqp, p);
}

IC_STATIC int ic_sqp_feedback(ic_sqp* sqp, const double* p) {
  int status;
  ic_sqp_stage* s = &sqp->stages[0];
  if (sqp->stats.status != IC_SQP_SOLVED) return sqp->stats.status;
  ic_ocp_parameters(sqp->ctx, 0, p, s->ps);
  if (ic_ocp_bounds(sqp->ctx, 0, s->ps, s->lbx, s->ubx, s->lbu, s->ubu, s->lg, s->ug))
    return sqp->stats.status = IC_SQP_ERROR;
  status = ic_sqp_step(sqp, 1);
  if (status == IC_SQP_SOLVED) {
    sqp->stats.iterations = 1;
    status = IC_SQP_RTI;
  }
  return sqp->stats.status = status;
}

/* ---- memory ---- */

IC_STATIC int ic_sqp_setup(ic_sqp* sqp, int N, const int* nx, const int* nu, const int* ng,
                           int nps, ic_sqp_stage* stages, ic_qp_stage* qp_stages,
                           ic_lq_stage* lq_stages, ic_arena* a) {
  int k;
  sqp->N = N;
  sqp->stages = stages;
  sqp->options.tol_stationarity = 1e-8;
  sqp->options.tol_feasibility = 1e-8;
  sqp->options.tol_complementarity = 1e-8;
  sqp->options.max_iter = 50;
  sqp->options.max_time = 0.0;
  sqp->options.rti = 0;
  sqp->options.hessian = 1;
  sqp->options.shift = 0;
  sqp->options.print_level = 0;
  sqp->print = 0;
  sqp->have_good = sqp->warm_qp = 0;
  sqp->reg_last = 0.0;
  if (ic_qp_setup(&sqp->qp, N, nx, nu, ng, qp_stages, lq_stages, a) != 0) return -1;
  for (k = 0; k <= N; ++k) {
    ic_sqp_stage* s = &stages[k];
    int n = nx[k], u = nu[k], nn = k < N ? nx[k + 1] : 0, g = ng[k], nc = n + u + g;
    s->x = ic_take(a, n);
    s->u = ic_take(a, u);
    s->ps = ic_take(a, nps);
    s->x_try = ic_take(a, n);
    s->u_try = ic_take(a, u);
    s->F = ic_take(a, nn);
    s->g = ic_take(a, g);
    s->F_try = ic_take(a, nn);
    s->g_try = ic_take(a, g);
    s->lam = ic_take(a, nn);
    s->mu = ic_take(a, nc);
    s->lbx = ic_take(a, n);
    s->ubx = ic_take(a, n);
    s->lbu = ic_take(a, u);
    s->ubu = ic_take(a, u);
    s->lg = ic_take(a, g);
    s->ug = ic_take(a, g);
    s->x_good = ic_take(a, n);
    s->u_good = ic_take(a, u);
    s->lam_good = ic_take(a, nn);
    s->mu_good = ic_take(a, nc);
    s->dx0 = ic_take(a, n);
    s->du0 = ic_take(a, u);
    s->lam0 = ic_take(a, n);
    s->mu0 = ic_take(a, nc);
  }
  return a->failed ? -1 : 0;
}
