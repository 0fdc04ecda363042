"""Assembling an Nlp: decision-vector layout, grid evaluation of the IR's terms, bounds.

The methods (shooting, collocation) only differ in their decision variables and in how they
tie x_k to x_{k+1}; everything else (objective terms, constraints at t0/tf/path, simple
bounds, initial guess) is built here, the same way for all of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from impactc.frontend.problem import Constraint, Method, Problem
from impactc.transcription.nlp import Nlp
from impactc.transcription.stages import (
    ParameterLayout,
    Stage,
    horizon_expr,
    over_grid,
    parameter_layout,
    stage_parameters,
)


class Layout:
    """Decision-variable blocks in the order they are declared."""

    def __init__(self) -> None:
        self.blocks: dict[tuple[str, int], np.ndarray] = {}
        self.size = 0

    def add(self, name: str, k: int, shape: tuple[int, ...]) -> None:
        n = int(np.prod(shape))
        self.blocks[(name, k)] = self.size + np.arange(n).reshape(shape, order="F")
        self.size += n

    def has(self, name: str, k: int) -> bool:
        return (name, k) in self.blocks

    def index(self, name: str, k: int) -> np.ndarray:
        return self.blocks[(name, k)]

    def take(self, w: Any, name: str, k: int) -> Any:
        idx = self.blocks[(name, k)]
        if idx.size == 0:
            return ca.MX(*idx.shape) if idx.ndim == 2 else ca.MX(0, 1)
        flat = w[idx.flatten(order="F").tolist()]
        return ca.reshape(flat, *idx.shape) if idx.ndim == 2 else flat


@dataclass
class Grid:
    """Everything at the grid points k = 0..N, as expressions of w and p."""

    X: Any  # nx x (N+1)
    U: Any  # nu x N
    Z: Any  # nz x (N+1)
    PS: Any  # nps x (N+1)
    t: Any  # 1 x (N+1)
    T: Any
    symbolic: Any = ca.SX  # the IR's symbol type (decides how stage functions are mapped)

    @property
    def N(self) -> int:
        return int(self.U.shape[1])

    def U_at(self, ks: list[int]) -> Any:
        """Controls at grid points; at k = N the last interval's control holds."""
        return ca.horzcat(*[self.U[:, min(k, self.N - 1)] for k in ks]) if ks else \
            ca.MX(self.U.shape[0], 0)

    def evaluate(self, function: ca.Function, ks: list[int]) -> list[Any]:
        """``function`` (a stage function) at grid points ks: one column per point."""
        if not ks:
            return [ca.MX(function.size1_out(i), 0) for i in range(function.n_out())]
        mapped = over_grid(function, len(ks), self.symbolic)
        contiguous = ks == list(range(ks[0], ks[-1] + 1))
        cols = slice(ks[0], ks[-1] + 1) if contiguous else ks
        out = mapped(self.X[:, cols], self.U_at(ks), self.Z[:, cols], self.PS[:, cols],
                     self.t[:, cols], ca.repmat(self.T, 1, len(ks)))
        return list(out) if isinstance(out, (list, tuple)) else [out]

    def evaluate_parametric(self, function: ca.Function, ks: list[int], T: Any) -> list[Any]:
        """Like evaluate, for expressions of the parameters only (bounds): no w inside."""
        if not ks:
            return [ca.MX(function.size1_out(i), 0) for i in range(function.n_out())]
        mapped = over_grid(function, len(ks), self.symbolic)
        n = len(ks)
        out = mapped(ca.MX(self.X.shape[0], n), ca.MX(self.U.shape[0], n),
                     ca.MX(self.Z.shape[0], n), self.PS[:, ks], ca.MX(1, n), ca.repmat(T, 1, n))
        return list(out) if isinstance(out, (list, tuple)) else [out]


@dataclass
class Rows:
    """Constraint rows grouped by stage, and simple bounds on w."""

    N: int
    stages: list[list[tuple[Any, Any, Any, bool]]] = field(default_factory=list)
    bounds: list[tuple[np.ndarray, Any, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.stages = [[] for _ in range(self.N + 1)]

    def add(self, k: int, expr: Any, lower: Any, upper: Any, equality: bool) -> None:
        if expr.shape[0]:
            self.stages[k].append((expr, lower, upper, equality))


def start(problem: Problem, method: Method, declare: Any) -> tuple[Layout, Any, Any,
                                                                   ParameterLayout, Any]:
    """Lay out w (``declare(layout)`` adds the method's blocks), make w, p and T."""
    layout = Layout()
    declare(layout)
    T_index = None
    if problem.horizon.kind == "free":
        layout.add("T", 0, (1,))
        T_index = int(layout.index("T", 0)[0])
    playout = parameter_layout(problem, method.N)
    w = ca.MX.sym("w", layout.size)
    p = ca.MX.sym("p", playout.default.size)
    T = horizon_expr(problem, p, playout, w, T_index)
    return layout, w, p, playout, T


def make_grid(X: Any, U: Any, Z: Any, p: Any, playout: ParameterLayout, T: Any, N: int,
              symbolic: Any = ca.SX) -> Grid:
    t = T * ca.DM(np.arange(N + 1).reshape(1, -1) / N)
    return Grid(X, U, Z, stage_parameters(p, playout), t, T, symbolic)


def constraint_grid_points(c: Constraint, N: int) -> list[int]:
    if c.at == "t0":
        return [0]
    if c.at == "tf":
        return [N]
    return [k for k in range(N + 1) if (k > 0 or c.include_first) and (k < N or c.include_last)]


def add_constraints(problem: Problem, stage: Stage, grid: Grid, layout: Layout,
                    rows: Rows) -> None:
    """The IR's constraints at their grid points: simple bounds on w where they are, else g."""
    for c in problem.constraints:
        ks = constraint_grid_points(c, grid.N)
        (expr,) = grid.evaluate(stage.function("c", [c.expr]), ks)
        free = problem.horizon.kind == "free"
        lower, upper = grid.evaluate_parametric(stage.function("b", [c.lower, c.upper]), ks,
                                                ca.MX(0) if free else grid.T)
        targets = _bound_targets(c, stage, layout, ks)
        for j, k in enumerate(ks):
            direct = targets[j] if targets is not None else None
            if direct is not None:
                rows.bounds.append((direct, lower[:, j], upper[:, j]))
            else:
                rows.add(k, expr[:, j], lower[:, j], upper[:, j], c.equality)


def _bound_targets(c: Constraint, stage: Stage, layout: Layout,
                   ks: list[int]) -> list[np.ndarray | None] | None:
    """For a constraint on plain states or controls: the w indices it bounds at each k."""
    model = stage.problem.model
    if stage.symbolic is not ca.SX or not all(c.expr[i].is_symbolic()
                                              for i in range(c.expr.shape[0])):
        return None
    names = {}
    for kind, vector in (("x", model.x), ("u", model.u), ("z", model.z)):
        for i in range(vector.shape[0]):
            names[vector[i].name()] = (kind, i)
    picks = [names.get(c.expr[i].name()) for i in range(c.expr.shape[0])]
    if any(pick is None for pick in picks):
        return None
    targets: list[np.ndarray | None] = []
    for k in ks:
        found = []
        for kind, i in picks:
            kk = min(k, stage.problem.method.N - 1) if kind == "u" else k
            if not layout.has(kind, kk):
                found = None
                break
            found.append(int(layout.index(kind, kk)[i]))
        targets.append(np.array(found) if found is not None else None)
    return targets


def objective(problem: Problem, stage: Stage, grid: Grid, quadrature: Any) -> Any:
    """integral (given as the methods' quadratures) + sum + terminal + initial."""
    N = grid.N
    f = ca.sum2(quadrature) if quadrature is not None else ca.MX(0)
    points = {"sum": list(range(N)), "terminal": [N], "initial": [0]}
    for term in problem.objective:
        if term.kind in points:
            (values,) = grid.evaluate(stage.function(term.kind, [term.expr]), points[term.kind])
            f = f + ca.sum2(values)
    return f


def guess_trajectories(problem: Problem, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The problem file's guess on the grid: X (nx, N+1), U (nu, N), Z (nz, N+1)."""
    model = problem.model
    guesses = {g.name: g for g in problem.initial_guess}

    def trajectory(variables: tuple, stages: int, offset: float = 0.0) -> np.ndarray:
        out = np.zeros((len(variables), stages))
        for i, v in enumerate(variables):
            g = guesses.get(v.name)
            if g is not None:
                out[i] = g.start + (g.end - g.start) * (np.arange(stages) + offset) / N
        return out

    return (trajectory(model.states, N + 1), trajectory(model.controls, N),
            trajectory(model.algebraic, N + 1))


def initial_guess(problem: Problem, layout: Layout, method: Method) -> np.ndarray:
    w0 = np.zeros(layout.size)
    N = method.N
    X0, U0, Z0 = guess_trajectories(problem, N)
    X_mid = (X0[:, :-1] + X0[:, 1:]) / 2  # collocation points start at mid-interval
    for (name, k), idx in layout.blocks.items():
        if name == "x":
            w0[idx] = X0[:, k]
        elif name == "u":
            w0[idx] = U0[:, k]
        elif name == "z":
            w0[idx] = Z0[:, k]
        elif name == "xc":
            w0[idx] = X_mid[:, k:k + 1]
        elif name == "zc":
            w0[idx] = Z0[:, k:k + 1]
    if problem.horizon.kind == "free":
        w0[layout.index("T", 0)] = problem.horizon.guess
    return w0


def finish(problem: Problem, method: Method, layout: Layout, w: Any, p: Any,
           playout: ParameterLayout, grid: Grid, rows: Rows, f: Any,
           simulator: ca.Function) -> Nlp:
    g, lbg, ubg, equality = [], [], [], []
    for stage_rows in rows.stages:
        for expr, lower, upper, is_equality in stage_rows:
            equality += [is_equality] * int(expr.shape[0])
            g.append(expr)
            lbg.append(lower)
            ubg.append(upper)
    lbw = ca.MX(ca.DM.ones(layout.size) * -np.inf)
    ubw = ca.MX(ca.DM.ones(layout.size) * np.inf)
    for idx, lower, upper in rows.bounds:
        sel = idx.tolist()
        lbw[sel] = ca.fmax(lbw[sel], lower)
        ubw[sel] = ca.fmin(ubw[sel], upper)
    if problem.horizon.kind == "free":
        i = int(layout.index("T", 0)[0])
        lbw[i] = problem.horizon.min
        ubw[i] = problem.horizon.max
    indices = _grid_indices(problem, layout, method.N)
    guess_X, guess_U, guess_Z = guess_trajectories(problem, method.N)
    empty = ca.MX(0, 1)
    return Nlp(problem=problem, method=method, w=w, p=p, f=f, g=ca.vertcat(empty, *g),
               lbg=ca.vertcat(empty, *lbg), ubg=ca.vertcat(empty, *ubg), lbw=lbw, ubw=ubw,
               w0=initial_guess(problem, layout, method), X=grid.X, U=grid.U, Z=grid.Z,
               T=grid.T, p_index=playout.index, p_default=playout.default,
               g_equality=tuple(equality),
               simulator=simulator, stage_index=playout.stage_index, guess_X=guess_X,
               guess_U=guess_U, guess_Z=guess_Z, **indices)


def _grid_indices(problem: Problem, layout: Layout, N: int) -> dict[str, Any]:
    m = problem.model

    def table(kind: str, n: int, stages: int) -> np.ndarray:
        return np.array([layout.index(kind, k) if layout.has(kind, k) else np.full(n, -1)
                         for k in range(stages)], dtype=int).reshape(stages, n)

    xc = np.array([layout.index("xc", k) for k in range(N)], dtype=int) \
        if layout.has("xc", 0) else np.zeros((0, 0, 0), dtype=int)
    return {"x_index": table("x", m.nx, N + 1), "u_index": table("u", m.nu, N),
            "z_index": table("z", m.nz, N + 1), "xc_index": xc,
            "T_index": int(layout.index("T", 0)[0]) if layout.has("T", 0) else -1}
