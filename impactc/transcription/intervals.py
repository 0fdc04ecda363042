"""The intervals of the transcription methods: what ties x_k to x_{k+1}, the local variables
it adds and the equations it imposes on them (an integrator for the shooting methods, the
collocation equations of every finite element for direct collocation)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca

from impactc.frontend.problem import Method
from impactc.transcription import integrators
from impactc.transcription.point_functions import Stage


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
    # an explicit integrator's quadrature nodes (integrators.explicit_nodes), or None
    nodes: ca.Function | None = None
    # an explicit integrator as its steps, or None
    steps: Steps | None = None


@dataclass(frozen=True)
class Steps:
    """An explicit integrator as ``count`` equal steps: y_j = step(x_{j-1}, u, z, ps, t_j, T)
    = (x_j, the quadrature's increment), x_0 the interval's start, t_j = t0 + (j - 1) h, h =
    T/N/count. A stage class built on them can keep the steps' outputs as variables of its
    own (a Hessian composed from one step's is then half the code of the interval's)."""

    step: ca.Function
    count: int
    N: int

    def inputs(self, j: int, x_prev: Any, u: Any, z: Any, params: Any, t0: Any,
               T: Any) -> list[Any]:
        """Step j's inputs (j = 0, ..., count - 1), from x_prev, the state it starts from."""
        t = t0
        for _ in range(j):  # the times as the integrator sums them
            t = t + T / self.N / self.count
        return [x_prev, u, z, params, t, T]

    def cut(self, x: Any, u: Any, z: Any, params: Any, t0: Any, T: Any) -> Cut:
        """The steps from (x, u, z) at t0, their outputs symbols of their own."""
        return Cut(self, x, u, z, params, t0, T)


class Cut:
    """An interval's steps from a grid point, their outputs Y = (y_1, ..., y_count) symbols:
    y_j = (x_j, q_j), the state after step j and the quadrature's increment over it."""

    def __init__(self, steps: Steps, x: Any, u: Any, z: Any, params: Any, t0: Any, T: Any):
        self.steps, self.x, self.u, self.z, self.params, self.t0, self.T = \
            steps, x, u, z, params, t0, T
        self.ny = int(steps.step.size1_out(0))
        self.Y = ca.SX.sym("Y", self.ny * steps.count)

    def state(self, j: int) -> Any:
        """x_j: the grid point's for j = 0, else step j's output."""
        return self.x if j == 0 else self.Y[(j - 1) * self.ny: j * self.ny - 1]

    def end(self) -> tuple[Any, Any, Any]:
        """(x at the interval's end, the quadrature, no equality rows), as Interval.step."""
        M, ny = self.steps.count, self.ny
        quad = sum((self.Y[j * ny + ny - 1] for j in range(1, M)), self.Y[ny - 1])
        return self.state(M), quad, ca.DM(0, 1)

    def inner(self) -> tuple[Any, Any, Any]:
        """The states where the steps meet, (X, Z, t) as integrators.explicit_points has them."""
        M = self.steps.count
        h = self.T / self.steps.N / M
        return (ca.horzcat(ca.SX(self.ny - 1, 0), *[self.state(j) for j in range(1, M)]),
                ca.SX(self.z.shape[0], M - 1),
                ca.horzcat(ca.SX(1, 0), *[self.t0 + j * h for j in range(1, M)]))

    def inputs(self) -> list[Any]:
        """Each step's inputs, stacked, in the symbols Y."""
        # (each one a column: vertcat takes an empty 1 x 0 for one structural zero)
        return [ca.vertcat(*map(ca.vec, self._inputs(j, self.state(j))))
                for j in range(self.steps.count)]

    def expansion(self) -> Any:
        """Y as the steps compute it, one after the other from the grid point."""
        ys, x = [], self.x
        for j in range(self.steps.count):
            ys.append(self.steps.step(*self._inputs(j, x)))
            x = ys[-1][: self.ny - 1]
        return ca.vertcat(*ys)

    def _inputs(self, j: int, x: Any) -> list[Any]:
        return self.steps.inputs(j, x, self.u, self.z, self.params, self.t0, self.T)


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
    inside = _inside(method, count)

    def points(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        X, Z, times = inner(x, u, z, params, t0, T)
        return X[:, inside], Z[:, inside] if Z.shape[1] else Z, times[:, inside]
    explicit = method.integrator not in ("collocation", "discrete")
    nodes = integrators.explicit_nodes(stage, method.N, method.steps, method.integrator) \
        if explicit else None
    steps = Steps(integrators.explicit_step(stage, method.N, method.steps, method.integrator),
                  method.steps, method.N) if explicit and stage.symbolic is ca.SX else None
    return Interval((), step, integrator, symbolic, points if inner else None, len(inside),
                    nodes, steps)


def _inside(method: Method, count: int) -> list[int]:
    """The inner points that are not the interval's end: Radau's last collocation point is
    x_{k+1}, where a path constraint holds as at its grid point (include_last deciding for
    x_N): counted once, there."""
    radau_end = method.integrator == "collocation" or method.type == "direct_collocation"
    last_is_end = radau_end and abs(float(ca.collocation_points(method.degree,
                                                                 method.scheme)[-1]) - 1) < 1e-12
    return [c for c in range(count) if not (last_is_end and c == count - 1)]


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
    inside = _inside(method, d * M)

    def points(x: Any, u: Any, z: Any, local: dict, params: Any, t0: Any, T: Any):
        h = T / N / M
        times = ca.horzcat(*[t0 + (m + tau[j]) * h for m in range(M) for j in range(d)])
        zc = local.get("zc", ca.DM(0, d * M))
        return local["xc"][:, inside], zc[:, inside] if zc.shape[1] else zc, times[:, inside]
    simulator = integrators.collocation(stage, N, M, d, method.scheme)
    return Interval(blocks, step, simulator, stage.symbolic, points, len(inside))


INTERVALS: dict[str, Callable[[Stage, Method], Interval]] = {
    "multiple_shooting": shooting_interval, "single_shooting": shooting_interval,
    "direct_collocation": collocation_interval,
}
