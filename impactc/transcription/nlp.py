"""IR 2: the nonlinear program, from which both the Python solve and the C export are built.

    minimize f(w, p)  subject to  lbg(p) <= g(w, p) <= ubg(p),  lbw(p) <= w <= ubw(p)

It is assembled from the stage form (transcription/flat.py): w is ordered stage by stage
([x_0 u_0 x_1 u_1 ... x_N], each u_k holding the stage's local variables) and g stage by stage
([gap_0 con_0 gap_1 con_1 ... con_N]), the order that structure-exploiting solvers (hpipm,
fatrop) detect.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from impactc.frontend.problem import Method, Problem


@dataclass(frozen=True)
class Nlp:
    problem: Problem
    method: Method
    w: Any
    p: Any
    f: Any
    g: Any
    lbg: Any
    ubg: Any
    lbw: Any
    ubw: Any
    w0: np.ndarray
    X: Any  # nx x (N+1) states at the grid points, as expressions of w (and p)
    U: Any  # nu x N
    Z: Any  # nz x (N+1)
    T: Any  # the horizon length, as an expression of w and p
    p_index: dict[str, np.ndarray]  # parameter -> (copies, size) indices into p
    p_default: np.ndarray
    # where x_k, u_k, z_k, T sit in w (-1: not a decision variable, as x_k in single shooting)
    x_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    u_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    z_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    T_index: int = -1
    # collocation points' states per interval: (N, nx, d), or empty
    xc_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0), dtype=int))
    g_equality: tuple[bool, ...] = ()  # which rows of g are equalities (fatrop needs it)
    # the model over one interval, (x0, u, z0, ps, t0, T) -> (xf, qf, zf): a plant for closed loops
    simulator: Any = None
    stage_index: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=int))
    # the problem file's initial guess on the grid: (nx, N+1), (nu, N), (nz, N+1)
    guess_X: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    guess_U: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    guess_Z: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    stages: Any = None  # the StageOcp this Nlp was assembled from
    # w's entries in the stage vectors [x_0 u_0 ... x_N u_N] (a stage solver's solution -> w)
    w_from_stages: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    # soft constraints' slacks: (constraint, grid point, entry, side, index in w) each
    slacks: tuple[tuple[int, int, int, str, int], ...] = ()
    # the physical unit of each entry of w and row of g: w is the physical value divided by
    # it (a variable's `scale`), and so is a gap's row; 1 where there is none
    w_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    g_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # the multipliers of w's bounds and of g's rows among a stage solver's [lam_0 mu_0 ...]
    # (-1: none there), and the rows' signs (a gap's is the opposite there)
    lam_w_from_stages: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    lam_g_from_stages: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    lam_g_sign: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def N(self) -> int:
        return self.method.N

    @property
    def nw(self) -> int:
        return int(self.w.shape[0])

    @property
    def ng(self) -> int:
        return int(self.g.shape[0])

    def parameter_vector(self, values: dict[str, Any] | None = None) -> np.ndarray:
        """The default parameter vector with ``values`` (name -> array-like) applied."""
        p = self.p_default.copy()
        for name, value in (values or {}).items():
            self.set_parameter(p, name, value)
        return p

    def set_parameter(self, p: np.ndarray, name: str, value: Any) -> None:
        """Write one parameter into p: a value of its shape fills every grid copy."""
        index = self.p_index[name]
        array = np.asarray(value, dtype=float).reshape(-1, order="F")
        copies, size = index.shape
        p[index] = np.tile(array, (copies, 1)) if array.size == size else \
            array.reshape(copies, size)

    def pack(self, X: np.ndarray | None = None, U: np.ndarray | None = None,
             Z: np.ndarray | None = None, T: float | None = None,
             base: np.ndarray | None = None) -> np.ndarray:
        """A w from trajectories (a warm start); collocation points take x_k of their interval."""
        w = (self.w0 if base is None else base).copy()
        m = self.problem.model
        scales = [np.array([v.scale for v in vs]) for vs in (m.states, m.controls, m.algebraic)]
        for index, values, scale in zip((self.x_index, self.u_index, self.z_index), (X, U, Z),
                                        scales, strict=True):
            if values is None:
                continue
            values = np.asarray(values, dtype=float).T / scale  # (stages, n), as w holds it
            mask = index >= 0
            w[index[mask]] = values[: index.shape[0]][mask]
        if X is not None and self.xc_index.size:
            X = np.asarray(X, dtype=float) / scales[0][:, None]
            for k in range(self.xc_index.shape[0]):
                for j in range(self.xc_index.shape[2]):
                    w[self.xc_index[k, :, j]] = X[:, k]
        if T is not None and self.T_index >= 0:
            w[self.T_index] = T
        return w

    def multipliers_from_stages(self, stage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lam_w, lam_g) in CasADi's convention from a stage solver's multipliers."""
        lam_g = np.where(self.lam_g_from_stages >= 0,
                         self.lam_g_sign * stage[np.maximum(self.lam_g_from_stages, 0)], 0.0)
        return stage[self.lam_w_from_stages], lam_g

    def functions(self) -> dict[str, ca.Function]:
        """The named CasADi Functions of the NLP."""
        w, p = self.w, self.p
        return {
            "nlp": ca.Function("nlp", [w, p], [self.f, self.g], ["w", "p"], ["f", "g"]),
            "bounds": ca.Function("bounds", [p], [self.lbw, self.ubw, self.lbg, self.ubg],
                                  ["p"], ["lbw", "ubw", "lbg", "ubg"]),
            "trajectories": ca.Function("trajectories", [w, p], [self.X, self.U, self.Z, self.T],
                                        ["w", "p"], ["X", "U", "Z", "T"]),
        }
