"""One-interval integrators: x(t0) -> x(t0 + T/N), with the integral term as a quadrature.

Every integrator is a CasADi Function  I(x0, u, z0, ps, t0, T) -> (xf, qf, zf), where ps is
the stage parameter vector and z0 a guess for the algebraic states (used by collocation).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca

from impactc.transcription.point_functions import Stage


def explicit(stage: Stage, N: int, steps: int, scheme: str) -> ca.Function:
    """RK4 or explicit Euler with ``steps`` equal steps per interval."""
    inputs = stage.fresh_inputs()
    x, q, _ = _explicit_steps(stage, N, steps, scheme, inputs)
    return ca.Function("integrator", inputs, [x, q, inputs[2]],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["xf", "qf", "zf"])


def explicit_points(stage: Stage, N: int, steps: int, scheme: str) -> ca.Function:
    """The states where the ``steps`` steps of an interval meet (steps - 1 columns), and their
    times: (x0, u, z0, ps, t0, T) -> (X, Z, t), where a constraint with grid: integrator holds
    inside the interval."""
    inputs = stage.fresh_inputs()
    _, _, inner = _explicit_steps(stage, N, steps, scheme, inputs)
    t0, T = inputs[4], inputs[5]
    h = T / N / steps
    X = ca.horzcat(stage.symbolic(stage.nx, 0), *inner)
    times = ca.horzcat(stage.symbolic(1, 0), *[t0 + j * h for j in range(1, steps)])
    return ca.Function("points", inputs, [X, stage.symbolic(stage.nz, steps - 1), times],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["X", "Z", "t"])


def explicit_nodes(stage: Stage, N: int, steps: int, scheme: str) -> ca.Function:
    """Where a Gauss-Newton Hessian of the integral samples J' H J, and its weights:
    (x0, u, z0, ps, t0, T) -> (Y, t, w), one column per sample, int J(t)' H J(t) dt ~ sum_j
    w_j J_j' H_j J_j with J_j the Jacobian of (Y_j, u) in (x0, u) (the curvature of Y_j
    dropped). RK4: Simpson's rule over the points where the steps meet (over each step, its
    midpoint the mean of RK4's two midpoint stages, where the steps are odd), the interval's
    start, whose J is the identity, among them: a rule of RK4's order with two products where
    RK4's own nodes need eight (the chain's Hessian 20,155 instructions against 47,637).
    Euler: its own nodes, each step's start."""
    inputs = stage.fresh_inputs()
    x0, t0, T = inputs[0], inputs[4], inputs[5]
    h = T / N / steps
    nodes: list[tuple[Any, Any, Any]] = []
    _, _, inner = _explicit_steps(stage, N, steps, scheme, inputs, nodes, with_end=True)
    if scheme == "euler":
        samples = nodes
    elif steps % 2 == 0:
        samples = [(y, t0 + j * h, h / 3 * (1 if j in (0, steps) else 2 + 2 * (j % 2)))
                   for j, y in enumerate([x0, *inner])]
    else:
        starts = [x0, *inner[:-1]]
        samples = []
        for j in range(steps):
            mid = (nodes[4 * j + 1][0] + nodes[4 * j + 2][0]) / 2
            samples += [(starts[j], t0 + j * h, h / 6 * (1 if j == 0 else 2)),
                        (mid, t0 + (j + 0.5) * h, 4 * h / 6)]
        samples.append((inner[-1], t0 + steps * h, h / 6))
    return ca.Function("nodes", inputs, [ca.horzcat(*(y for y, _, _ in samples)),
                                         ca.horzcat(*(t for _, t, _ in samples)),
                                         ca.horzcat(*(w for _, _, w in samples))],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["Y", "t", "w"])


def _explicit_steps(stage: Stage, N: int, steps: int, scheme: str, inputs: list[Any],
                    nodes: list[tuple[Any, Any, Any]] | None = None, with_end: bool = False
                    ) -> tuple[Any, Any, list[Any]]:
    """(x at the interval's end, the quadrature, the states between the steps and, with_end,
    the end); the integrand's evaluations (state, time, weight) appended to ``nodes``."""
    x0, u, z0, ps, t0, T = inputs
    rhs = stage.rhs  # (x, u, z, ps, t, T) -> (ode, alg, quad)
    h = T / N / steps
    seen = [] if nodes is None else nodes

    def f(x: Any, t: Any, weight: Any) -> tuple[Any, Any]:
        ode, _, quad = rhs(x, u, z0, ps, t, T)
        seen.append((x, t, weight))
        return ode, quad

    x, q, t, inner = x0, 0, t0, []
    for _ in range(steps):
        x, dq = _one_step(f, x, t, h, scheme)
        q, t = q + dq, t + h
        inner.append(x)
    return x, q, inner if with_end else inner[:-1]


def _one_step(f: Callable[[Any, Any, Any], tuple[Any, Any]], x: Any, t: Any, h: Any,
              scheme: str) -> tuple[Any, Any]:
    """One step of length h from (x, t): the next state and the quadrature's increment, for f
    (x, t, weight) -> (ode, quad)."""
    if scheme == "euler":
        dx, dq = f(x, t, h)
    else:
        k1, q1 = f(x, t, h / 6)
        k2, q2 = f(x + h / 2 * k1, t + h / 2, h / 3)
        k3, q3 = f(x + h / 2 * k2, t + h / 2, h / 3)
        k4, q4 = f(x + h * k3, t + h, h / 6)
        dx, dq = (k1 + 2 * k2 + 2 * k3 + k4) / 6, (q1 + 2 * q2 + 2 * q3 + q4) / 6
    return x + h * dx, h * dq


def explicit_step(stage: Stage, N: int, steps: int, scheme: str) -> ca.Function:
    """One of the ``steps`` steps of an interval: (x, u, z, ps, t, T) -> y = (the state at
    t + h, the quadrature's increment over the step), h = T/N/steps; the interval's
    integrator is ``steps`` of them, each from the last one's state at t + h (the same
    expressions: `explicit` is their composition)."""
    inputs = stage.fresh_inputs()
    x, u, z, ps, t, T = inputs

    def f(xs: Any, ts: Any, weight: Any) -> tuple[Any, Any]:
        ode, _, quad = stage.rhs(xs, u, z, ps, ts, T)
        return ode, quad

    x_next, dq = _one_step(f, x, t, T / N / steps, scheme)
    return ca.Function("step", inputs, [ca.vertcat(x_next, dq)],
                       ["x", "u", "z", "ps", "t", "T"], ["y"])


def discrete(stage: Stage) -> ca.Function:
    """A discrete-time model: the next state is the model's equation itself."""
    x0, u, z0, ps, t0, T = stage.fresh_inputs()
    x_next, _, quad = stage.rhs(x0, u, z0, ps, t0, T)
    return ca.Function("integrator", [x0, u, z0, ps, t0, T], [x_next, quad * 0, z0],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["xf", "qf", "zf"])


def collocation_equations(stage: Stage, degree: int, scheme: str) -> Callable[..., Any]:
    """The collocation conditions of one step of length h, from x0 over the points' X, Z.

    Returns (residual, x_end, quadrature) for X (nx x d), Z (nz x d).
    """
    tau = ca.collocation_points(degree, scheme)
    C, D, B = ca.collocation_coeff(tau)

    def equations(x0: Any, X: Any, Z: Any, u: Any, ps: Any, t0: Any, T: Any, h: Any):
        points = ca.horzcat(x0, X)
        residuals, quad = [], 0
        for j in range(degree):
            ode, alg, q = stage.rhs(X[:, j], u, Z[:, j], ps, t0 + tau[j] * h, T)
            residuals += [h * ode - ca.mtimes(points, C[:, j]), alg]
            quad += B[j] * q * h
        return ca.vertcat(*residuals), ca.mtimes(points, D), quad

    return equations


def collocation(stage: Stage, N: int, steps: int, degree: int, scheme: str) -> ca.Function:
    """An implicit collocation integrator for DAEs: the conditions are solved by Newton."""
    inputs, (x, q, z_last, _, _, _) = _collocation_steps(stage, N, steps, degree, scheme)
    return ca.Function("integrator", inputs, [x, q, z_last],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["xf", "qf", "zf"])


def collocation_points(stage: Stage, N: int, steps: int, degree: int,
                       scheme: str) -> ca.Function:
    """The collocation integrator's points: (x0, u, z0, ps, t0, T) -> (X, Z, t), the states
    and algebraic states at every collocation point of the interval, and their times."""
    inputs, (_, _, _, X, Z, times) = _collocation_steps(stage, N, steps, degree, scheme)
    return ca.Function("points", inputs, [X, Z, times],
                       ["x0", "u", "z0", "ps", "t0", "T"], ["X", "Z", "t"])


def _collocation_steps(stage: Stage, N: int, steps: int, degree: int,
                       scheme: str) -> tuple[list[Any], tuple[Any, ...]]:
    nx, nz = stage.nx, stage.nz
    x0, u, z0, ps, t0, T = inputs = stage.fresh_inputs(ca.MX)  # a rootfinder only takes MX
    h = T / N / steps
    tau = ca.collocation_points(degree, scheme)
    equations = collocation_equations(stage, degree, scheme)
    xs, ps_s, u_s, t_s, T_s = (stage.symbolic.sym(n, s.shape[0]) for n, s in
                               (("xs", x0), ("pss", ps), ("us", u), ("ts", t0), ("Ts", T)))
    V = stage.symbolic.sym("V", (nx + nz) * degree)
    X = ca.reshape(V[: nx * degree], nx, degree)
    Z = ca.reshape(V[nx * degree:], nz, degree)
    residual, x_end, quad = equations(xs, X, Z, u_s, ps_s, t_s, T_s, T_s / N / steps)
    G = ca.Function("G", [V, ca.vertcat(xs, u_s, ps_s, t_s, T_s)], [residual, x_end, quad])
    solve = ca.rootfinder("newton_step", "fast_newton", G,
                          {"abstol": 1e-12, "max_iter": 20, "error_on_fail": False})
    x, q, t = x0, 0, t0
    guess = ca.vertcat(ca.repmat(x0, degree, 1), ca.repmat(z0, degree, 1))
    z_last = z0
    points_x, points_z, times = [], [], []
    for _ in range(steps):
        V_sol, x_next, dq = solve(guess, ca.vertcat(x, u, ps, t, T))
        points_x.append(ca.reshape(V_sol[: nx * degree], nx, degree))
        points_z.append(ca.reshape(V_sol[nx * degree:], nz, degree))
        times += [t + tau[j] * h for j in range(degree)]
        z_last = V_sol[nx * degree + nz * (degree - 1):] if nz else z0
        x, q, t = x_next, q + dq, t + h
        guess = ca.vertcat(ca.repmat(x, degree, 1), ca.repmat(z_last, degree, 1))
    return inputs, (x, q, z_last, ca.horzcat(*points_x), ca.horzcat(*points_z),
                    ca.horzcat(*times))
