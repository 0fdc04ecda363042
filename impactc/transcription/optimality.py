"""What "solved" means for an Nlp: its KKT conditions, measured by impactc itself.

    minimize f(w, p)  s.t.  lbg(p) <= g(w, p) <= ubg(p),  lbw(p) <= w <= ubw(p)

with multipliers in CasADi's convention (positive at an upper bound, negative at a lower one):
stationarity  grad f + J' lam_g + lam_w = 0. Three residuals, each compared with its tolerance:

- primal: the largest bound violation, each divided by max(1, |bound|);
- dual: every variable's stationarity grad f + J' lam_g + lam_w, divided by the size of the
  terms it balances there (|grad f| + |J|' |lam_g| + |lam_w| in that variable, at least 1): a
  huge multiplier (a soft constraint's weight of 1e9) makes only its own variable's balance
  relative, never the others' residuals small, and an absurd scale's round-off is not taken
  for a residual;
- complementarity: for every multiplier, its size (over Ipopt's s_d = max(100, the mean
  |multiplier|) / 100) times the distance to the bound it pushes against (over max(1,
  |bound|)); a multiplier that pushes against an infinite bound has the wrong sign and counts
  with its full size.

Each is measured twice, for the variables as the solver has them and in physical units (w
times its `scale`, a gap's row times its state's: the problem as the user wrote it), and the
worse one counts: a badly chosen scale cannot hide a step from the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from impactc.transcription.nlp import Nlp


@dataclass(frozen=True)
class Tolerances:
    primal: float = 1e-6
    dual: float = 1e-6
    complementarity: float = 1e-6


TOLERANCES = Tolerances()


@dataclass(frozen=True)
class Residuals:
    primal: float
    dual: float
    complementarity: float

    def within(self, tol: Tolerances = TOLERANCES) -> bool:
        values = (self.primal, self.dual, self.complementarity)
        return all(np.isfinite(v) for v in values) and self.primal <= tol.primal and \
            self.dual <= tol.dual and self.complementarity <= tol.complementarity

    def to_json(self) -> dict[str, float | None]:
        return {k: (float(v) if np.isfinite(v) else None) for k, v in
                (("primal", self.primal), ("dual", self.dual),
                 ("complementarity", self.complementarity))}

    def __str__(self) -> str:
        return (f"primal {self.primal:.1e}, dual {self.dual:.1e}, "
                f"complementarity {self.complementarity:.1e}")


S_MAX = 100.0  # Ipopt's s_max: multipliers below it on average do not scale the test


def _violation(value: Any, lower: Any, upper: Any, unit: Any) -> Any:
    below = ca.fmax(lower - value, 0) * unit / ca.fmax(1, ca.fabs(lower) * unit)
    above = ca.fmax(value - upper, 0) * unit / ca.fmax(1, ca.fabs(upper) * unit)
    return ca.mmax(ca.vertcat(0, below, above))


def _distance(bound: Any, gap: Any, unit: Any) -> Any:
    """The scaled distance to a bound; 1 (no bound to be near) where the bound is infinite."""
    return ca.if_else(ca.fabs(bound) < np.inf,
                      ca.fmax(gap, 0) * unit / ca.fmax(1, ca.fabs(bound) * unit), 1)


def _complementarity(value: Any, lower: Any, upper: Any, lam: Any, unit: Any,
                     s_d: Any) -> Any:
    up = ca.fmax(lam, 0) / unit / s_d * _distance(upper, upper - value, unit)
    lo = ca.fmax(-lam, 0) / unit / s_d * _distance(lower, value - lower, unit)
    return ca.mmax(ca.vertcat(0, up, lo))


def _residuals(nlp: Nlp, grad_L: Any, terms: Any, lam_w: Any, lam_g: Any, w_unit: Any,
               g_unit: Any) -> tuple[Any, Any, Any]:
    """(primal, dual, complementarity) with w's entries w_unit and g's rows g_unit in size
    (terms: the size of what each variable's stationarity sums, in the solver's units)."""
    count = max(1, nlp.nw + nlp.ng)
    mean = (ca.sum1(ca.fabs(lam_w / w_unit)) + ca.sum1(ca.fabs(lam_g / g_unit))) / count
    s_d = ca.fmax(S_MAX, mean) / S_MAX
    dual = ca.mmax(ca.vertcat(0, ca.fabs(grad_L) / ca.fmax(w_unit, terms)))
    primal = ca.fmax(_violation(nlp.w, nlp.lbw, nlp.ubw, w_unit),
                     _violation(nlp.g, nlp.lbg, nlp.ubg, g_unit))
    complementarity = ca.fmax(_complementarity(nlp.w, nlp.lbw, nlp.ubw, lam_w, w_unit, s_d),
                              _complementarity(nlp.g, nlp.lbg, nlp.ubg, lam_g, g_unit, s_d))
    return primal, dual, complementarity


def residual_function(nlp: Nlp, name: str = "residuals") -> ca.Function:
    """(w, p, lam_w, lam_g) -> (primal, dual, complementarity), each a scalar: the worse of
    the solver's variables and the physical units."""
    w, p = nlp.w, nlp.p
    lam_w, lam_g = ca.MX.sym("lam_w", nlp.nw), ca.MX.sym("lam_g", nlp.ng)
    grad_f = ca.gradient(nlp.f, w)
    jt_lam = ca.jtimes(nlp.g, w, lam_g, True) if nlp.ng else ca.MX.zeros(nlp.nw)
    grad_L = grad_f + jt_lam + lam_w
    jacobian_terms = ca.mtimes(ca.fabs(ca.jacobian(nlp.g, w)).T, ca.fabs(lam_g)) if nlp.ng \
        else ca.MX.zeros(nlp.nw)
    terms = ca.fabs(grad_f) + jacobian_terms + ca.fabs(lam_w)
    ones_w, ones_g = ca.DM.ones(nlp.nw), ca.DM.ones(nlp.ng)
    w_unit = ca.DM(nlp.w_scale) if nlp.w_scale.size == nlp.nw else ones_w
    g_unit = ca.DM(nlp.g_scale) if nlp.g_scale.size == nlp.ng else ones_g
    solver = _residuals(nlp, grad_L, terms, lam_w, lam_g, ones_w, ones_g)
    physical = _residuals(nlp, grad_L, terms, lam_w, lam_g, w_unit, g_unit)
    worst = [ca.fmax(a, b) for a, b in zip(solver, physical, strict=True)]
    return ca.Function(name, [w, p, lam_w, lam_g], worst,
                       ["w", "p", "lam_w", "lam_g"], ["primal", "dual", "complementarity"])


class OptimalityCheck:
    """Judges a point of an Nlp: with the solver's multipliers if it gave them, else (or when
    they fail) with multipliers impactc estimates itself from the active constraints."""

    def __init__(self, nlp: Nlp):
        self.nlp = nlp
        self.residuals = residual_function(nlp)
        w, p = nlp.w, nlp.p
        self.parts = ca.Function("kkt_parts", [w, p], [
            ca.gradient(nlp.f, w), ca.densify(ca.jacobian(nlp.g, w)), nlp.g,
            nlp.lbw, nlp.ubw, nlp.lbg, nlp.ubg])

    def measure(self, w: np.ndarray, p: np.ndarray, lam_w: np.ndarray | None = None,
                lam_g: np.ndarray | None = None) -> Residuals:
        if not np.all(np.isfinite(w)):
            return Residuals(np.inf, np.inf, np.inf)
        best = None
        if lam_w is not None and lam_g is not None and np.all(np.isfinite(lam_w)) and \
                np.all(np.isfinite(lam_g)):
            best = self._evaluate(w, p, lam_w, lam_g)
            if best.within():
                return best
        estimated = self._evaluate(w, p, *self.estimate_multipliers(w, p))
        return estimated if best is None or estimated.within() else best

    def _evaluate(self, w: np.ndarray, p: np.ndarray, lam_w: np.ndarray,
                  lam_g: np.ndarray) -> Residuals:
        values = [float(v) for v in self.residuals(w, p, lam_w, lam_g)]
        values = [v if np.isfinite(v) else np.inf for v in values]
        return Residuals(*values)

    def estimate_multipliers(self, w: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, ...]:
        """The multipliers of the (nearly) active constraints that best cancel grad f, with
        the signs their bounds allow; every other multiplier is zero."""
        from scipy.optimize import lsq_linear

        grad, J, g, lbw, ubw, lbg, ubg = (np.array(v, dtype=float) for v in self.parts(w, p))
        grad, g = grad.ravel(), g.ravel()
        J = J.reshape(self.nlp.ng, self.nlp.nw)
        columns, lower, upper, where = [], [], [], []
        for kind, values, lo, hi in (("w", w, lbw.ravel(), ubw.ravel()),
                                     ("g", g, lbg.ravel(), ubg.ravel())):
            near_lo = np.isfinite(lo) & (values - lo <= 1e-6 * np.maximum(1, np.abs(lo)))
            near_hi = np.isfinite(hi) & (hi - values <= 1e-6 * np.maximum(1, np.abs(hi)))
            for i in np.flatnonzero(near_lo | near_hi):
                columns.append(J[i] if kind == "g" else np.eye(1, self.nlp.nw, i)[0])
                lower.append(-np.inf if near_lo[i] else 0.0)
                upper.append(np.inf if near_hi[i] else 0.0)
                where.append((kind, i))
        lam_w, lam_g = np.zeros(self.nlp.nw), np.zeros(self.nlp.ng)
        A = np.array(columns).T if columns else np.zeros((self.nlp.nw, 0))
        if not columns or not np.all(np.isfinite(grad)) or not np.all(np.isfinite(A)):
            return lam_w, lam_g  # nothing to estimate from (a point where f or g is NaN)
        try:
            solution = lsq_linear(A, -grad, bounds=(lower, upper), method="bvls")
        except (np.linalg.LinAlgError, ValueError):
            return lam_w, lam_g
        for (kind, i), value in zip(where, solution.x, strict=True):
            (lam_w if kind == "w" else lam_g)[i] = value
        return lam_w, lam_g
