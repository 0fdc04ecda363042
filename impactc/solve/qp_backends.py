"""QP solvers used through their own Python packages: clarabel and piqp.

The QP's matrices are read off the Nlp once (it is a QP: they do not depend on w), then the
solver gets  min 1/2 w'Hw + c'w  s.t.  lbg <= A w + g0 <= ubg,  lbw <= w <= ubw.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from impactc.transcription.nlp import Nlp

# scipy is imported where a QP is solved here, not when the module is: every command imports
# it through the solver's registry, and scipy.sparse was a third of a build's imports
if TYPE_CHECKING:
    from scipy import sparse


def _csc(matrix: ca.DM) -> sparse.csc_matrix:
    from scipy import sparse
    sp = matrix.sparsity()
    return sparse.csc_matrix((np.array(matrix.nonzeros()), sp.row(), sp.colind()),
                             shape=matrix.shape)


class _QpData:
    """H, c, A, g0, f0 of the QP, evaluated at w = 0 (they do not depend on w)."""

    def __init__(self, nlp: Nlp):
        w, p = nlp.w, nlp.p
        H, c = ca.hessian(nlp.f, w)
        function = ca.Function("qp_data", [w, p], [H, c, ca.jacobian(nlp.g, w), nlp.g, nlp.f])
        self.function = function.expand() if nlp.problem.model.symbolic is ca.SX else function

    def at(self, p: np.ndarray, n: int) -> tuple[Any, ...]:
        H, c, A, g0, f0 = self.function(np.zeros(n), p)
        return (_csc(ca.triu(H)), _csc(H), np.array(c).ravel(), _csc(ca.DM(A)),
                np.array(g0).ravel(), float(f0))


def _split(A: sparse.csc_matrix, g0: np.ndarray, lbg: np.ndarray, ubg: np.ndarray,
           lbw: np.ndarray, ubw: np.ndarray) -> dict[str, Any]:
    """Rows as equalities (A_eq w = b_eq) and two-sided inequalities, bounds on w separately."""
    eq = np.isfinite(lbg) & (lbg == ubg)
    ineq = ~eq
    return {"A_eq": A[np.flatnonzero(eq)], "b_eq": lbg[eq] - g0[eq],
            "G": A[np.flatnonzero(ineq)], "h_l": lbg[ineq] - g0[ineq],
            "h_u": ubg[ineq] - g0[ineq], "x_l": lbw, "x_u": ubw}


class ClarabelBackend:
    def __init__(self, nlp: Nlp, options: dict[str, Any]):
        self.data = _QpData(nlp)
        self.n = nlp.nw
        self.options = {"verbose": False, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10,
                        "tol_feas": 1e-10, **options}

    def solve(self, w0: np.ndarray, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, float, str, int]:
        import clarabel
        from scipy import sparse
        P, _, c, A, g0, f0 = self.data.at(p, self.n)
        identity = sparse.identity(self.n, format="csc")
        rows = sparse.vstack([A, identity], format="csc")
        lower = np.concatenate([lbg - g0, lbw])
        upper = np.concatenate([ubg - g0, ubw])
        eq = np.isfinite(lower) & (lower == upper)
        up = ~eq & np.isfinite(upper)
        lo = ~eq & np.isfinite(lower)
        # clarabel: A x + s = b with s in a cone; s = b - A x
        blocks = [rows[np.flatnonzero(eq)], rows[np.flatnonzero(up)], -rows[np.flatnonzero(lo)]]
        b = np.concatenate([upper[eq], upper[up], -lower[lo]])
        cones = [clarabel.ZeroConeT(int(eq.sum())), clarabel.NonnegativeConeT(int(up.sum()
                                                                                + lo.sum()))]
        settings = clarabel.DefaultSettings()
        for key, value in self.options.items():
            setattr(settings, key, value)
        solver = clarabel.DefaultSolver(P, c, sparse.vstack(blocks, format="csc"), b, cones,
                                        settings)
        solution = solver.solve()
        status = str(solution.status)
        w = np.array(solution.x)
        return w, float(solution.obj_val) + f0, status, int(solution.iterations)


class PiqpBackend:
    def __init__(self, nlp: Nlp, options: dict[str, Any]):
        self.data = _QpData(nlp)
        self.n = nlp.nw
        self.options = {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10, **options}

    def solve(self, w0: np.ndarray, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, float, str, int]:
        import piqp
        _, P, c, A, g0, f0 = self.data.at(p, self.n)
        parts = _split(A, g0, lbg, ubg, lbw, ubw)
        solver = piqp.SparseSolver()
        for key, value in self.options.items():
            setattr(solver.settings, key, value)
        solver.setup(P, c, parts["A_eq"], parts["b_eq"], parts["G"], parts["h_l"],
                     parts["h_u"], parts["x_l"], parts["x_u"])
        status = solver.solve()
        w = np.array(solver.result.x)
        f = 0.5 * w @ (P @ w) + c @ w + f0
        return w, float(f), status.name, int(solver.result.info.iter)
