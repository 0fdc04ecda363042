"""The functions of one stage class (dynamics, cost, constraints, bounds), built from IR 1's
expressions at the class's grid points."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from impactc.frontend.problem import U_PREV, Constraint, Method, Problem
from impactc.transcription.curvature import symmetric_product
from impactc.transcription.intervals import Cut, Interval
from impactc.transcription.placement import Placement, Placer
from impactc.transcription.point_functions import Stage
from impactc.transcription.stage_ocp import Block, Composition, StageClass

INF = float("inf")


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


@dataclass(frozen=True)
class GridPoint:
    """Where IR 1's expressions are evaluated: the model's variables at one point of the grid
    (a grid point, or an interval's inner point), its parameters, time and horizon, and
    previous(u) there (None: zeros)."""

    x: Any
    u: Any
    z: Any
    params: Any
    t: Any
    T: Any
    up: Any = None


@dataclass
class _Collected:
    """What a stage class collects as its terms and constraints are placed."""

    rows: _Rows
    bounds: _Bounds
    get: _Getter
    cursor: _SlackCursor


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
        cost = ca.DM(0)
        parts = _Collected(_Rows(), _Bounds(nx, nu, sym, x_scale, u_scale), get,
                           _SlackCursor(get("s")))
        rows, bounds = parts.rows, parts.bounds
        t = ps[-1] * T
        point = GridPoint(xk, uk, zk, params, t, T, upk)
        x_next = None
        integral = None  # (the integral's cost, where it is) if the objective has one
        cut = None  # the integrator's steps, their outputs symbols of their own
        if not place.last:
            local = {kind: get(kind) for kind, _ in self.interval.blocks}
            if self.interval.steps is not None and sym is ca.SX:
                cut = self.interval.steps.cut(point.x, point.u, point.z, point.params,
                                               point.t, point.T)
                x_end, quad, residual = cut.end()
            else:
                x_end, quad, residual = self.interval.step(xk, uk, zk, local, params, t, T)
            x_next = ca.vertcat(x_end, *([uk] if carries_u else []),
                                *([T] if free else [])) / _column(x_scale)
            if any(term.kind == "integral" for term in p.objective):
                integral = (quad, xk, uk, zk, params, t, T)
                cost = cost + quad
            rows.add(residual, ca.DM.zeros(residual.shape[0]),
                     ca.DM.zeros(residual.shape[0]), True, "collocation")
        here = {"x": "x", "u": "u", "z": "z"}
        if m.nz and not place.last:
            self._add_alg(rows, point)
        cost = cost + self._terms(place, point, nxt=False)
        for i in place.here:
            cost = cost + self._constraint(i, parts, here, point)
        if not place.last and self.interval.points is not None:
            cost = cost + self._inner(parts, local, point, place, cut)
        if place.interval_end:
            params_N = ps[self.nps0: 2 * self.nps0]
            z_N = get("z_next", (m.nz,))
            # at grid point N the control keeps the last interval's value, and so does
            # previous(u): the rate there is zero
            point_N = GridPoint(x_end, uk, z_N, params_N, T, T, uk if carries_u else None)
            if m.nz:
                self._add_alg(rows, point_N)
            cost = cost + self._terms(place, point_N, nxt=True)
            for i in place.next:
                cost = cost + self._constraint(i, parts, {"u": "u", "z": "z_next"}, point_N)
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
        composition = None
        if cut is not None:
            composition = Composition(cut.steps.step, ca.Function(
                f"{name}_step_inputs", [x, u, ps, cut.Y], cut.inputs()), ca.Function(
                f"{name}_cut", [x, u, ps, cut.Y], [x_next, cost, g], labels + ["Y"],
                ["x_next", "l", "g"]))
            # the class's own functions: the steps' outputs the steps' (as `explicit` has them)
            x_next, cost, g, quad = ca.substitute([x_next, cost, g, quad], [cut.Y],
                                                  [cut.expansion()])
            if integral is not None:
                integral = (quad, *integral[1:])
        gauss_newton = None
        if integral is not None and self.interval.nodes is not None and \
                self.symbolic is ca.SX and nx + nu:
            gauss_newton = functools.cache(lambda: ca.Function(
                f"{name}_gauss_newton", inputs, [self._gauss_newton(x, u, cost, *integral)],
                labels, ["H"]))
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
            x_scale=tuple(x_scale.tolist()), u_scale=tuple(u_scale.tolist()),
            gauss_newton=gauss_newton, composition=composition)

    def _gauss_newton(self, x: Any, u: Any, cost: Any, quad: Any, xk: Any, uk: Any, zk: Any,
                      params: Any, t: Any, T: Any) -> Any:
        """The cost's Hessian in v = (x, u) with the integral's replaced by sum_j w_j J_j'
        H_j J_j over the integrator's Gauss-Newton samples (integrators.explicit_nodes): J_j
        the Jacobian of (Y_j, u) in v, H_j the integrand's Hessian in (y, u) there."""
        v = ca.vertcat(x, u)
        m = self.problem.model
        y, w = self.symbolic.sym("y", m.nx), self.symbolic.sym("w", m.nu)
        tj, Tj = self.symbolic.sym("t"), self.symbolic.sym("T")
        integrand = self.stage.rhs(y, w, zk, params, tj, Tj)[2]
        H = ca.hessian(integrand, ca.vertcat(y, w))[0]
        Y, times, weights = self.interval.nodes(xk, uk, zk, params, t, T)
        if not ca.depends_on(ca.jacobian(ca.vec(Y), v), v):
            # states affine in (x_k, u_k): no curvature to drop, and the cost's own Hessian
            # is its quadrature's exactly (Simpson's rule only approximates it)
            return ca.hessian(cost, v)[0]
        total = 0
        for j in range(Y.shape[1]):
            J = ca.jacobian(ca.vertcat(Y[:, j], uk), v)
            H_j = ca.substitute([H], [y, w, tj, Tj], [Y[:, j], uk, times[j], T])[0]
            total += weights[j] * symmetric_product(J, ca.mtimes(H_j, J))
        return ca.hessian(cost - quad, v)[0] + total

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
        return h.of_parameters(lambda name: self._parameter(params, name)[0])

    def _parameter(self, params: Any, name: str) -> Any:
        """A parameter's entries in the stage parameter vector."""
        names = [q.name for q in self.problem.parameters]
        index = names.index(name)
        offset = sum(q.size for q in self.problem.parameters[:index])
        return params[offset: offset + self.problem.parameters[index].size]

    def _point(self, name: str, exprs: list[Any], at: GridPoint) -> list[Any]:
        """IR 1 expressions evaluated at one point."""
        up = ca.DM.zeros(self.stage.previous.shape[0]) if at.up is None else at.up
        out = self.stage.function(name, exprs)(at.x, at.u, at.z, at.params, at.t, at.T, up)
        return list(out) if isinstance(out, (list, tuple)) else [out]

    def _add_alg(self, rows: _Rows, at: GridPoint) -> None:
        (alg,) = self._point("alg", [self.problem.model.alg], replace(at, up=None))
        nz = self.problem.model.nz
        rows.add(alg, ca.DM.zeros(nz), ca.DM.zeros(nz), True, "alg")

    def _terms(self, place: Placement, at: GridPoint, nxt: bool) -> Any:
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
                total = total + self._point(term.kind, [term.expr], at)[0]
        return total

    def _inner(self, parts: _Collected, local: dict, at: GridPoint, place: Placement,
               cut: Cut | None) -> Any:
        """The `grid: integrator` constraints at the interval's inner points, as rows."""
        assert self.interval.points is not None
        X, Z, times = cut.inner() if cut is not None else \
            self.interval.points(at.x, at.u, at.z, local, at.params, at.t, at.T)
        cost = ca.DM(0)
        for i in self._inner_constraints(place):
            for j in range(self.interval.n_points):
                inner = replace(at, x=X[:, j], z=Z[:, j], t=times[j])
                cost = cost + self._constraint(i, parts, {}, inner)
        return cost

    def _inner_constraints(self, place: Placement) -> list[int]:
        return list(place.inner) if self.interval.points is not None else []

    def _slack_layout(self, place: Placement) -> list[tuple[int, int, str, bool]]:
        """The slacks of this class's soft constraints: (constraint, entry, side, at k = N);
        the inner points' slacks of an interval count to its grid point k."""
        cons, layout = self.problem.constraints, []
        inner = [] if place.last else \
            [i for i in self._inner_constraints(place) for _ in range(self.interval.n_points)]
        # in the order the stage takes them: its grid point, the inner points, grid point N
        for i, at_N in [(i, False) for i in place.here] + [(i, False) for i in inner] + \
                [(i, True) for i in place.next]:
            if cons[i].soft is not None:
                lower, upper = _soft_sides(cons[i])
                layout += [(i, j, "lower", at_N) for j in lower]
                layout += [(i, j, "upper", at_N) for j in upper]
        return layout

    def _constraint(self, i: int, parts: _Collected, targets: dict[str, str],
                    at: GridPoint) -> Any:
        """Adds constraint i's bounds or rows; returns what it adds to the cost (its slacks')."""
        c = self.problem.constraints[i]
        rows, bounds, get, cursor = parts.rows, parts.bounds, parts.get, parts.cursor
        # the bounds depend on the parameters alone (and T where it is not a variable)
        T_bound = ca.DM(0) if self.problem.horizon.kind == "free" else at.T
        x, u, z = (ca.DM.zeros(v.shape) for v in (at.x, at.u, at.z))
        lower, upper = self._point("b", [c.lower, c.upper],
                                   GridPoint(x, u, z, at.params, ca.DM(0), T_bound))
        placed = None if c.soft else self._bound_targets(c, targets, get)
        if placed is not None:
            for j, (kind, index) in enumerate(placed):
                bounds.set(kind, index, lower[j], upper[j], get.x_blocks, get.u_blocks)
            return ca.DM(0)
        (expr,) = self._point("c", [c.expr], at)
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
