"""Problem (IR 1) -> StageOcp: the problem's terms and constraints placed stage by stage.

Every method differs only in its interval: what ties x_k to x_{k+1}, the local variables it
adds and the equations it imposes on them (an integrator for the shooting methods, the
collocation equations of every finite element for direct collocation). Everything else, the
objective terms, the constraints at t0, tf and on the path, the bounds and the guess, is
placed here the same way for every method.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.frontend.problem import U_PREV, Constraint, Method, Problem
from impactc.transcription import integrators
from impactc.transcription.stageform import Block, StageClass, StageOcp
from impactc.transcription.stages import Stage, make_stage, parameter_layout

INF = float("inf")


@dataclass(frozen=True)
class Interval:
    """What ties x_k to x_{k+1}: local variable blocks (kind, shape) and the step
    (x, u, z, local, params, t0, T) -> (x_end, quadrature, equality rows)."""

    blocks: tuple[tuple[str, tuple[int, ...]], ...]
    step: Callable[..., tuple[Any, Any, Any]]
    simulator: ca.Function
    symbolic: Any  # the symbol type the step needs (MX for a rootfinder inside)
    # the points inside the interval where a `grid: integrator` constraint holds too:
    # (x, u, z, local, params, t0, T) -> (X, Z, t), one column per point, and how many
    points: Callable[..., tuple[Any, Any, Any]] | None = None
    n_points: int = 0


def shooting_interval(stage: Stage, method: Method) -> Interval:
    if method.integrator == "collocation":
        integrator = integrators.collocation(stage, method.N, method.steps, method.degree,
                                             method.scheme)
    elif method.integrator == "discrete":
        integrator = integrators.discrete(stage)
    else:
        integrator = integrators.explicit(stage, method.N, method.steps, method.integrator)

    def step(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        xf, qf, _ = integrator(x, u, z, params, t0, T)
        return xf, qf, ca.DM(0, 1)
    symbolic = ca.MX if method.integrator == "collocation" else stage.symbolic
    inner, count = _inner_points(stage, method)

    def points(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        return inner(x, u, z, params, t0, T)
    return Interval((), step, integrator, symbolic, points if inner else None, count)


def _inner_points(stage: Stage, method: Method) -> tuple[ca.Function | None, int]:
    """A shooting interval's inner points: where its integration steps meet, or its
    collocation points (built only for a problem with a `grid: integrator` constraint)."""
    N, steps = method.N, method.steps
    if not any(c.grid == "integrator" for c in stage.problem.constraints):
        return None, 0
    if method.integrator == "collocation":
        return (integrators.collocation_points(stage, N, steps, method.degree, method.scheme),
                method.degree * steps)
    if method.integrator == "discrete" or steps == 1:
        return None, 0
    return integrators.explicit_points(stage, N, steps, method.integrator), steps - 1


def collocation_interval(stage: Stage, method: Method) -> Interval:
    """``steps`` finite elements of ``degree`` collocation points each; the states where the
    elements meet are local variables too."""
    d, M, nx, nz, N = method.degree, method.steps, stage.nx, stage.nz, method.N
    equations = integrators.collocation_equations(stage, d, method.scheme)
    blocks = tuple((kind, shape) for kind, shape in (("xc", (nx, d * M)), ("zc", (nz, d * M)),
                                                      ("xe", (nx, M - 1)))
                   if shape[0] * shape[1] > 0)

    def step(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        h = T / N / M
        Zc = local.get("zc", ca.DM(0, d * M))
        start, residuals, quad = x, [], 0
        for m in range(M):
            cols = slice(m * d, (m + 1) * d)
            residual, x_end, q = equations(start, local["xc"][:, cols], Zc[:, cols], u,
                                           params, t0 + m * h, T, h)
            residuals.append(residual)
            quad = quad + q
            if m < M - 1:
                residuals.append(local["xe"][:, m] - x_end)
                start = local["xe"][:, m]
            else:
                start = x_end
        return start, quad, ca.vertcat(*residuals)
    tau = ca.collocation_points(d, method.scheme)

    def points(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        h = T / N / M
        times = ca.horzcat(*[t0 + (m + tau[j]) * h for m in range(M) for j in range(d)])
        return local["xc"], local.get("zc", ca.DM(0, d * M)), times
    simulator = integrators.collocation(stage, N, M, d, method.scheme)
    return Interval(blocks, step, simulator, stage.symbolic, points, d * M)


INTERVALS: dict[str, Callable[[Stage, Method], Interval]] = {
    "multiple_shooting": shooting_interval, "single_shooting": shooting_interval,
    "direct_collocation": collocation_interval,
}


def grid_points(c: Constraint, N: int) -> list[int]:
    if c.at == "t0":
        return [0]
    if c.at == "tf":
        return [N]
    return [k for k in range(N + 1) if (k > 0 or c.include_first) and (k < N or c.include_last)]


@dataclass(frozen=True)
class Placement:
    """What one stage evaluates: its own grid point's terms and constraints, and (the last
    interval) grid point N's terms and constraints that need a control or algebraic state."""

    first: bool
    last: bool
    interval_end: bool  # the last interval: it also holds z_N and evaluates grid point N
    here: tuple[int, ...]  # constraint indices at this grid point
    next: tuple[int, ...]  # constraint indices at grid point N, evaluated here


class Placer:
    """Decides, for every grid point, which stage evaluates which term and constraint."""

    def __init__(self, problem: Problem, N: int):
        self.problem, self.N = problem, N
        m = problem.model
        self.uses_u = [self._depends(c.expr, m.u) for c in problem.constraints]
        self.uses_z = [self._depends(c.expr, m.z) for c in problem.constraints]
        self.only_u = [self._only_controls(i) for i in range(len(problem.constraints))]
        # a soft constraint's slacks are local variables: at k = N, where the last stage has
        # none, it is evaluated in stage N - 1 like one with a control
        self.in_interval = [u or z or c.soft is not None for u, z, c in
                            zip(self.uses_u, self.uses_z, problem.constraints, strict=True)]
        self.terminal_needs_interval = any(
            t.kind == "terminal" and (self._depends(t.expr, m.u) or self._depends(t.expr, m.z))
            for t in problem.objective)

    @staticmethod
    def _depends(expr: Any, symbol: Any) -> bool:
        return symbol.numel() > 0 and bool(ca.depends_on(expr, symbol))

    def _only_controls(self, i: int) -> bool:
        """A constraint of the controls alone (and parameters with one value per interval):
        at k = N it repeats the one at k = N - 1 and is left out there."""
        p, m = self.problem, self.problem.model
        c = p.constraints[i]
        if not self.uses_u[i]:
            return False
        others = [m.x, m.z, p.t] + [q.symbol for q in p.parameters if q.grid == "control+"]
        if p.horizon.kind == "free":
            others.append(p.T)
        return not any(self._depends(c.expr, s) for s in others)

    def placement(self, k: int) -> Placement:
        N, cons = self.N, self.problem.constraints
        here, nxt = [], []
        for i, c in enumerate(cons):
            points = grid_points(c, N)
            if k in points and k < N:
                here.append(i)
            if k == N and N in points and not self.in_interval[i]:
                here.append(i)
            if k == N - 1 and N in points and self.in_interval[i]:
                if not (self.only_u[i] and N - 1 in points):
                    nxt.append(i)
        interval_end = k == N - 1 and bool(nxt or self.problem.model.nz or
                                           self.terminal_needs_interval)
        return Placement(k == 0, k == N, interval_end, tuple(here), tuple(nxt))

    def name(self, placement: Placement) -> str:
        parts = ["first" if placement.first else ""] + \
            ["last" if placement.last else ""] + \
            ["last_interval" if placement.interval_end else ""]
        return "+".join(p for p in parts if p) or "middle"


@dataclass
class _Rows:
    """Constraint rows and bounds of one stage class, as they are collected."""

    exprs: list[Any] = field(default_factory=list)
    lower: list[Any] = field(default_factory=list)
    upper: list[Any] = field(default_factory=list)
    equality: list[bool] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)

    def add(self, expr: Any, lower: Any, upper: Any, equality: bool, label: str) -> None:
        n = int(expr.shape[0])
        if n:
            self.exprs.append(expr)
            self.lower.append(lower)
            self.upper.append(upper)
            self.equality += [equality] * n
            self.labels += [label] * n


class ClassBuilder:
    """Builds the functions of one stage class from IR 1's expressions."""

    def __init__(self, problem: Problem, method: Method, stage: Stage, interval: Interval,
                 nps0: int):
        self.problem, self.method, self.stage, self.interval = problem, method, stage, interval
        self.nps0 = nps0
        self.symbolic = ca.MX if ca.MX in (interval.symbolic, stage.symbolic) else ca.SX
        m = problem.model
        self.names = {}
        for kind, vector in (("x", m.x), ("u", m.u), ("z", m.z)):
            if stage.symbolic is ca.SX:
                for i in range(vector.shape[0]):
                    self.names[vector[i].name()] = (kind, i)

    def build(self, name: str, place: Placement) -> StageClass:
        p, m, sym = self.problem, self.problem.model, self.symbolic
        free, carries_u = p.horizon.kind == "free", p.previous is not None
        # previous(u) is a state of the stage form, up_{k+1} = u_k (so that every stage still
        # couples to its neighbour through x only); a free T is a state with zero dynamics
        x_blocks = _layout([("x", (m.nx,))] + ([("up", (m.nu,))] if carries_u else []) +
                           ([("T", (1,))] if free else []))
        slacks = self._slack_layout(place)
        u_spec = [] if place.last else [("u", (m.nu,)), ("z", (m.nz,))] + \
            list(self.interval.blocks) + ([("z_next", (m.nz,))] if place.interval_end and
                                          m.nz else []) + [("s", (len(slacks),))]
        u_blocks = _layout([(k, s) for k, s in u_spec if int(np.prod(s)) > 0])
        nx, nu = _size(x_blocks), _size(u_blocks)
        points = (0, 1) if place.interval_end else (0,)
        x, u = sym.sym("x", nx), sym.sym("u", nu)
        ps = sym.sym("ps", self.nps0 * len(points) + 1)
        # the solver's variables are the physical ones divided by their scale: every
        # expression below sees the physical values, the bounds and dynamics are rescaled
        x_scale, u_scale = self._scales(x_blocks), self._scales(u_blocks)
        get = _Getter(x * _column(x_scale), u * _column(u_scale), x_blocks, u_blocks, sym)
        params = ps[: self.nps0]
        T = self._horizon(params, get)
        xk, uk, zk = get("x"), get("u", (m.nu,)), get("z", (m.nz,))
        upk = get("up", (self.stage.previous.shape[0],))
        rows, cost = _Rows(), ca.DM(0)
        bounds = _Bounds(nx, nu, sym, x_scale, u_scale)
        cursor = _SlackCursor(get("s"))
        t = ps[-1] * T
        x_next = None
        if not place.last:
            local = {kind: get(kind) for kind, _ in self.interval.blocks}
            x_end, quad, residual = self.interval.step(xk, uk, zk, local, params, t, T)
            x_next = ca.vertcat(x_end, *([uk] if carries_u else []),
                                *([T] if free else [])) / _column(x_scale)
            if any(term.kind == "integral" for term in p.objective):
                cost = cost + quad
            rows.add(residual, ca.DM.zeros(residual.shape[0]),
                     ca.DM.zeros(residual.shape[0]), True, "collocation")
        here = {"x": "x", "u": "u", "z": "z"}
        if m.nz and not place.last:
            self._add_alg(rows, xk, uk, zk, params, t, T)
        cost = cost + self._terms(place, xk, uk, zk, params, t, T, upk, nxt=False)
        for i in place.here:
            cost = cost + self._constraint(i, rows, bounds, get, here, xk, uk, zk, params, t,
                                           T, upk, cursor)
        if not place.last and self.interval.points is not None:
            cost = cost + self._inner(rows, bounds, get, local, xk, uk, zk, params, t, T, upk,
                                      cursor)
        if place.interval_end:
            params_N = ps[self.nps0: 2 * self.nps0]
            z_N = get("z_next", (m.nz,))
            if m.nz:
                self._add_alg(rows, x_end, uk, z_N, params_N, T, T)
            # at grid point N the control keeps the last interval's value, and so does
            # previous(u): the rate there is zero
            up_N = uk if carries_u else None
            cost = cost + self._terms(place, x_end, uk, z_N, params_N, T, T, up_N, nxt=True)
            for i in place.next:
                cost = cost + self._constraint(i, rows, bounds, get, {"u": "u", "z": "z_next"},
                                               x_end, uk, z_N, params_N, T, T, up_N, cursor)
        if free and place.first:
            bounds.set("T", 0, p.horizon.min, p.horizon.max, x_blocks, u_blocks)
        if carries_u and place.first:
            u_prev = self._parameter(params, U_PREV)
            for i in range(m.nu):
                bounds.set("up", i, u_prev[i], u_prev[i], x_blocks, u_blocks)
        g = ca.vertcat(sym(0, 1), *rows.exprs)
        lg = ca.vertcat(ca.DM(0, 1), *rows.lower)
        ug = ca.vertcat(ca.DM(0, 1), *rows.upper)
        inputs, labels = [x, u, ps], ["x", "u", "ps"]
        return StageClass(
            name=name, x_blocks=x_blocks, u_blocks=u_blocks, nx=nx, nu=nu,
            nx_next=0 if x_next is None else int(x_next.shape[0]), ng=int(g.shape[0]),
            equality=tuple(rows.equality), points=points,
            dynamics=None if x_next is None else ca.Function(f"{name}_dynamics", inputs,
                                                             [x_next], labels, ["x_next"]),
            cost=ca.Function(f"{name}_cost", inputs, [cost], labels, ["l"]),
            constraints=ca.Function(f"{name}_constraints", inputs, [g], labels, ["g"]),
            bounds=ca.Function(f"{name}_bounds", [ps], [*bounds.vectors(), lg, ug], ["ps"],
                               ["lbx", "ubx", "lbu", "ubu", "lg", "ug"]),
            row_labels=tuple(rows.labels), slacks=tuple(slacks),
            x_scale=tuple(x_scale.tolist()), u_scale=tuple(u_scale.tolist()))

    def _scales(self, blocks: tuple[Block, ...]) -> np.ndarray:
        """Each entry's scale in a stage vector laid out in ``blocks``."""
        m = self.problem.model
        sx, su, sz = (np.array([v.scale for v in vs]) for vs in (m.states, m.controls,
                                                                  m.algebraic))
        of_kind = {"x": sx, "xc": sx, "xe": sx, "up": su, "u": su, "z": sz, "z_next": sz,
                   "zc": sz}
        parts = [np.tile(of_kind[b.kind], b.size // max(1, of_kind[b.kind].size))
                 if b.kind in of_kind else np.ones(b.size) for b in blocks]
        return np.concatenate(parts) if parts else np.zeros(0)

    def _horizon(self, params: Any, get: _Getter) -> Any:
        h = self.problem.horizon
        if h.kind == "fixed":
            return ca.DM(h.value)
        if h.kind == "free":
            return get("T")
        return self._parameter(params, h.parameter)[0]

    def _parameter(self, params: Any, name: str) -> Any:
        """A parameter's entries in the stage parameter vector."""
        names = [q.name for q in self.problem.parameters]
        index = names.index(name)
        offset = sum(q.size for q in self.problem.parameters[:index])
        return params[offset: offset + self.problem.parameters[index].size]

    def _point(self, name: str, exprs: list[Any], x: Any, u: Any, z: Any, params: Any, t: Any,
               T: Any, up: Any = None) -> list[Any]:
        """IR 1 expressions evaluated at one grid point (``up``: previous(u) there)."""
        if up is None:
            up = ca.DM.zeros(self.stage.previous.shape[0])
        out = self.stage.function(name, exprs)(x, u, z, params, t, T, up)
        return list(out) if isinstance(out, (list, tuple)) else [out]

    def _add_alg(self, rows: _Rows, x: Any, u: Any, z: Any, params: Any, t: Any,
                 T: Any) -> None:
        (alg,) = self._point("alg", [self.problem.model.alg], x, u, z, params, t, T)
        nz = self.problem.model.nz
        rows.add(alg, ca.DM.zeros(nz), ca.DM.zeros(nz), True, "alg")

    def _terms(self, place: Placement, x: Any, u: Any, z: Any, params: Any, t: Any, T: Any,
               up: Any, nxt: bool) -> Any:
        m, total = self.problem.model, ca.DM(0)
        for term in self.problem.objective:
            needs_interval = Placer._depends(term.expr, m.u) or Placer._depends(term.expr, m.z)
            applies = {
                "sum": not place.last and not nxt,
                "initial": place.first and not nxt,
                "terminal": (place.last and not needs_interval and not nxt)
                or (nxt and needs_interval),
            }.get(term.kind, False)
            if applies:
                total = total + self._point(term.kind, [term.expr], x, u, z, params, t, T,
                                            up)[0]
        return total

    def _inner(self, rows: _Rows, bounds: _Bounds, get: _Getter, local: dict, x: Any, u: Any,
               z: Any, params: Any, t: Any, T: Any, up: Any, cursor: _SlackCursor) -> Any:
        """The `grid: integrator` constraints at the interval's inner points, as rows."""
        assert self.interval.points is not None
        X, Z, times = self.interval.points(x, u, z, local, params, t, T)
        cost = ca.DM(0)
        for i in self._inner_constraints():
            for j in range(self.interval.n_points):
                cost = cost + self._constraint(i, rows, bounds, get, {}, X[:, j], u, Z[:, j],
                                               params, times[j], T, up, cursor)
        return cost

    def _inner_constraints(self) -> list[int]:
        return [i for i, c in enumerate(self.problem.constraints)
                if c.grid == "integrator" and self.interval.points is not None]

    def _slack_layout(self, place: Placement) -> list[tuple[int, int, str, bool]]:
        """The slacks of this class's soft constraints: (constraint, entry, side, at k = N);
        the inner points' slacks of an interval count to its grid point k."""
        cons, layout = self.problem.constraints, []
        inner = [] if place.last else \
            [i for i in self._inner_constraints() for _ in range(self.interval.n_points)]
        # in the order the stage takes them: its grid point, the inner points, grid point N
        for i, at_N in [(i, False) for i in place.here] + [(i, False) for i in inner] + \
                [(i, True) for i in place.next]:
            if cons[i].soft is not None:
                lower, upper = _soft_sides(cons[i])
                layout += [(i, j, "lower", at_N) for j in lower]
                layout += [(i, j, "upper", at_N) for j in upper]
        return layout

    def _constraint(self, i: int, rows: _Rows, bounds: _Bounds, get: _Getter,
                    targets: dict[str, str], x: Any, u: Any, z: Any, params: Any, t: Any,
                    T: Any, up: Any, cursor: _SlackCursor) -> Any:
        """Adds constraint i's bounds or rows; returns what it adds to the cost (its slacks')."""
        c = self.problem.constraints[i]
        T_bound = ca.DM(0) if self.problem.horizon.kind == "free" else T
        zeros = [ca.DM.zeros(v.shape) for v in (x, u, z)]
        lower, upper = self._point("b", [c.lower, c.upper], *zeros, params, ca.DM(0), T_bound)
        placed = None if c.soft else self._bound_targets(c, targets, get)
        if placed is not None:
            for j, (kind, index) in enumerate(placed):
                bounds.set(kind, index, lower[j], upper[j], get.x_blocks, get.u_blocks)
            return ca.DM(0)
        (expr,) = self._point("c", [c.expr], x, u, z, params, t, T, up)
        if c.soft is None:
            rows.add(expr, lower, upper, c.equality, c.text)
            return ca.DM(0)
        below, above = _soft_sides(c)
        start, s_lo, s_hi = cursor.offset, cursor.take(len(below)), cursor.take(len(above))
        inf = ca.DM.inf
        if below:
            rows.add(expr[below] + s_lo, lower[below], inf(len(below)), False,
                     f"{c.text} (soft, lower side)")
        if above:
            rows.add(expr[above] - s_hi, -inf(len(above)), upper[above], False,
                     f"{c.text} (soft, upper side)")
        for j in range(len(below) + len(above)):
            bounds.set("s", start + j, ca.DM(0), inf(1), get.x_blocks, get.u_blocks)
        slack = ca.vertcat(s_lo, s_hi)
        linear, quadratic = c.soft
        return linear * ca.sum1(slack) + quadratic * ca.sumsqr(slack)

    def _bound_targets(self, c: Constraint, targets: dict[str, str],
                       get: _Getter) -> list[tuple[str, int]] | None:
        """For a constraint on plain variables that sit in this stage: (block, index) each."""
        if self.stage.symbolic is not ca.SX or not all(c.expr[i].is_symbolic()
                                                       for i in range(c.expr.shape[0])):
            return None
        placed = []
        for i in range(c.expr.shape[0]):
            kind, index = self.names.get(c.expr[i].name(), (None, 0))
            block = targets.get(kind) if kind else None
            if block is None or get.block(block) is None:
                return None
            placed.append((block, index))
        return placed


class _Getter:
    """Blocks of a stage's x and u by kind, as symbols of the class function."""

    def __init__(self, x: Any, u: Any, x_blocks: tuple[Block, ...], u_blocks: tuple[Block, ...],
                 symbolic: Any):
        self.x, self.u, self.x_blocks, self.u_blocks, self.symbolic = x, u, x_blocks, u_blocks, \
            symbolic

    def block(self, kind: str) -> tuple[Any, Block] | None:
        for vector, blocks in ((self.x, self.x_blocks), (self.u, self.u_blocks)):
            for b in blocks:
                if b.kind == kind:
                    return vector, b
        return None

    def index(self, kind: str) -> np.ndarray:
        found = self.block(kind)
        assert found is not None
        return found[1].indices().ravel(order="F")

    def __call__(self, kind: str, empty: tuple[int, ...] = (0,)) -> Any:
        found = self.block(kind)
        if found is None:
            return self.symbolic(*(empty if len(empty) == 2 else (empty[0], 1)))
        vector, b = found
        part = vector[b.offset: b.offset + b.size]
        return ca.reshape(part, *b.shape) if len(b.shape) == 2 else part


def _column(values: np.ndarray) -> ca.DM:
    return ca.DM(values.reshape(-1, 1)) if values.size else ca.DM(0, 1)


def _soft_sides(c: Constraint) -> tuple[list[int], list[int]]:
    """The entries of a soft constraint with a lower side and with an upper side: every entry
    but those whose bound is the constant -inf (+inf)."""
    def sides(bound: Any, infinite: float) -> list[int]:  # the bounds have the expr's shape
        return [j for j in range(c.expr.shape[0]) if _constant_entry(bound[j]) != infinite]
    return sides(c.lower, -INF), sides(c.upper, INF)


def _constant_entry(entry: Any) -> float | None:
    if isinstance(entry, ca.DM):
        return float(entry)
    return float(ca.evalf(entry)) if entry.is_constant() else None


class _SlackCursor:
    """Hands out a class's slack variables in layout order."""

    def __init__(self, slacks: Any):
        self.slacks, self.offset = slacks, 0

    def take(self, n: int) -> Any:
        part = self.slacks[self.offset: self.offset + n]
        self.offset += n
        return part


class _Bounds:
    """Bounds of x and u as expressions of the stage parameters, tightened as they come."""

    def __init__(self, nx: int, nu: int, symbolic: Any, x_scale: np.ndarray,
                 u_scale: np.ndarray):
        self.lbx, self.ubx = [ca.DM(-INF)] * nx, [ca.DM(INF)] * nx
        self.lbu, self.ubu = [ca.DM(-INF)] * nu, [ca.DM(INF)] * nu
        self.symbolic = symbolic
        self.x_scale, self.u_scale = x_scale, u_scale

    def set(self, kind: str, index: int, lower: Any, upper: Any, x_blocks: tuple[Block, ...],
            u_blocks: tuple[Block, ...]) -> None:
        for blocks, lo, hi in ((x_blocks, self.lbx, self.ubx), (u_blocks, self.lbu, self.ubu)):
            for b in blocks:
                if b.kind == kind:
                    j = b.offset + index
                    scale = (self.x_scale if blocks is x_blocks else self.u_scale)[j]
                    lo[j] = ca.fmax(lo[j], lower / scale)
                    hi[j] = ca.fmin(hi[j], upper / scale)
                    return
        raise AssertionError(f"no block {kind}")

    def vectors(self) -> list[Any]:
        return [ca.vertcat(self.symbolic(0, 1), *v) for v in (self.lbx, self.ubx, self.lbu,
                                                              self.ubu)]


def _layout(spec: list[tuple[str, tuple[int, ...]]]) -> tuple[Block, ...]:
    blocks, offset = [], 0
    for kind, shape in spec:
        block = Block(kind, offset, tuple(shape))
        if block.size:
            blocks.append(block)
            offset += block.size
    return tuple(blocks)


def _size(blocks: tuple[Block, ...]) -> int:
    return sum(b.size for b in blocks)


def guess_trajectories(problem: Problem, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The problem file's guess on the grid: X (nx, N+1), U (nu, N), Z (nz, N+1)."""
    model = problem.model
    guesses = {g.name: g for g in problem.initial_guess}

    def trajectory(variables: tuple, stages: int) -> np.ndarray:
        out = np.zeros((len(variables), stages))
        for i, v in enumerate(variables):
            g = guesses.get(v.name)
            if g is not None:
                out[i] = g.values
        return out

    return (trajectory(model.states, N + 1), trajectory(model.controls, N),
            trajectory(model.algebraic, N + 1))


def _stage_guess(problem: Problem, c: StageClass, k: int, X: np.ndarray, U: np.ndarray,
                 Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    N = X.shape[1] - 1
    x, u = np.zeros(c.nx), np.zeros(c.nu)
    mid = (X[:, k] + X[:, min(k + 1, N)]) / 2  # collocation points start mid-interval
    values = {"x": X[:, k], "T": np.array([problem.horizon.guess]), "up": U[:, max(k - 1, 0)],
              "u": U[:, min(k, N - 1)], "z": Z[:, k], "z_next": Z[:, N]}
    for b in c.x_blocks + c.u_blocks:
        if b.kind in values:
            value = values[b.kind]
        elif b.kind == "s":  # slacks start at zero: the constraint as if it held
            value = np.zeros(b.size)
        elif b.kind == "zc":
            value = np.repeat(Z[:, k:k + 1], b.shape[1], axis=1)
        else:  # xc, xe
            value = np.repeat(mid[:, None], b.shape[1], axis=1)
        target = x if b in c.x_blocks else u
        target[b.offset: b.offset + b.size] = np.asarray(value, dtype=float).ravel(order="F")
    return x / np.array(c.x_scale), u / np.array(c.u_scale)


def stage_form(problem: Problem, method: Method) -> StageOcp:
    """The problem in stage form, by the method's interval."""
    if problem.model.unloaded:  # check's stand-in equations: nothing to transcribe
        raise ProblemError([Diagnostic(Position(problem.file, 1, 1), "the model's equations "
                                       f"are native code ({problem.model.unloaded}), which "
                                       "check does not run: nothing to transcribe")])
    N = method.N
    stage = make_stage(problem)
    playout = parameter_layout(problem, N)
    interval = INTERVALS[method.type](stage, method)
    placer = Placer(problem, N)
    builder = ClassBuilder(problem, method, stage, interval, int(playout.stage_index.shape[0]))
    classes: list[StageClass] = []
    seen: dict[Placement, int] = {}
    class_of = []
    for k in range(N + 1):
        place = placer.placement(k)
        if place not in seen:
            seen[place] = len(classes)
            classes.append(builder.build(placer.name(place), place))
        class_of.append(seen[place])
    X, U, Z = guess_trajectories(problem, N)
    guess = tuple(_stage_guess(problem, classes[class_of[k]], k, X, U, Z) for k in range(N + 1))
    return StageOcp(problem=problem, method=method, classes=tuple(classes),
                    class_of=tuple(class_of), p_index=playout.index, p_default=playout.default,
                    stage_index=playout.stage_index, guess=guess, guess_X=X, guess_U=U,
                    guess_Z=Z, simulator=interval.simulator)
