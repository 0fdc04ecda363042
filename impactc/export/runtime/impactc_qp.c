/* impactc runtime: a structure-exploiting QP solver over the generalized Riccati recursion.
 *
 *   minimize   sum_k 1/2 [u;x]' [R S; S' Q] [u;x] + r'u + q'x
 *   subject to x_{k+1} = A_k x_k + B_k u_k + b_k
 *              lbu <= u_k <= ubu,  lbx <= x_k <= ubx,  lg <= D u_k + C x_k <= ug
 *
 * Every bound and row is an "entry" of its stage (u's bounds, x's, then the rows); one whose
 * bounds are equal is an equality and goes to the recursion exactly. The inequalities are
 * solved by either
 *   - the active set: the entries of a guessed active set become equalities, one recursion
 *     solves the problem exactly, and the signs of the multipliers and the other entries'
 *     feasibility verify it (a primal-dual active-set update if not, a few times). From the last
 *     solution's active set, as in a warm closed loop, this is one or two recursions. An
 *     update whose joins make the set inconsistent (the states' bounds that the free
 *     controls cannot all meet: the cart pendulum's transient, where its position and force
 *     bounds join at once) is taken back in part: first its controls' joins, then all of
 *     them (what is left of a consistent set is consistent), instead of falling back to the
 *     interior point;
 *   - a primal-dual interior-point method (Mehrotra's predictor-corrector: one factorization,
 *     two solves per iteration) when the active set is not known, whose solution is then
 *     polished by the active set it identifies.
 * An entry can be soft (its weight soft[c] > 0): its bounds then hold up to slacks that cost
 * soft[c] per unit in the objective, eliminated entry by entry inside the interior point (the
 * l1 elastic mode of an SQP whose QP has no solution: with every entry but u's bounds and x_0
 * soft, a QP always has one).
 * Multipliers follow CasADi's convention: positive at an upper bound, negative at a lower. */

#include "impactc_shared.h"

IC_SHARED ic_real ic_entry_value(const ic_qp_stage* s, int c, const ic_real* u, const ic_real* x) {
  int j;
  ic_real v;
  if (c < s->nu) return u[c];
  if (c < s->nu + IC_NX(s->nx)) return x[c - s->nu];
  c -= s->nu + IC_NX(s->nx);
  v = 0.0;
  for (j = 0; j < s->nu; ++j) v += s->D[c + j * s->ng] * u[j];
  for (j = 0; j < IC_NX(s->nx); ++j) v += s->C[c + j * s->ng] * x[j];
  return v;
}

/* g_u += w * d(entry)/du, g_x += w * d(entry)/dx */
IC_STATIC void ic_entry_add(const ic_qp_stage* s, int c, ic_real w, ic_real* gu, ic_real* gx) {
  int j;
  if (c < s->nu) {
    gu[c] += w;
    return;
  }
  if (c < s->nu + IC_NX(s->nx)) {
    gx[c - s->nu] += w;
    return;
  }
  c -= s->nu + IC_NX(s->nx);
  for (j = 0; j < s->nu; ++j) gu[j] += w * s->D[c + j * s->ng];
  for (j = 0; j < IC_NX(s->nx); ++j) gx[j] += w * s->C[c + j * s->ng];
}

/* the recursion's Hessian blocks += w * J_c' J_c */
IC_STATIC void ic_entry_add_hessian(const ic_qp_stage* s, int c, ic_real w, ic_lq_stage* l) {
  int i, j, nu = s->nu, nx = IC_NX(s->nx), ng = s->ng;
  if (c < nu) {
    l->R[c + c * nu] += w;
    return;
  }
  if (c < nu + nx) {
    l->Q[(c - nu) + (c - nu) * nx] += w;
    return;
  }
  c -= nu + nx;
  for (j = 0; j < nu; ++j) {
    ic_real dj = w * s->D[c + j * ng];
    for (i = 0; i < nu; ++i) l->R[i + j * nu] += s->D[c + i * ng] * dj;
  }
  for (j = 0; j < nx; ++j) {
    ic_real cj = w * s->C[c + j * ng];
    for (i = 0; i < nu; ++i) l->S[i + j * nu] += s->D[c + i * ng] * cj;
    for (i = 0; i < nx; ++i) l->Q[i + j * nx] += s->C[c + i * ng] * cj;
  }
}

/* row `row` of the recursion's equality rows = J_c (its right-hand side is set apart) */
IC_STATIC void ic_entry_row(const ic_qp_stage* s, int c, ic_lq_stage* l, int ld, int row) {
  int j, nu = s->nu, nx = IC_NX(s->nx);
  for (j = 0; j < nu; ++j) l->Eu[row + j * ld] = 0.0;
  for (j = 0; j < nx; ++j) l->Ex[row + j * ld] = 0.0;
  if (c < nu) {
    l->Eu[row + c * ld] = 1.0;
  } else if (c < nu + nx) {
    l->Ex[row + (c - nu) * ld] = 1.0;
  } else {
    c -= nu + nx;
    for (j = 0; j < nu; ++j) l->Eu[row + j * ld] = s->D[c + j * s->ng];
    for (j = 0; j < nx; ++j) l->Ex[row + j * ld] = s->C[c + j * s->ng];
  }
}

/* Classify the entries by their bounds; crossed bounds make the problem infeasible (a soft
 * entry's bounds may be equal: it is two-sided then). */
IC_STATIC int ic_qp_classify(ic_qp* qp) {
  int k, c;
  qp->any_soft = 0;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      ic_real lo = s->lb[c], hi = s->ub[c];
      int kind = 0;
      if (lo != lo || hi != hi) return IC_QP_NOT_FINITE;
      if (lo > hi) return IC_QP_INFEASIBLE;
      if (lo == hi && !(s->soft[c] > 0)) kind = IC_IS_EQUAL;
      else {
        if (lo > -IC_INF) kind |= IC_HAS_LOWER;
        if (hi < IC_INF) kind |= IC_HAS_UPPER;
        if (kind && s->soft[c] > 0) {
          kind |= IC_IS_SOFT;
          qp->any_soft = 1;
        }
      }
      s->kind[c] = kind;
    }
  }
  return IC_QP_SOLVED;
}

/* The interior point's Hessian weight of one side: z / t for a hard side; for a soft one, the
 * slack eliminated: z / (t + z s / w) */
IC_STATIC ic_real ic_side_weight(const ic_qp_stage* s, int c, int side) {
  ic_real t = s->t[side][c], z = s->z[side][c];
  if (s->kind[c] & IC_IS_SOFT) return z / (t + z * s->s[side][c] / s->w[side][c]);
  return z / t;
}

/* Is entry c a row of the active set's recursion: an equality, or active? */
IC_INLINE int ic_is_active_row(const ic_qp_stage* s, int c) {
  return s->kind[c] & IC_IS_EQUAL || s->active[c];
}

/* The QP's matrices into the recursion; Hessian terms of the interior point (weights sig)
 * and the equality rows of the active set (or the true equalities only). */
IC_STATIC void ic_qp_load_matrices(ic_qp* qp, int use_active, int use_barrier) {
  int k, c;
  if (!use_active || use_barrier) qp->factored = 0;  /* other matrices, or other rows */
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    if (use_barrier) {
      l->R = s->lq_R;
      l->S = s->lq_S;
      l->Q = s->lq_Q;
      l->r = s->lq_r;
      l->q = s->lq_q;
      l->b = s->lq_b;
      ic_copy(s->nu * s->nu, s->R, l->R);
      ic_copy(s->nu * IC_NX(s->nx), s->S, l->S);
      ic_copy(IC_NX(s->nx) * IC_NX(s->nx), s->Q, l->Q);
    } else {  /* the recursion reads, never writes, these */
      l->R = s->R;
      l->S = s->S;
      l->Q = s->Q;
      l->r = s->r;
      l->q = s->q;
      l->b = s->b;
    }
    l->ne = 0;
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      if (use_active ? ic_is_active_row(s, c) : kind & IC_IS_EQUAL) {
        ic_entry_row(s, c, l, qp->lq.ld_rows, l->ne);
        ++l->ne;
      } else if (use_barrier && kind) {
        ic_real w = 0.0;
        int side;
        for (side = 0; side < 2; ++side) if (kind & (1 << side)) w += ic_side_weight(s, c, side);
        ic_entry_add_hessian(s, c, w, l);
      }
    }
  }
}

/* ---- the active set ---- */

/* The last stage whose rows (its equalities and active entries) are not those of the
 * recursion's factorization, all of them (N) where it holds none of this QP's, -1 for none;
 * the rows of the factorization to come are noted. An update of the active set near x_0,
 * where MPC's changes mostly are, then refactors the stages up to it alone. */
IC_STATIC int ic_qp_last_changed(ic_qp* qp) {
  int k, c, last = qp->factored ? -1 : qp->N;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      int row = ic_is_active_row(s, c);
      if (row != s->factored[c]) {
        s->factored[c] = row;
        if (k > last) last = k;
      }
    }
  }
  return last;
}

/* Solve with the active entries as equalities (no barrier): the exact solution if the
 * active set is right. The primal and multipliers go to the stages. */
IC_STATIC int ic_qp_solve_active(ic_qp* qp) {
  int k, c, status, last;
  ic_qp_load_matrices(qp, 1, 0);
  last = ic_qp_last_changed(qp);
  qp->stats.stages_factored += last + 1;
  status = last >= 0 ? ic_lq_factor_from(&qp->lq, last, 0) : IC_OK;
  qp->factored = status == IC_OK;
  if (status != IC_OK) return status == IC_NOT_CONVEX ? IC_QP_NOT_CONVEX : IC_QP_INFEASIBLE;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    int row = 0;
    for (c = 0; c < s->nc; ++c) {
      if (s->kind[c] & IC_IS_EQUAL) l->e[row++] = -s->lb[c];
      else if (s->active[c]) l->e[row++] = -(s->active[c] == IC_AT_LOWER ? s->lb[c] : s->ub[c]);
    }
  }
  if ((status = ic_lq_solve(&qp->lq)) != IC_OK) return IC_QP_INFEASIBLE;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    int row = 0;
    ic_copy(s->nu, l->u, s->u);
    ic_copy(IC_NX(s->nx), l->x, s->x);
    ic_copy(IC_NX(s->nx), l->lam, s->lam);
    for (c = 0; c < s->nc; ++c) {
      s->mu[c] = ic_is_active_row(s, c) ? l->mu[row++] : 0.0;
    }
  }
  return IC_QP_SOLVED;
}

/* Is the solution of the active set optimal (feasible, multipliers of the right sign)? Else
 * update the set: an active entry whose multiplier has the wrong sign leaves, an inactive
 * one that is violated joins. Returns 1 if optimal. */
IC_STATIC int ic_qp_check_active(ic_qp* qp, ic_real tol) {
  int k, c, optimal = 1;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      ic_real y, mu = s->mu[c], scale;
      s->joined[c] = 0;
      if (!kind || kind & IC_IS_EQUAL) continue;
      if (s->active[c] == IC_AT_UPPER && mu < -tol) {
        s->active[c] = 0;
        optimal = 0;
      } else if (s->active[c] == IC_AT_LOWER && mu > tol) {
        s->active[c] = 0;
        optimal = 0;
      } else if (!s->active[c]) {
        y = ic_entry_value(s, c, s->u, s->x);
        scale = 1.0 + fabs(y);
        if (kind & IC_HAS_UPPER && y > s->ub[c] + tol * scale) {
          s->active[c] = IC_AT_UPPER;
          s->joined[c] = 1;
          optimal = 0;
        } else if (kind & IC_HAS_LOWER && y < s->lb[c] - tol * scale) {
          s->active[c] = IC_AT_LOWER;
          s->joined[c] = 1;
          optimal = 0;
        }
      }
    }
  }
  return optimal;
}

/* The stationarity residual of the solution in the stages (its multipliers included),
 * relative to the size of the gradients: the recursion's own solution is verified too, so that
 * a nearly singular active set cannot pass for a solution. */
IC_SHARED ic_real ic_qp_stationarity(ic_qp* qp) {
  int k, c, i;
  ic_real worst = 0.0, scale = 1.0;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_real* gu = s->wrk;
    ic_real* gx = s->wrk + s->nu;
    ic_copy(s->nu, s->r, gu);
    ic_copy(IC_NX(s->nx), s->q, gx);
    scale = ic_max(scale, ic_max(ic_norm_inf(s->nu, s->r), ic_norm_inf(IC_NX(s->nx), s->q)));
    ic_gemv_n(s->nu, s->nu, 1.0, s->R, s->nu, s->u, 1.0, gu);
    ic_gemv_n(s->nu, IC_NX(s->nx), 1.0, s->S, s->nu, s->x, 1.0, gu);
    ic_gemv_t(s->nu, IC_NX(s->nx), 1.0, s->S, s->nu, s->u, 1.0, gx);
    ic_gemv_n(IC_NX(s->nx), IC_NX(s->nx), 1.0, s->Q, IC_NX(s->nx), s->x, 1.0, gx);
    if (k > 0) for (i = 0; i < IC_NX(s->nx); ++i) gx[i] -= s->lam[i];
    if (k < qp->N) {
      const ic_qp_stage* n = &qp->stages[k + 1];
      ic_gemv_t(s->nxn, s->nu, 1.0, s->B, s->nxn, n->lam, 1.0, gu);
      ic_gemv_t(s->nxn, IC_NX(s->nx), 1.0, s->A, s->nxn, n->lam, 1.0, gx);
    }
    for (c = 0; c < s->nc; ++c) if (s->mu[c] != 0.0) ic_entry_add(s, c, s->mu[c], gu, gx);
    worst = ic_max(worst, ic_norm_inf(s->nu + IC_NX(s->nx), s->wrk));
  }
  return worst / scale;
}

/* Take back the last update's joins: the controls' (controls_only) or all. Returns how many. */
IC_STATIC int ic_qp_take_back_joins(ic_qp* qp, int controls_only) {
  int k, c, taken = 0;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    int end = controls_only ? s->nu : s->nc;
    for (c = 0; c < end; ++c) {
      if (!s->joined[c]) continue;
      s->active[c] = s->joined[c] = 0;
      ++taken;
    }
  }
  return taken;
}

IC_STATIC int ic_qp_active_set(ic_qp* qp, int max_iter) {
  int it, status = IC_QP_MAX_ITER, take_back = 0;
  for (it = 0; it < max_iter; ++it) {
    ++qp->stats.active_set_iterations;
    status = ic_qp_solve_active(qp);
    /* inconsistent after an update (the set before it was consistent): the same update
     * without its controls' joins (the states' bounds keep them), else without any join */
    if (status == IC_QP_INFEASIBLE && it > 0 && take_back < 2) {
      int taken = take_back == 0 ? ic_qp_take_back_joins(qp, 1) : 0;
      if (!taken) {
        take_back = 1;
        taken = ic_qp_take_back_joins(qp, 0);
      }
      if (taken) {
        ++take_back;
        ++qp->stats.take_backs;
        continue;
      }
    }
    take_back = 0;
    if (status != IC_QP_SOLVED) return status;
    /* the recursion's solution checked where its factorization was nearly singular (a
     * well-conditioned one solves to about IC_EPS / IC_WELL_CONDITIONED) */
    if (qp->lq.conditioning < IC_WELL_CONDITIONED) {
      ++qp->stats.checks;
      if (!(ic_qp_stationarity(qp) <= 1e3 * qp->options.tol)) return IC_QP_NOT_CONVEX;
    }
    if (ic_qp_check_active(qp, qp->options.tol)) return IC_QP_SOLVED;
    status = IC_QP_MAX_ITER;
  }
  return status;
}

/* ---- the interior point ---- */

/* An entry's two sides: side 0 keeps y - lb >= 0, side 1 ub - y >= 0; g = sign (y - bound) */
static const ic_real ic_side_sign[2] = {1.0, -1.0};

IC_STATIC ic_real ic_side_bound(const ic_qp_stage* s, int c, int side) {
  return side ? s->ub[c] : s->lb[c];
}

/* Residuals at the current point: the recursion's right-hand sides for the Newton step, the
 * stationarity r_d in its gradient, each side's primal residual g + s - t in res. Returns the
 * largest primal residual; *dual the largest stationarity residual. */
IC_STATIC ic_real ic_qp_residuals(ic_qp* qp, ic_real* dual) {
  int k, c, i, side;
  ic_real primal = 0.0;
  *dual = 0.0;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    int row = 0;
    /* stationarity: H v + h + B'lam' + [A'lam' - lam] + J'(nu or z_u - z_l) */
    ic_copy(s->nu, s->r, l->r);
    ic_copy(IC_NX(s->nx), s->q, l->q);
    ic_gemv_n(s->nu, s->nu, 1.0, s->R, s->nu, s->u, 1.0, l->r);
    ic_gemv_n(s->nu, IC_NX(s->nx), 1.0, s->S, s->nu, s->x, 1.0, l->r);
    ic_gemv_t(s->nu, IC_NX(s->nx), 1.0, s->S, s->nu, s->u, 1.0, l->q);
    ic_gemv_n(IC_NX(s->nx), IC_NX(s->nx), 1.0, s->Q, IC_NX(s->nx), s->x, 1.0, l->q);
    if (k > 0) for (i = 0; i < IC_NX(s->nx); ++i) l->q[i] -= s->lam[i];
    if (k < qp->N) {
      const ic_qp_stage* n = &qp->stages[k + 1];
      ic_gemv_t(s->nxn, s->nu, 1.0, s->B, s->nxn, n->lam, 1.0, l->r);
      ic_gemv_t(s->nxn, IC_NX(s->nx), 1.0, s->A, s->nxn, n->lam, 1.0, l->q);
      /* dynamics residual A x + B u + b - x_next */
      ic_copy(s->nxn, s->b, l->b);
      ic_gemv_n(s->nxn, IC_NX(s->nx), 1.0, s->A, s->nxn, s->x, 1.0, l->b);
      ic_gemv_n(s->nxn, s->nu, 1.0, s->B, s->nxn, s->u, 1.0, l->b);
      for (i = 0; i < s->nxn; ++i) {
        l->b[i] -= n->x[i];
        if (fabs(l->b[i]) > primal || l->b[i] != l->b[i]) primal = fabs(l->b[i]);
      }
    }
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      ic_real y;
      if (!kind) continue;
      y = ic_entry_value(s, c, s->u, s->x);
      s->y[c] = y;
      if (kind & IC_IS_EQUAL) {
        ic_entry_add(s, c, s->nu_eq[c], l->r, l->q);
        l->e[row++] = y - s->lb[c];
        if (fabs(y - s->lb[c]) > primal) primal = fabs(y - s->lb[c]);
        continue;
      }
      for (side = 0; side < 2; ++side) {
        ic_real r;
        if (!(kind & (1 << side))) continue;
        ic_entry_add(s, c, -ic_side_sign[side] * s->z[side][c], l->r, l->q);
        r = ic_side_sign[side] * (y - ic_side_bound(s, c, side)) - s->t[side][c];
        if (kind & IC_IS_SOFT) {
          ic_real rs = s->soft[c] - s->z[side][c] - s->w[side][c];
          r += s->s[side][c];
          if (fabs(rs) > *dual) *dual = fabs(rs);
        }
        s->res[side][c] = r;
        if (fabs(r) > primal) primal = fabs(r);
      }
    }
    {
      ic_real d = ic_norm_inf(s->nu, l->r), e = ic_norm_inf(IC_NX(s->nx), l->q);
      if (d > *dual || d != d) *dual = d;
      if (e > *dual || e != e) *dual = e;
    }
  }
  return primal;
}

/* complementarity mu and the number of complementary pairs */
IC_STATIC ic_real ic_qp_mu(const ic_qp* qp, int* count) {
  int k, c, side;
  ic_real sum = 0.0;
  *count = 0;
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      for (side = 0; side < 2; ++side) {
        if (!(s->kind[c] & (1 << side))) continue;
        sum += s->t[side][c] * s->z[side][c];
        ++*count;
        if (s->kind[c] & IC_IS_SOFT) {
          sum += s->s[side][c] * s->w[side][c];
          ++*count;
        }
      }
    }
  }
  return *count ? sum / *count : 0.0;
}

/* One side's complementarity right-hand sides: t z - sigma mu (+ the affine step's product in
 * the corrector), and for a soft side the same for s w */
IC_STATIC void ic_side_targets(const ic_qp_stage* s, int c, int side, ic_real sigma_mu,
                               int corrector, ic_real* rc, ic_real* rc2) {
  *rc = s->t[side][c] * s->z[side][c] - sigma_mu;
  *rc2 = s->s[side][c] * s->w[side][c] - sigma_mu;
  if (corrector) {
    *rc += s->dt[side][c] * s->dz[side][c];
    *rc2 += s->ds[side][c] * s->dw[side][c];
  }
}

/* One side's contribution a to the gradient (with the sign of its g) and its divisor d:
 * dz = -(a + z dg)/d, dg = sign dy. Hard: a = rc + z r, d = t. Soft (the slack s and its
 * multiplier w eliminated): a = rc + z r - z (rc2 + s rs)/w, d = t + z s / w. */
IC_STATIC void ic_side_reduce(const ic_qp_stage* s, int c, int side, ic_real rc, ic_real rc2,
                              ic_real* a, ic_real* d) {
  ic_real t = s->t[side][c], z = s->z[side][c], r = s->res[side][c];
  *a = rc + z * r;
  *d = t;
  if (s->kind[c] & IC_IS_SOFT) {
    ic_real sl = s->s[side][c], w = s->w[side][c], rs = s->soft[c] - z - w;
    *a -= z * (rc2 + sl * rs) / w;
    *d += z * sl / w;
  }
}

/* One Newton solve with the complementarity targets: the recursion takes r_d + J'(the sides'
 * terms) as gradient; the step lands in du, dx, dlam, dnu and every side's dt, dz, ds, dw. */
IC_STATIC int ic_qp_newton(ic_qp* qp, ic_real sigma_mu, int corrector) {
  int k, c, status, row, side;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    ic_real* rd_u = s->wrk;
    ic_real* rd_x = rd_u + s->nu;
    if (!corrector) {  /* keep r_d: the corrector reuses it */
      ic_copy(s->nu, l->r, rd_u);
      ic_copy(IC_NX(s->nx), l->q, rd_x);
    } else {
      ic_copy(s->nu, rd_u, l->r);
      ic_copy(IC_NX(s->nx), rd_x, l->q);
    }
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      ic_real g = 0.0;
      if (!kind || kind & IC_IS_EQUAL) continue;
      for (side = 0; side < 2; ++side) {
        ic_real rc, rc2, a, d;
        if (!(kind & (1 << side))) continue;
        ic_side_targets(s, c, side, sigma_mu, corrector, &rc, &rc2);
        ic_side_reduce(s, c, side, rc, rc2, &a, &d);
        g += ic_side_sign[side] * a / d;
      }
      ic_entry_add(s, c, g, l->r, l->q);
    }
  }
  if ((status = ic_lq_solve(&qp->lq)) != IC_OK) return status;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_lq_stage* l = &qp->lq.stages[k];
    ic_copy(s->nu, l->u, s->du);
    ic_copy(IC_NX(s->nx), l->x, s->dx);
    ic_copy(IC_NX(s->nx), l->lam, s->dlam);
    row = 0;
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      ic_real dy;
      if (!kind) continue;
      if (kind & IC_IS_EQUAL) {
        s->dnu[c] = l->mu[row++];
        continue;
      }
      dy = ic_entry_value(s, c, s->du, s->dx);
      for (side = 0; side < 2; ++side) {
        ic_real rc, rc2, a, d, dg, dz;
        if (!(kind & (1 << side))) continue;
        ic_side_targets(s, c, side, sigma_mu, corrector, &rc, &rc2);
        ic_side_reduce(s, c, side, rc, rc2, &a, &d);
        dg = ic_side_sign[side] * dy;
        dz = -(a + s->z[side][c] * dg) / d;
        s->dz[side][c] = dz;
        if (kind & IC_IS_SOFT) {
          ic_real sl = s->s[side][c], w = s->w[side][c];
          ic_real rs = s->soft[c] - s->z[side][c] - w;
          s->ds[side][c] = (-rc2 - sl * rs + sl * dz) / w;
          s->dw[side][c] = rs - dz;
        } else {
          s->ds[side][c] = s->dw[side][c] = 0.0;
        }
        s->dt[side][c] = dg + s->ds[side][c] + s->res[side][c];
      }
    }
  }
  return IC_OK;
}

/* the largest step in (0, 1] that keeps every t, z, s, w >= (1 - fraction) of its value */
IC_STATIC ic_real ic_qp_step_length(const ic_qp* qp, ic_real fraction) {
  int k, c, side;
  ic_real alpha = 1.0;
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      for (side = 0; side < 2; ++side) {
        if (!(s->kind[c] & (1 << side))) continue;
        if (s->dt[side][c] < 0) alpha = ic_min(alpha, -fraction * s->t[side][c] / s->dt[side][c]);
        if (s->dz[side][c] < 0) alpha = ic_min(alpha, -fraction * s->z[side][c] / s->dz[side][c]);
        if (s->kind[c] & IC_IS_SOFT) {
          if (s->ds[side][c] < 0)
            alpha = ic_min(alpha, -fraction * s->s[side][c] / s->ds[side][c]);
          if (s->dw[side][c] < 0)
            alpha = ic_min(alpha, -fraction * s->w[side][c] / s->dw[side][c]);
        }
      }
    }
  }
  return alpha;
}

/* complementarity after a step of length alpha (for Mehrotra's centering) */
IC_STATIC ic_real ic_qp_mu_after(const ic_qp* qp, ic_real alpha, int count) {
  int k, c, side;
  ic_real sum = 0.0;
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      for (side = 0; side < 2; ++side) {
        if (!(s->kind[c] & (1 << side))) continue;
        sum += (s->t[side][c] + alpha * s->dt[side][c]) *
               (s->z[side][c] + alpha * s->dz[side][c]);
        if (s->kind[c] & IC_IS_SOFT) {
          sum += (s->s[side][c] + alpha * s->ds[side][c]) *
                 (s->w[side][c] + alpha * s->dw[side][c]);
        }
      }
    }
  }
  return count ? sum / count : 0.0;
}

IC_STATIC void ic_qp_take_step(ic_qp* qp, ic_real alpha) {
  int k, c, i, side;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    for (i = 0; i < s->nu; ++i) s->u[i] += alpha * s->du[i];
    for (i = 0; i < IC_NX(s->nx); ++i) {
      s->x[i] += alpha * s->dx[i];
      s->lam[i] += alpha * s->dlam[i];
    }
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      if (kind & IC_IS_EQUAL) s->nu_eq[c] += alpha * s->dnu[c];
      for (side = 0; side < 2; ++side) {
        if (!(kind & (1 << side))) continue;
        s->t[side][c] += alpha * s->dt[side][c];
        s->z[side][c] += alpha * s->dz[side][c];
        if (kind & IC_IS_SOFT) {
          s->s[side][c] += alpha * s->ds[side][c];
          s->w[side][c] += alpha * s->dw[side][c];
        }
      }
    }
  }
}

/* start: the primal point as given (u, x), multipliers zero on the equalities; a side's
 * slack at least 1 (a soft side's l1 slack covers its violation), its multiplier 1 (a soft
 * side's split between z and w, within its weight); a side without a bound has none */
IC_STATIC void ic_qp_start(ic_qp* qp) {
  int k, c, side;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    ic_fill(IC_NX(s->nx), 0.0, s->lam);
    for (c = 0; c < s->nc; ++c) {
      ic_real y = ic_entry_value(s, c, s->u, s->x);
      s->nu_eq[c] = 0.0;
      for (side = 0; side < 2; ++side) {
        ic_real g = ic_side_sign[side] * (y - ic_side_bound(s, c, side));
        s->t[side][c] = 1.0;
        s->z[side][c] = s->s[side][c] = s->w[side][c] = 0.0;
        s->dt[side][c] = s->dz[side][c] = s->ds[side][c] = s->dw[side][c] = 0.0;
        if (!(s->kind[c] & (1 << side))) continue;
        if (s->kind[c] & IC_IS_SOFT) {
          s->s[side][c] = ic_max(-g, 0.0) + 1.0;
          s->t[side][c] = g + s->s[side][c];
          s->z[side][c] = s->w[side][c] = 0.5 * s->soft[c];
        } else {
          s->t[side][c] = ic_max(g, 1.0);
          s->z[side][c] = 1.0;
        }
      }
    }
  }
}

/* An infeasible QP drives the interior point's multipliers up without bound while its primal
 * residual stays; the barrier then makes the recursion's matrices break down too. */
IC_STATIC int ic_qp_diverged(const ic_qp* qp, ic_real scale) {
  int k, c;
  ic_real largest = 0.0;
  for (k = 0; k <= qp->N; ++k) {
    const ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) largest = ic_max(largest, ic_max(s->z[0][c], s->z[1][c]));
  }
  return largest > 1e6 * scale;
}

IC_STATIC int ic_qp_interior_point(ic_qp* qp) {
  int it, count, status, rows_factored = 0;
  ic_real scale = 1.0;
  {
    int k;
    for (k = 0; k <= qp->N; ++k) {
      scale = ic_max(scale, ic_norm_inf(qp->stages[k].nu, qp->stages[k].r));
      scale = ic_max(scale, ic_norm_inf(IC_NX(qp->stages[k].nx), qp->stages[k].q));
      scale = ic_max(scale, ic_norm_inf(qp->stages[k].nc, qp->stages[k].soft));
    }
  }
  ic_qp_start(qp);
  for (it = 0; it < qp->options.max_iter; ++it) {
    ic_real dual, primal, mu, alpha, mu_aff, sigma;
    /* the matrices first: the residuals fill the recursion's vectors */
    ic_qp_load_matrices(qp, 0, 1);
    primal = ic_qp_residuals(qp, &dual);
    mu = ic_qp_mu(qp, &count);
    qp->stats.iterations = it;
    if (primal != primal || dual != dual || mu != mu) {
      return it > 0 && ic_qp_diverged(qp, scale) ? IC_QP_INFEASIBLE : IC_QP_NOT_FINITE;
    }
    /* the residuals' floor is the recursion's accuracy with large barrier terms: they need
     * not go as low as the complementarity; the polish then makes the solution exact */
    if (primal <= 100 * qp->options.tol * scale && dual <= 100 * qp->options.tol * scale &&
        mu <= qp->options.tol * scale) {
      return IC_QP_SOLVED;
    }
    if (primal > qp->options.tol * scale && ic_qp_diverged(qp, 1e6 * scale)) {
      return IC_QP_INFEASIBLE;
    }
    qp->stats.stages_factored += qp->N + 1;
    /* its rows are the equalities in every iteration: after the first, their QR is kept */
    status = ic_lq_factor_from(&qp->lq, qp->N, rows_factored);
    qp->stats.rows_kept += qp->lq.rows_kept;
    rows_factored = status == IC_OK;
    if (status != IC_OK) {
      /* late, the barrier terms span too many orders of magnitude: as far as it goes */
      if (it > 0 && mu <= IC_SQRT_EPS * scale && primal <= 64 * IC_SQRT_EPS * scale)
        return IC_QP_MAX_ITER;
      if (status == IC_NOT_CONVEX && !(it > 0 && ic_qp_diverged(qp, scale))) {
        return IC_QP_NOT_CONVEX;
      }
      return IC_QP_INFEASIBLE;
    }
    if (ic_qp_newton(qp, 0.0, 0) != IC_OK) return IC_QP_INFEASIBLE;
    alpha = ic_qp_step_length(qp, 1.0);
    mu_aff = ic_qp_mu_after(qp, alpha, count);
    sigma = mu > 0 ? ic_pow(mu_aff / mu, 3) : 0.0;
    if (sigma > 1.0) sigma = 1.0;
    if (ic_qp_newton(qp, sigma * mu, 1) != IC_OK) return IC_QP_INFEASIBLE;
    alpha = ic_qp_step_length(qp, 0.995);
    ic_qp_take_step(qp, alpha);
  }
  qp->stats.iterations = qp->options.max_iter;
  {
    ic_real dual, primal;
    ic_qp_load_matrices(qp, 0, 1);
    primal = ic_qp_residuals(qp, &dual);
    if (primal > qp->options.tol * scale && ic_qp_diverged(qp, scale)) return IC_QP_INFEASIBLE;
  }
  return IC_QP_MAX_ITER;
}

/* The interior point's multipliers, and the active set it points at */
IC_STATIC void ic_qp_from_interior_point(ic_qp* qp) {
  int k, c;
  for (k = 0; k <= qp->N; ++k) {
    ic_qp_stage* s = &qp->stages[k];
    for (c = 0; c < s->nc; ++c) {
      int kind = s->kind[c];
      s->active[c] = 0;
      if (kind & IC_IS_EQUAL) {
        s->mu[c] = s->nu_eq[c];
        continue;
      }
      s->mu[c] = s->z[1][c] - s->z[0][c];
      if (kind & IC_HAS_LOWER && s->z[0][c] > s->t[0][c]) s->active[c] = IC_AT_LOWER;
      if (kind & IC_HAS_UPPER && s->z[1][c] > s->t[1][c]) s->active[c] = IC_AT_UPPER;
    }
  }
}

static const ic_qp_stats ic_qp_no_stats = {0, 0, 0, 0, 0, 0, 0, 0};

/* Solve the QP. warm: start from the active set in the stages (the last solution's); else
 * from the interior point. The point in u, x is where the interior point starts. */
IC_SHARED int ic_qp_solve(ic_qp* qp, int warm) {
  int status, k;
  qp->stats = ic_qp_no_stats;
  qp->factored = 0;  /* new data */
  if ((status = ic_qp_classify(qp)) != IC_QP_SOLVED) return status;
  if (warm && !qp->any_soft) {
    status = ic_qp_active_set(qp, qp->options.max_active_set);
    if (status == IC_QP_SOLVED) return qp->stats.verified = 1, status;
  }
  /* the interior point from the given primal point (the caller's: 0 in an SQP's step) */
  for (k = 0; k <= qp->N; ++k) {
    ic_fill(qp->stages[k].nu, 0.0, qp->stages[k].u);
    ic_fill(IC_NX(qp->stages[k].nx), 0.0, qp->stages[k].x);
  }
  qp->stats.used_ipm = 1;
  status = ic_qp_interior_point(qp);
  if (status == IC_QP_INFEASIBLE && !qp->any_soft) {
    /* Along a direction of negative curvature the interior point wanders off as it does on
     * an infeasible problem: where the reduced Hessian (the equalities only) is not positive
     * definite, say so, as the caller can regularize. */
    ic_qp_load_matrices(qp, 0, 0);
    if (ic_lq_factor(&qp->lq) == IC_NOT_CONVEX) return IC_QP_NOT_CONVEX;
  }
  if (status != IC_QP_SOLVED && status != IC_QP_MAX_ITER) return status;
  ic_qp_from_interior_point(qp);
  if (qp->any_soft) return status;  /* the active set knows no slacks: no polish */
  {
    /* polish: the identified active set, solved exactly and verified; else the interior
     * point's solution, saved in the step arrays meanwhile */
    int ipm_status = status;
    for (k = 0; k <= qp->N; ++k) {
      ic_qp_stage* s = &qp->stages[k];
      ic_copy(s->nu, s->u, s->du);
      ic_copy(IC_NX(s->nx), s->x, s->dx);
      ic_copy(IC_NX(s->nx), s->lam, s->dlam);
      ic_copy(s->nc, s->mu, s->dnu);
    }
    if (ic_qp_active_set(qp, 3) == IC_QP_SOLVED) return qp->stats.verified = 1, IC_QP_SOLVED;
    for (k = 0; k <= qp->N; ++k) {
      ic_qp_stage* s = &qp->stages[k];
      ic_copy(s->nu, s->du, s->u);
      ic_copy(IC_NX(s->nx), s->dx, s->x);
      ic_copy(IC_NX(s->nx), s->dlam, s->lam);
      ic_copy(s->nc, s->dnu, s->mu);
    }
    return ipm_status;
  }
}

/* ---- memory ---- */

IC_SHARED int ic_qp_setup(ic_qp* qp, int N, const int* nx, const int* nu, const int* ng,
                          ic_qp_stage* stages, ic_lq_stage* lq_stages, ic_arena* a) {
  int k, ne_max = 1;
  for (k = 0; k <= N; ++k) {
    int nc = nu[k] + nx[k] + ng[k];
    if (nc > ne_max) ne_max = nc;
  }
  qp->N = N;
  qp->stages = stages;
  qp->options.max_iter = 50;
  /* a warm start's active-set iterations before the interior point: in the cart pendulum's
   * transient its QPs take 7 to 10 (each one factorization), where the interior point's
   * fallback takes 14 and a polish; 6 sent most of them there (2.14 QP iterations a step in
   * its 300-step loop at N 40, 1.86 with 10) */
  qp->options.max_active_set = 10;
  qp->options.tol = IC_QP_TOL_DEFAULT;
  qp->any_soft = 0;
  qp->factored = 0;
  if (ic_lq_setup(&qp->lq, N, nx, nu, ne_max, lq_stages, a) != 0) return -1;
  for (k = 0; k <= N; ++k) {
    ic_qp_stage* s = &stages[k];
    int n = nx[k], u = nu[k], nn = k < N ? nx[k + 1] : 0, g = ng[k], nc = u + n + g;
    s->nx = n;
    s->nu = u;
    s->nxn = nn;
    s->ng = g;
    s->nc = nc;
#define IC_QP_TAKE(name, size) s->name = ic_take(a, size);
#define IC_QP_TAKE2(name, side, size) s->name[side] = ic_take(a, size);
#define IC_QP_TAKE_INT(name, size) s->name = ic_take_int(a, size);
    IC_QP_STAGE_ARRAYS(IC_QP_TAKE, IC_QP_TAKE2, n, u, g, nn, nc)
    IC_QP_STAGE_INT_ARRAYS(IC_QP_TAKE_INT, n, u, g, nn, nc)
#undef IC_QP_TAKE
#undef IC_QP_TAKE2
#undef IC_QP_TAKE_INT
    s->B = s->A + nn * n;
    /* the recursion reads the dynamics where the QP keeps them (neither writes them) */
    lq_stages[k].A = s->A;
    lq_stages[k].B = s->B;
    s->lq_R = lq_stages[k].R;
    s->lq_S = lq_stages[k].S;
    s->lq_Q = lq_stages[k].Q;
    s->lq_r = lq_stages[k].r;
    s->lq_q = lq_stages[k].q;
    s->lq_b = lq_stages[k].b;
    for (n = 0; n < nc; ++n) {
      s->active[n] = s->joined[n] = 0;
      s->soft[n] = 0.0;
    }
  }
  return a->failed ? -1 : 0;
}
