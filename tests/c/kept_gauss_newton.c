/* The glue's kept Gauss-Newton Hessian (impactc_sqp, where a stage's jac function gives it):
 * at the point of the stage's last linearization, the Gauss-Newton Hessian the SQP gets is
 * sigma times the kept one, and equals the generated functions' there (the Hessian
 * function's with hessian: gauss_newton, the jac function's outputs with auto, where the
 * stage has no Gauss-Newton function of its own); after x, u or a parameter entry the stage
 * reads has changed it is the function's at the new point (with auto made and kept there);
 * an entry it does not read (another stage's x_current) keeps it. The generated solver is
 * included whole (SOURCE, with PREFIX), so that its static glue can be called.
 * Prints "ok" and exits 0, or says what failed and exits 1. */
#include SOURCE /* first: it sets the feature macros its system headers need */

#include <stdio.h>
#include <string.h>

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

enum { MAXN = 64 };

typedef struct {
  ic_real Q[MAXN * MAXN], S[MAXN * MAXN], R[MAXN * MAXN];
} blocks_t;

static int failures = 0;

static void expect(int ok, const char* what) {
  if (!ok) {
    printf("FAILED: %s\n", what);
    ++failures;
  }
}

/* the Gauss-Newton Hessian as a generated function computes it at (x, u, ps): the Hessian
 * function's (hessian: gauss_newton), or where the stage has none of its own (auto, its jac
 * function gives it) the jac function's Hessian outputs, called here, times sigma */
static int generated(CAT(PREFIX, _struct) * m, int k, const ic_real* x, const ic_real* u,
                     const ic_real* ps, ic_real sigma, ic_qp_stage* q) {
  static ic_real lam[MAXN], mu[4 * MAXN];
  const stage_class_t* c = &stage_classes[class_of[k]];
  int f = c->jac, nx = stage_nx[k], nu = stage_nu[k], i, status;
  ic_real* dest[12] = {0};
  if (!m->sqp.ocp.hessian_gn) return stage_hessian(m, c->hess, x, u, ps, lam, mu, sigma, q);
  if (c->hess_gn >= 0) return stage_hessian(m, c->hess_gn, x, u, ps, lam, mu, sigma, q);
  dest[9] = q->Q;
  dest[10] = q->S;
  dest[11] = q->R;
  m->arg[0] = x;
  m->arg[1] = u;
  m->arg[2] = ps;
  point_outputs(m, jac_patterns[f], 12, dest);
  status = call_jac(m, f);
  scatter_outputs(m, jac_patterns[f], 12, dest);
  for (i = 0; i < nx * nx; ++i) q->Q[i] *= sigma;
  for (i = 0; i < nu * nx; ++i) q->S[i] *= sigma;
  for (i = 0; i < nu * nu; ++i) q->R[i] *= sigma;
  return status;
}

/* the Gauss-Newton Hessian as the SQP gets it (the glue's callback), and as the generated
 * function computes it: their largest difference relative to the entries' size */
static double gap(CAT(PREFIX, _struct) * m, int k, const ic_real* x, const ic_real* u,
                  const ic_real* ps, ic_real sigma) {
  ic_ocp* o = &m->sqp.ocp;
  int nx = stage_nx[k], nu = stage_nu[k], i;
  ic_qp_stage q = m->sqp.qp.stages[k];
  static blocks_t glue, direct;
  static ic_real lam[MAXN], mu[4 * MAXN];
  double worst = 0.0, size = 1.0;
  q.Q = glue.Q;
  q.S = glue.S;
  q.R = glue.R;
  if ((o->hessian_gn ? o->hessian_gn : o->hessian)(m, k, x, u, ps, lam, mu, sigma, &q) != 0)
    return 1e300;
  q.Q = direct.Q;
  q.S = direct.S;
  q.R = direct.R;
  if (generated(m, k, x, u, ps, sigma, &q) != 0) return 1e300;
  for (i = 0; i < nx * nx; ++i) {
    worst = fmax(worst, fabs(glue.Q[i] - direct.Q[i]));
    size = fmax(size, fabs(direct.Q[i]));
  }
  for (i = 0; i < nu * nx; ++i) {
    worst = fmax(worst, fabs(glue.S[i] - direct.S[i]));
    size = fmax(size, fabs(direct.S[i]));
  }
  for (i = 0; i < nu * nu; ++i) {
    worst = fmax(worst, fabs(glue.R[i] - direct.R[i]));
    size = fmax(size, fabs(direct.R[i]));
  }
  return worst / size;
}

static int linearize(CAT(PREFIX, _struct) * m, int k, const ic_real* x, const ic_real* u,
                     const ic_real* ps) {
  static ic_real F[MAXN], g[4 * MAXN];
  ic_real l;
  return glue_linearize(m, k, x, u, ps, &m->sqp.qp.stages[k], F, &l, g);
}

int main(void) {
  CAT(PREFIX, _struct)* m = CAT(PREFIX, _initialize)(NULL, NULL);
  int k = NN / 2, f, nx, nu, nps, i, unread = -1, read, anew;
  static ic_real x[MAXN], u[MAXN], ps[4 * MAXN];
  if (!m || CAT(PREFIX, _solve)(m) != 0) {
    printf("FAILED: the first solve\n");
    return 1;
  }
  f = stage_classes[class_of[k]].jac;
  /* where the stage has no Gauss-Newton function of its own (auto), the glue makes the
   * Hessian away from the kept point by the jac function, and keeps it there */
  anew = m->sqp.ocp.hessian_gn && stage_classes[class_of[k]].hess_gn < 0;
  expect(anew || !m->sqp.ocp.hessian_gn, "auto: no Gauss-Newton function of the stage's own");
  nx = stage_nx[k];
  nu = stage_nu[k];
  nps = stage_classes[class_of[k]].nps;
  if (!jac_gn[f] || jac_reads[f][1] == 0 || nx > MAXN || nu > MAXN || nps > 4 * MAXN) {
    printf("FAILED: stage %d's jac function does not give the Gauss-Newton Hessian (or "
           "reads no parameter)\n", k);
    return 1;
  }
  memcpy(x, m->sqp.stages[k].x, sizeof *x * (size_t)nx);
  memcpy(u, m->sqp.stages[k].u, sizeof *u * (size_t)nu);
  memcpy(ps, m->sqp.stages[k].ps, sizeof *ps * (size_t)nps);
  read = reads_index[jac_reads[f][0]];
  for (i = 0; i < nps && unread < 0; ++i) {
    int j, is_read = 0;
    for (j = 0; j < jac_reads[f][1]; ++j) is_read |= reads_index[jac_reads[f][0] + j] == i;
    if (!is_read) unread = i;
  }

  expect(linearize(m, k, x, u, ps) == 0, "the linearization");
  expect(gn_kept_here(m, k, x, u, ps), "kept at the linearization's point");
  expect(gap(m, k, x, u, ps, 1.0) <= 1e-14, "the kept Hessian is the function's (sigma 1)");
  expect(gap(m, k, x, u, ps, 0.37) <= 1e-14, "the kept Hessian is the function's (sigma 0.37)");
  if (unread >= 0) {
    ps[unread] += 0.5;
    expect(gn_kept_here(m, k, x, u, ps), "kept when an entry it does not read changes");
    ps[unread] -= 0.5;
  }

  x[0] += 0.01;
  expect(!gn_kept_here(m, k, x, u, ps), "not kept at another x");
  expect(gap(m, k, x, u, ps, 1.0) <= 1e-14, "at another x, the function's");
  x[0] -= 0.01;
  u[0] += 0.01;
  expect(!gn_kept_here(m, k, x, u, ps), "not kept at another u");
  expect(gap(m, k, x, u, ps, 1.0) <= 1e-14, "at another u, the function's");
  u[0] -= 0.01;
  ps[read] += 0.5;
  expect(!gn_kept_here(m, k, x, u, ps), "not kept when an entry it reads changes");
  expect(gap(m, k, x, u, ps, 1.0) <= 1e-14, "with that entry changed, the function's");
  if (anew) expect(gn_kept_here(m, k, x, u, ps), "kept where the jac function made it");
  ps[read] -= 0.5;
  expect(gn_kept_here(m, k, x, u, ps) == !anew,
         anew ? "not kept at the first point, made anew since"
              : "kept again back at its point");

  CAT(PREFIX, _destroy)(m);
  if (failures == 0) printf("ok\n");
  return failures ? 1 : 0;
}
