/* impactc runtime: a generalized Riccati recursion for equality-constrained stage LQ problems.
 *
 *   minimize   sum_k 1/2 [u;x]' [R S; S' Q] [u;x] + r'u + q'x
 *   subject to x_{k+1} = A_k x_k + B_k u_k + b_k            (k = 0..N-1)
 *              Eu_k u_k + Ex_k x_k + e_k = 0                 (k = 0..N, ne_k rows)
 *
 * x_0 is a variable like any other; "x_0 = x_current" is a set of rows of stage 0. Rows that a
 * stage's u cannot satisfy are propagated to the stage before as a constraint on its state
 * (a constraint-to-go, as in Laine and Tomlin's constrained LQR, and in FATROP's generalized
 * Riccati); a stage's u is split by a QR factorization with column pivoting into the part the
 * rows fix and the part the cost chooses. So terminal constraints and a fixed x_0 are exact,
 * with no penalty, and the recursion stays linear in N.
 *
 * factor() needs the matrices only; solve() the vectors: an interior-point method factors once
 * per iteration and solves twice (predictor, corrector). */

#include "impactc_shared.h"

/* ---- factor: the matrices, backward ---- */

/* Stack this stage's rows with the constraint-to-go of the next one:
 * Gu = [Eu; H' B], Gx = [Ex; H' A] (the next stage's H, mh x nxn). Gu' goes to s->Fu (nu x m),
 * Gx to gx (m x nx, leading dimension m). */
IC_STATIC void ic_stack_rows(const ic_lq_stage* s, const ic_lq_stage* next, int ld_rows,
                          ic_real* gx) {
  int i, j, m = s->m;
  for (i = 0; i < s->ne; ++i) {
    for (j = 0; j < s->nu; ++j) s->Fu[j + i * s->nu] = s->Eu[i + j * ld_rows];
    for (j = 0; j < IC_NX(s->nx); ++j) gx[i + j * m] = s->Ex[i + j * ld_rows];
  }
  if (next && next->mh > 0) {
    /* (H B)' = B' H': nu x mh; H A: mh x nx */
    for (i = 0; i < next->mh; ++i) {
      for (j = 0; j < s->nu; ++j) {
        int l;
        ic_real v = 0.0;
        for (l = 0; l < s->nxn; ++l) v += next->H[i + l * IC_NX(next->nx)] * s->B[l + j * s->nxn];
        s->Fu[j + (s->ne + i) * s->nu] = v;
      }
      for (j = 0; j < IC_NX(s->nx); ++j) {
        int l;
        ic_real v = 0.0;
        for (l = 0; l < s->nxn; ++l) v += next->H[i + l * IC_NX(next->nx)] * s->A[l + j * s->nxn];
        gx[s->ne + i + j * m] = v;
      }
    }
  }
}

/* The rows that u cannot satisfy, W' Gx with W = perm [-X12; I], compressed to the
 * independent ones (the next-earlier stage sees at most nx of them). */
IC_STATIC int ic_propagate(ic_lq_stage* s, const ic_real* gx, ic_real* work,
                           ic_real* conditioning) {
  int i, j, l, m = s->m, r = s->rank, nrest = m - r;
  ic_real* t = work;  /* the propagated rows, transposed: nx x nrest */
  for (i = 0; i < nrest; ++i) {
    for (j = 0; j < IC_NX(s->nx); ++j) {
      ic_real v = gx[s->perm[r + i] + j * m];
      for (l = 0; l < r; ++l) v -= s->X12[l + i * s->nu] * gx[s->perm[l] + j * m];
      t[j + i * IC_NX(s->nx)] = v;
    }
  }
  if (nrest == 0 || IC_NX(s->nx) == 0) {
    s->mh = 0;
    s->rank_h = 0;
    return nrest;
  }
  {
    ic_real* tau = t + IC_NX(s->nx) * nrest;
    ic_real* w = tau + (IC_NX(s->nx) < nrest ? IC_NX(s->nx) : nrest) + 1;
    ic_real norm = 0.0;
    int rk;
    for (i = 0; i < IC_NX(s->nx) * nrest; ++i) if (fabs(t[i]) > norm) norm = fabs(t[i]);
    if (norm == 0.0) {
      rk = 0;
      for (i = 0; i < nrest; ++i) s->perm_h[i] = i;
    } else {
      /* copy before the QR: the kept rows are the original ones, not R's */
      ic_real* keep = w + 2 * nrest;
      ic_copy(IC_NX(s->nx) * nrest, t, keep);
      rk = ic_geqp3(IC_NX(s->nx), nrest, t, IC_NX(s->nx), s->perm_h, tau, w, IC_RANK_TOL);
      ic_kept_pivots(t, IC_NX(s->nx), rk, conditioning);
      for (i = 0; i < rk; ++i) {
        for (j = 0; j < IC_NX(s->nx); ++j)
          s->H[i + j * IC_NX(s->nx)] = keep[j + s->perm_h[i] * IC_NX(s->nx)];
      }
      /* dependent rows: coefficients C3 = R11^-1 R12 (rk x (nrest - rk)) */
      for (j = 0; j < nrest - rk; ++j) {
        for (i = 0; i < rk; ++i) s->C3[i + j * IC_NX(s->nx)] = t[i + (rk + j) * IC_NX(s->nx)];
        ic_trsv_un(rk, t, IC_NX(s->nx), s->C3 + j * IC_NX(s->nx));
      }
    }
    s->mh = rk;
    s->rank_h = rk;
  }
  return nrest;
}

/* Is every row of the stage a bound of one control (a unit row in u, none in x), with no
 * row propagated from the next stage? The controls' bounds of MPC, the common case: those
 * controls are fixed and the others solved by a plain Cholesky. perm gets the fixed controls
 * (row i fixes control perm[i]), perm_h the free ones. */
IC_STATIC int ic_box_rows(ic_lq_stage* s, const ic_lq_stage* next, int ld_rows) {
  int i, j, nfree = 0;
  if (next && next->mh > 0) return 0;
  for (j = 0; j < s->nu; ++j) s->perm_h[j] = 1;  /* free until a row fixes it */
  for (i = 0; i < s->ne; ++i) {
    int hit = -1;
    for (j = 0; j < IC_NX(s->nx); ++j) if (s->Ex[i + j * ld_rows] != 0.0) return 0;
    for (j = 0; j < s->nu; ++j) {
      ic_real v = s->Eu[i + j * ld_rows];
      if (v == 0.0) continue;
      if (v != 1.0 || hit >= 0) return 0;
      hit = j;
    }
    if (hit < 0 || !s->perm_h[hit]) return 0;
    s->perm_h[hit] = 0;
    s->perm[i] = hit;
  }
  for (j = 0; j < s->nu; ++j) if (s->perm_h[j]) s->perm_h[nfree++] = j;
  s->rank = s->ne;  /* the fixed ones */
  return 1;
}

/* The fast path's factor: K = -Quu_FF^-1 Qux_F on the free controls F, 0 on the fixed */
IC_STATIC int ic_factor_box(ic_lq_stage* s, ic_real* conditioning) {
  int nu = s->nu, nx = IC_NX(s->nx), nf = nu - s->rank, a, b, j;
  for (b = 0; b < nf; ++b)
    for (a = 0; a < nf; ++a) s->Lyy[a + b * nf] = s->Quu[s->perm_h[a] + s->perm_h[b] * nu];
  if (nf > 0 && ic_potrf(nf, s->Lyy, nf, conditioning)) return IC_NOT_CONVEX;
  ic_fill(nu * nx, 0.0, s->K);
  for (j = 0; j < nx; ++j) {
    ic_real* col = s->X12;  /* scratch: nf entries */
    for (a = 0; a < nf; ++a) col[a] = -s->Qux[s->perm_h[a] + j * nu];
    ic_potrs(nf, s->Lyy, nf, col);
    for (a = 0; a < nf; ++a) s->K[s->perm_h[a] + j * nu] = col[a];
  }
  return IC_OK;
}

/* The part of K that the rows fix: u = G x + ..., G = Q1 Ka, the rows fixing Q1'u = Ka x
 * (Ka = -R11'^-1 (perm' Gx)[0:r]); work: r x nx */
IC_STATIC void ic_rows_gain(ic_lq_stage* s, const ic_real* gx, ic_real* Ka) {
  int i, j, nu = s->nu, nx = IC_NX(s->nx);
  ic_fill(nu * nx, 0.0, s->G);
  if (s->rank == 0) return;
  for (j = 0; j < nx; ++j) {
    for (i = 0; i < s->rank; ++i) Ka[i + j * s->rank] = -gx[s->perm[i] + j * s->m];
    ic_trsv_ut(s->rank, s->Fu, nu, Ka + j * s->rank);
    /* G = Q1 Ka = Q [Ka; 0] */
    for (i = 0; i < s->rank; ++i) s->G[i + j * nu] = Ka[i + j * s->rank];
  }
  ic_apply_q(0, nu, nx, s->rank, s->Fu, nu, s->tau, s->G, nu);
}

/* factor stage s given the next stage (NULL for the last); rows_kept: its rows and the next
 * stage's constraint-to-go are those of its last factorization, whose QR and propagation it
 * keeps (an interior point's iterations change the Hessian alone) */
IC_STATIC int ic_factor_stage(ic_lq* lq, int k, int rows_kept) {
  ic_lq_stage* s = &lq->stages[k];
  const ic_lq_stage* next = k < lq->N ? &lq->stages[k + 1] : 0;
  int nu = s->nu, nx = IC_NX(s->nx), i, j, free_u;
  ic_real* gx = lq->work_mat;
  ic_real* conditioning = &s->conditioning;
  *conditioning = 1.0;
  /* Quu = R + B'PB, Qux = S + B'PA, P_k starts as Q + A'PA: [A B]'P[A B] in two products */
  ic_copy(nu * nu, s->R, s->Quu);
  ic_copy(nu * nx, s->S, s->Qux);
  ic_copy(nx * nx, s->Q, s->P);
  if (next) {
    int nxn = s->nxn, nv = nx + nu, a, b;
    ic_real* PAB = lq->work;              /* nxn x nv */
    ic_real* M = PAB + nxn * nv;          /* nv x nv, x first */
    ic_gemm(0, 0, nxn, nv, nxn, 1.0, next->P, nxn, s->A, nxn, 0.0, PAB, nxn);
    ic_gemm_tn_symmetric(nv, nxn, s->A, nxn, PAB, nxn, M, nv);
    for (b = 0; b < nx; ++b) {
      for (a = 0; a < nx; ++a) s->P[a + b * nx] += M[a + b * nv];
      for (a = 0; a < nu; ++a) s->Qux[a + b * nu] += M[nx + a + b * nv];
    }
    for (b = 0; b < nu; ++b)
      for (a = 0; a < nu; ++a) s->Quu[a + b * nu] += M[nx + a + (nx + b) * nv];
  }
  s->m = s->ne + (next ? next->mh : 0);
  /* (ic_box_rows writes perm_h, the propagation's, where it finds the rows are not bounds) */
  if (!rows_kept) s->box = s->ne > 0 && nu > 0 && ic_box_rows(s, next, lq->ld_rows);
  if (s->box) {  /* its rank the fixed controls' (ic_box_rows) */
    int status = ic_factor_box(s, conditioning);
    s->mh = 0;
    if (status != IC_OK) return status;
  } else if (s->m > 0 && rows_kept) {
    *conditioning = s->conditioning_rows;
    ++lq->rows_kept;
  } else if (s->m > 0) {
    s->rank = 0;
    ic_stack_rows(s, next, lq->ld_rows, gx);
    if (nu > 0) {
      s->rank = ic_geqp3(nu, s->m, s->Fu, nu, s->perm, s->tau, lq->work, IC_RANK_TOL);
      ic_kept_pivots(s->Fu, nu, s->rank, conditioning);
      /* Q2 = Q [0; I], the free controls' basis (Q1 is used through the reflectors) */
      for (j = 0; j < nu - s->rank; ++j)
        for (i = 0; i < nu; ++i) s->Qh[i + j * nu] = i == s->rank + j ? 1.0 : 0.0;
      ic_apply_q(0, nu, nu - s->rank, s->rank, s->Fu, nu, s->tau, s->Qh, nu);
      /* X12 = R11^-1 R12: r x (m - r), leading dimension nu */
      for (j = 0; j < s->m - s->rank; ++j) {
        for (i = 0; i < s->rank; ++i) s->X12[i + j * nu] = s->Fu[i + (s->rank + j) * nu];
        ic_trsv_un(s->rank, s->Fu, nu, s->X12 + j * nu);
      }
    } else {
      for (i = 0; i < s->m; ++i) s->perm[i] = i;
    }
    ic_propagate(s, gx, lq->work, conditioning);
    ic_rows_gain(s, gx, lq->work);
    s->conditioning_rows = *conditioning;
  } else {
    s->rank = 0;
    s->mh = 0;
  }
  free_u = nu - s->rank;
  if (s->box) {
    /* K is set */
  } else if (s->m == 0) {
    /* no rows: the plain Riccati step, K = -Quu^-1 Qux */
    ic_copy(nu * nu, s->Quu, s->Lyy);
    if (nu > 0 && ic_potrf(nu, s->Lyy, nu, conditioning)) return IC_NOT_CONVEX;
    ic_copy(nu * nx, s->Qux, s->K);
    ic_potrs_mat(nu, nx, s->Lyy, nu, s->K, nu);
    for (i = 0; i < nu * nx; ++i) s->K[i] = -s->K[i];
  } else {
    /* K = G + Q2 (the free controls' part), G = Q1 Ka from the rows (ic_rows_gain) */
    ic_real* G = s->G;
    ic_real* Q2 = s->Qh;                        /* nu x free_u */
    ic_real* T = lq->work;                      /* nu x nx */
    ic_real* Qyx = T + nu * (nx > 0 ? nx : 1);  /* free_u x nx */
    if (free_u > 0) {
      /* Lyy = chol(Q2' Quu Q2) */
      ic_real* QQ = Qyx + free_u * (nx > 0 ? nx : 1);  /* nu x free_u */
      ic_gemm(0, 0, nu, free_u, nu, 1.0, s->Quu, nu, Q2, nu, 0.0, QQ, nu);
      ic_gemm(1, 0, free_u, free_u, nu, 1.0, Q2, nu, QQ, nu, 0.0, s->Lyy, free_u);
      if (ic_potrf(free_u, s->Lyy, free_u, conditioning)) return IC_NOT_CONVEX;
      /* Qyx = Q2'(Quu G + Qux); K = G - Q2 Qyy^-1 Qyx */
      ic_copy(nu * nx, s->Qux, T);
      ic_gemm(0, 0, nu, nx, nu, 1.0, s->Quu, nu, G, nu, 1.0, T, nu);
      ic_gemm(1, 0, free_u, nx, nu, 1.0, Q2, nu, T, nu, 0.0, Qyx, free_u);
      ic_potrs_mat(free_u, nx, s->Lyy, free_u, Qyx, free_u);
      ic_copy(nu * nx, G, s->K);
      ic_gemm(0, 0, nu, nx, free_u, -1.0, Q2, nu, Qyx, free_u, 1.0, s->K, nu);
    } else {
      ic_copy(nu * nx, G, s->K);
    }
  }
  /* P = Qxx + K'Quu K + K'Qux + Qux'K; where K = -Quu^-1 Qux on the free controls and 0 on
   * the fixed (no rows, or only controls' bounds), that is Qxx + Qux'K */
  if (nu > 0 && nx > 0 && (s->box || s->m == 0)) {
#ifdef IC_LARGE_BLOCKS
    ic_gemm_tn_symmetric_add(nx, nu, s->Qux, nu, s->K, nu, s->P, nx);
#else
    ic_gemm_tn(nx, nx, nu, 1.0, s->Qux, nu, s->K, nu, 1.0, s->P, nx);  /* small: inline */
#endif
  } else if (nu > 0 && nx > 0) {
    ic_real* QK = lq->work;  /* nu x nx */
    ic_gemm(0, 0, nu, nx, nu, 1.0, s->Quu, nu, s->K, nu, 0.0, QK, nu);
    ic_gemm(1, 0, nx, nx, nu, 1.0, s->K, nu, QK, nu, 1.0, s->P, nx);
    ic_gemm(1, 0, nx, nx, nu, 1.0, s->K, nu, s->Qux, nu, 1.0, s->P, nx);
    ic_gemm(1, 0, nx, nx, nu, 1.0, s->Qux, nu, s->K, nu, 1.0, s->P, nx);
  }
  ic_symmetrize(nx, s->P, nx);
  return IC_OK;
}

/* The x_0 problem's matrices: QR of H_0' and the Cholesky factor of Q2' P_0 Q2. */
IC_STATIC int ic_factor_initial(ic_lq* lq) {
  ic_lq_stage* s = &lq->stages[0];
  int nx = IC_NX(s->nx), mh = s->mh, free_x, i;
  ic_real* Q2;
  lq->rank0 = 0;
  if (mh > 0) {
    for (i = 0; i < mh; ++i) {
      int j;
      for (j = 0; j < nx; ++j) lq->F0[j + i * nx] = s->H[i + j * nx];
    }
    lq->rank0 = ic_geqp3(nx, mh, lq->F0, nx, lq->perm0, lq->tau0, lq->work, IC_RANK_TOL);
    ic_kept_pivots(lq->F0, nx, lq->rank0, &lq->conditioning);
  }
  ic_orgqr(nx, lq->rank0, lq->F0, nx, lq->tau0, lq->Q0, nx);
  free_x = nx - lq->rank0;
  Q2 = lq->Q0 + lq->rank0 * nx;
  if (free_x > 0) {
    ic_real* PQ = lq->work;
    ic_gemm(0, 0, nx, free_x, nx, 1.0, s->P, nx, Q2, nx, 0.0, PQ, nx);
    ic_gemm(1, 0, free_x, free_x, nx, 1.0, Q2, nx, PQ, nx, 0.0, lq->L0, free_x);
    if (ic_potrf(free_x, lq->L0, free_x, &lq->conditioning)) return IC_NOT_CONVEX;
  }
  return IC_OK;
}

/* Factor stages `last` down to 0 and the x_0 problem; the stages after `last` keep the
 * factorization they have (the caller knows that their data and rows are the same: a stage's
 * factors depend on its own and on the stages after it alone). rows_kept: every stage's rows
 * are those of the last factorization, only the Hessian is new (see ic_factor_stage). */
IC_STATIC int ic_lq_factor_from(ic_lq* lq, int last, int rows_kept) {
  int k, status;
  lq->rows_kept = 0;
  for (k = last; k >= 0; --k) {
    if ((status = ic_factor_stage(lq, k, rows_kept)) != IC_OK) return status;
  }
  lq->conditioning = 1.0;
  for (k = 0; k <= lq->N; ++k) {
    if (lq->stages[k].conditioning < lq->conditioning)
      lq->conditioning = lq->stages[k].conditioning;
  }
  return ic_factor_initial(lq);
}

IC_STATIC int ic_lq_factor(ic_lq* lq) {
  return ic_lq_factor_from(lq, lq->N, 0);
}

/* ---- solve: the vectors, backward, then forward ---- */

IC_STATIC int ic_solve_stage(ic_lq* lq, int k) {
  ic_lq_stage* s = &lq->stages[k];
  const ic_lq_stage* next = k < lq->N ? &lq->stages[k + 1] : 0;
  int nu = s->nu, nx = IC_NX(s->nx), m = s->m, r = s->rank, free_u = nu - r, i, j;
  ic_real* c = lq->work;              /* nxn: P b + p of the next stage */
  ic_real* qx = c + (next ? s->nxn : 0) + 1;  /* nx, then nu: [A B]'c */
  ic_real* t = qx + nx + nu + 1;      /* nu */
  if (next) {
    ic_copy(s->nxn, next->p, c);
    ic_gemv_n(s->nxn, s->nxn, 1.0, next->P, s->nxn, s->b, 1.0, c);
    ic_gemv_t(s->nxn, nx + nu, 1.0, s->A, s->nxn, c, 0.0, qx);
    for (i = 0; i < nu; ++i) s->qu[i] = s->r[i] + qx[nx + i];
    for (i = 0; i < nx; ++i) qx[i] += s->q[i];
  } else {
    ic_copy(nu, s->r, s->qu);
    ic_copy(nx, s->q, qx);
  }
  ic_fill(nu, 0.0, s->k);
  if (s->box) {
    /* the fixed controls from their rows (u_j + e_i = 0), the free by the Cholesky factor */
    int nf = nu - r, a;
    for (i = 0; i < s->ne; ++i) s->k[s->perm[i]] = -s->e[i];
    ic_copy(nu, s->qu, t);
    ic_gemv_n(nu, nu, 1.0, s->Quu, nu, s->k, 1.0, t);
    for (a = 0; a < nf; ++a) s->hfull[a] = -t[s->perm_h[a]];
    ic_potrs(nf, s->Lyy, nf, s->hfull);
    for (a = 0; a < nf; ++a) s->k[s->perm_h[a]] = s->hfull[a];
  } else if (m > 0) {
    /* g = [e; H b + h] */
    ic_copy(s->ne, s->e, s->g);
    if (next && next->mh > 0) {
      ic_copy(next->mh, next->h, s->g + s->ne);
      ic_gemv_n(next->mh, s->nxn, 1.0, next->H, IC_NX(next->nx), s->b, 1.0, s->g + s->ne);
    }
    /* ka = -R11'^-1 (perm' g)[0:r]; k = Q1 ka */
    for (i = 0; i < r; ++i) t[i] = -s->g[s->perm[i]];
    ic_trsv_ut(r, s->Fu, nu, t);
    ic_copy(r, t, s->k);  /* k = Q [ka; 0] */
    ic_apply_q(0, nu, 1, r, s->Fu, nu, s->tau, s->k, nu);
    /* the propagated rows' right-hand side, W' g, compressed */
    for (i = 0; i < m - r; ++i) {
      ic_real v = s->g[s->perm[r + i]];
      for (j = 0; j < r; ++j) v -= s->X12[j + i * nu] * s->g[s->perm[j]];
      s->hfull[i] = v;
    }
    if (nx == 0 || s->mh == 0) {
      /* every propagated row must hold by itself */
      ic_real scale = 1.0 + ic_norm_inf(m, s->g);
      for (i = 0; i < m - r; ++i) {
        if (fabs(s->hfull[i]) > IC_CONSISTENCY_TOL * scale) return IC_INCONSISTENT;
      }
    } else {
      ic_real scale = 1.0 + ic_norm_inf(m, s->g);
      for (i = 0; i < s->mh; ++i) s->h[i] = s->hfull[s->perm_h[i]];
      for (j = 0; j < m - r - s->mh; ++j) {
        ic_real v = s->hfull[s->perm_h[s->mh + j]];
        for (i = 0; i < s->mh; ++i) v -= s->C3[i + j * nx] * s->h[i];
        if (fabs(v) > IC_CONSISTENCY_TOL * scale) return IC_INCONSISTENT;
      }
    }
  }
  if (s->box) {
    /* k is set */
  } else if (m == 0) {
    ic_copy(nu, s->qu, s->k);
    ic_potrs(nu, s->Lyy, nu, s->k);
    for (i = 0; i < nu; ++i) s->k[i] = -s->k[i];
  } else if (free_u > 0) {
    /* y = -Qyy^-1 Q2'(Quu k + qu); k += Q2 y */
    ic_real* Q2 = s->Qh;
    ic_real* y = t + nu + 1;
    ic_copy(nu, s->qu, t);
    ic_gemv_n(nu, nu, 1.0, s->Quu, nu, s->k, 1.0, t);
    ic_gemv_t(nu, free_u, -1.0, Q2, nu, t, 0.0, y);
    ic_potrs(free_u, s->Lyy, free_u, y);
    ic_gemv_n(nu, free_u, 1.0, Q2, nu, y, 1.0, s->k);
  }
  /* p = qx + K'(Quu k + qu) + Qux' k */
  ic_copy(nx, qx, s->p);
  if (nu > 0) {
    ic_copy(nu, s->qu, t);
    ic_gemv_n(nu, nu, 1.0, s->Quu, nu, s->k, 1.0, t);
    ic_gemv_t(nu, nx, 1.0, s->K, nu, t, 1.0, s->p);
    ic_gemv_t(nu, nx, 1.0, s->Qux, nu, s->k, 1.0, s->p);
  }
  return IC_OK;
}

/* x_0 = Q1 a + Q2 y: the rows fix a, the cost-to-go chooses y; nu_0 from the stationarity */
IC_STATIC int ic_solve_initial(ic_lq* lq) {
  ic_lq_stage* s = &lq->stages[0];
  int nx = IC_NX(s->nx), r = lq->rank0, free_x = nx - r, i, j, mh = s->mh;
  ic_real* a = lq->work;
  ic_real* y = a + nx + 1;
  ic_real* t = y + nx + 1;
  ic_fill(nx, 0.0, s->x);
  for (i = 0; i < r; ++i) a[i] = -s->h[lq->perm0[i]];
  ic_trsv_ut(r, lq->F0, nx, a);
  ic_gemv_n(nx, r, 1.0, lq->Q0, nx, a, 0.0, s->x);
  if (mh > r) {  /* rows beyond the rank must hold (the propagation kept independent ones) */
    ic_real scale = 1.0 + ic_norm_inf(mh, s->h);
    for (j = r; j < mh; ++j) {
      ic_real v = s->h[lq->perm0[j]];
      for (i = 0; i < nx; ++i) v += s->H[lq->perm0[j] + i * nx] * s->x[i];
      if (fabs(v) > IC_CONSISTENCY_TOL * scale) return IC_INCONSISTENT;
    }
  }
  if (free_x > 0) {
    ic_real* Q2 = lq->Q0 + r * nx;
    ic_copy(nx, s->p, t);
    ic_gemv_n(nx, nx, 1.0, s->P, nx, s->x, 1.0, t);
    ic_gemv_t(nx, free_x, -1.0, Q2, nx, t, 0.0, y);
    ic_potrs(free_x, lq->L0, free_x, y);
    ic_gemv_n(nx, free_x, 1.0, Q2, nx, y, 1.0, s->x);
  }
  /* H_0' nu_0 = -(P x + p): nu_0 = perm0 [R11^-1 Q1' (-(P x + p)); 0] */
  if (mh > 0) {
    ic_copy(nx, s->p, t);
    ic_gemv_n(nx, nx, 1.0, s->P, nx, s->x, 1.0, t);
    ic_gemv_t(nx, r, -1.0, lq->Q0, nx, t, 0.0, y);
    ic_trsv_un(r, lq->F0, nx, y);
    ic_fill(mh, 0.0, s->nu_h);
    for (i = 0; i < r; ++i) s->nu_h[lq->perm0[i]] = y[i];
  }
  return IC_OK;
}

/* The multipliers of stage k's stacked rows from the u-stationarity and the multipliers of
 * the rows it propagated (nu_h, known from the stage before): mu (own rows) and the next
 * stage's nu_h. */
IC_STATIC void ic_stage_multipliers(ic_lq* lq, int k) {
  ic_lq_stage* s = &lq->stages[k];
  ic_lq_stage* next = k < lq->N ? &lq->stages[k + 1] : 0;
  int nu = s->nu, m = s->m, r = s->rank, i, j;
  ic_real* grad = lq->work;        /* nu */
  ic_real* a = grad + nu + 1;      /* r */
  ic_real* mut = a + nu + 1;       /* m: the stacked rows' multipliers, in their own order */
  ic_real* nfull = mut + m + 1;    /* m - r */
  if (m == 0) return;
  /* grad_u = Quu u + Qux x + qu; mu_p = perm [R11^-1 Q1' (-grad_u); 0] */
  ic_copy(nu, s->qu, grad);
  ic_gemv_n(nu, nu, 1.0, s->Quu, nu, s->u, 1.0, grad);
  ic_gemv_n(nu, IC_NX(s->nx), 1.0, s->Qux, nu, s->x, 1.0, grad);
  if (s->box) {  /* grad_u + E' mu = 0: each row's multiplier is its control's gradient */
    for (i = 0; i < s->ne; ++i) s->mu[i] = -grad[s->perm[i]];
    return;
  }
  /* a = -(Q' grad)[0:r] */
  ic_apply_q(1, nu, 1, r, s->Fu, nu, s->tau, grad, nu);
  for (i = 0; i < r; ++i) a[i] = -grad[i];
  ic_trsv_un(r, s->Fu, nu, a);
  ic_fill(m, 0.0, mut);
  for (i = 0; i < r; ++i) mut[s->perm[i]] = a[i];
  /* + W nu_full, W = perm [-X12; I]: the kept propagated rows carry nu_h, the others none */
  ic_fill(m - r, 0.0, nfull);
  if (IC_NX(s->nx) > 0) for (i = 0; i < s->mh; ++i) nfull[s->perm_h[i]] = s->nu_h[i];
  for (i = 0; i < m - r; ++i) {
    mut[s->perm[r + i]] += nfull[i];
    for (j = 0; j < r; ++j) mut[s->perm[j]] -= s->X12[j + i * nu] * nfull[i];
  }
  ic_copy(s->ne, mut, s->mu);
  if (next) ic_copy(next->mh, mut + s->ne, next->nu_h);
}

IC_STATIC int ic_lq_solve(ic_lq* lq) {
  int k, status;
  for (k = lq->N; k >= 0; --k) {
    if ((status = ic_solve_stage(lq, k)) != IC_OK) return status;
  }
  if ((status = ic_solve_initial(lq)) != IC_OK) return status;
  for (k = 0; k <= lq->N; ++k) {
    ic_lq_stage* s = &lq->stages[k];
    ic_copy(s->nu, s->k, s->u);
    ic_gemv_n(s->nu, IC_NX(s->nx), 1.0, s->K, s->nu, s->x, 1.0, s->u);
    ic_stage_multipliers(lq, k);
    if (k < lq->N) {
      ic_lq_stage* n = &lq->stages[k + 1];
      ic_copy(s->nxn, s->b, n->x);
      ic_gemv_n(s->nxn, IC_NX(s->nx), 1.0, s->A, s->nxn, s->x, 1.0, n->x);
      ic_gemv_n(s->nxn, s->nu, 1.0, s->B, s->nxn, s->u, 1.0, n->x);
    }
  }
  /* costates from the x-stationarity: lam_k = Q x + S'u + q + A'lam_{k+1} + Ex' mu; where
   * no row reaches back past stage k (mh = 0) the cost-to-go is defined for every x_k and
   * lam_k is its gradient P x + p */
  for (k = lq->N; k >= 0; --k) {
    ic_lq_stage* s = &lq->stages[k];
    if (s->mh == 0) {
      ic_copy(IC_NX(s->nx), s->p, s->lam);
      ic_gemv_n(IC_NX(s->nx), IC_NX(s->nx), 1.0, s->P, IC_NX(s->nx), s->x, 1.0, s->lam);
      continue;
    }
    ic_copy(IC_NX(s->nx), s->q, s->lam);
    ic_gemv_n(IC_NX(s->nx), IC_NX(s->nx), 1.0, s->Q, IC_NX(s->nx), s->x, 1.0, s->lam);
    ic_gemv_t(s->nu, IC_NX(s->nx), 1.0, s->S, s->nu, s->u, 1.0, s->lam);
    if (k < lq->N) ic_gemv_t(s->nxn, IC_NX(s->nx), 1.0, s->A, s->nxn, lq->stages[k + 1].lam, 1.0,
                             s->lam);
    ic_gemv_t(s->ne, IC_NX(s->nx), 1.0, s->Ex, lq->ld_rows, s->mu, 1.0, s->lam);
  }
  return IC_OK;
}

/* ---- memory: every array of the recursion, cut from one caller-owned block ---- */

IC_SHARED ic_real* ic_take(ic_arena* a, int n) {
  ic_real* p;
  if (n < 1) n = 1;
  if (a->nd + n > a->capd) {
    a->failed = 1;
    return a->d;
  }
  p = a->d + a->nd;
  a->nd += n;
  return p;
}

IC_STATIC int* ic_take_int(ic_arena* a, int n) {
  int* p;
  if (n < 1) n = 1;
  if (a->ni + n > a->capi) {
    a->failed = 1;
    return a->i;
  }
  p = a->i + a->ni;
  a->ni += n;
  return p;
}

/* Lay out the recursion's memory for stages with sizes nx[k], nu[k] (nx[k+1] is the next
 * stage's) and at most ne_max own rows each. Returns 0, or -1 when the arena is too small. */
IC_STATIC int ic_lq_setup(ic_lq* lq, int N, const int* nx, const int* nu, int ne_max,
                       ic_lq_stage* stages, ic_arena* a) {
  int k, nx_max = 0, nu_max = 0, m_max;
  for (k = 0; k <= N; ++k) {
#ifdef IC_FIXED_NX
    if (nx[k] != IC_FIXED_NX) return -1;  /* compiled for another size of the states */
#endif
    if (nx[k] > nx_max) nx_max = nx[k];
    if (nu[k] > nu_max) nu_max = nu[k];
  }
  m_max = ne_max + nx_max;
  lq->N = N;
  lq->ld_rows = ne_max > 0 ? ne_max : 1;
  lq->rows_kept = 0;
  lq->stages = stages;
  for (k = 0; k <= N; ++k) {
    ic_lq_stage* s = &stages[k];
    int n = nx[k], u = nu[k], nn = k < N ? nx[k + 1] : 0;
    s->nx = n;
    s->nu = u;
    s->nxn = nn;
    s->ne = 0;
#define IC_LQ_TAKE(name, size) s->name = ic_take(a, size);
#define IC_LQ_TAKE_INT(name, size) s->name = ic_take_int(a, size);
    IC_LQ_STAGE_ARRAYS(IC_LQ_TAKE, n, u, nn, lq->ld_rows, ne_max)
    IC_LQ_STAGE_INT_ARRAYS(IC_LQ_TAKE_INT, n, u, nn, lq->ld_rows, ne_max)
#undef IC_LQ_TAKE
#undef IC_LQ_TAKE_INT
    s->B = s->A + nn * n;
    s->mh = 0;
  }
  lq->work = ic_take(a, 6 * (m_max + nx_max + nu_max) * (nx_max + nu_max + 2) + 64);
  lq->work_mat = ic_take(a, (m_max + 1) * (nx_max + nu_max + 1));
  lq->F0 = ic_take(a, nx_max * nx_max);
  lq->tau0 = ic_take(a, nx_max + 1);
  lq->Q0 = ic_take(a, nx_max * nx_max);
  lq->L0 = ic_take(a, nx_max * nx_max);
  lq->perm0 = ic_take_int(a, nx_max);
  return a->failed ? -1 : 0;
}
