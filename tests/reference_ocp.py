"""Independent reference transcriptions, written directly with CasADi's Opti.

Nothing here uses impactc: the models are Python functions written out by hand, the loops are
plain loops, the collocation coefficients come from numpy's polynomials. Each reference
follows the meaning fixed in the problem format (integral as an RK4/Euler quadrature state,
sum over k = 0..N-1, path constraints at k = 0..N with the last control held at k = N).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

Fn = Callable[..., Any]


@dataclass
class Ocp:
    nx: int
    nu: int
    ode: Fn  # (x, u, z, t) -> dx
    T: float | None  # None: free
    N: int
    nz: int = 0
    alg: Fn | None = None  # (x, u, z, t) -> 0
    integral: Fn | None = None  # (x, u, z, t)
    stage_sum: Fn | None = None  # (x, u, z, k)
    discrete: Fn | None = None  # (x, u, h) -> the next state: a discrete model, no ode
    rate_cost: Fn | None = None  # (u, u_previous) summed over k = 0..N-1, u_{-1} = u_prev
    rate_bounds: tuple[float, float] | None = None  # lo <= u_k - u_{k-1} <= hi, k = 0..N-1
    u_prev: Any = 0.0
    # soft constraints (expr(x, u), lo, hi, linear, quadratic, at "path" or "tf"): slacks
    # s >= 0 per side and grid point, lo - s <= expr <= hi + s', linear*s + quadratic*s^2 each
    soft: list[tuple[Fn, float, float, float, float, str]] = field(default_factory=list)
    # path constraints (expr(x, u), lo, hi) that hold inside each interval too: where its
    # integration steps meet, or at its collocation points (also give them in path)
    path_inner: list[tuple[Fn, float, float]] = field(default_factory=list)
    inner_all_but_last: bool = False  # path_inner not inside the last interval (do-mpc's)
    inner_skip_end: bool = False  # path_inner not at a collocation point that is x_{k+1}
    stage_sum_h: Fn | None = None  # (x, u, h): a sum term with the interval length h = T/N
    terminal: Fn | None = None  # (x, T)
    x0: Any = None  # x(0) == x0
    xf: dict[int, float] = field(default_factory=dict)  # x_i(T) == value
    u_bounds: tuple[float, float] | None = None
    path: list[tuple[Fn, float, float, bool, bool]] = field(default_factory=list)
    T_bounds: tuple[float, float, float] = (0.1, 10.0, 1.0)  # min, max, guess
    x_guess: Fn | None = None  # k -> x
    z_guess: Any = None
    u_guess: Any = None


def _rk4(ocp: Ocp, x: Any, u: Any, t: Any, h: Any, steps: int, euler: bool,
         inner_constraints: list) -> tuple[Any, Any]:
    def f(xq: Any, tt: Any) -> Any:
        q = ocp.integral(xq[:ocp.nx], u, None, tt) if ocp.integral else 0
        return ca.vertcat(ocp.ode(xq[:ocp.nx], u, None, tt), q)

    xq = ca.vertcat(x, 0)
    dt = h / steps
    for step in range(steps):
        if step > 0:
            for expr, lo, hi in ocp.path_inner:  # where two steps meet
                inner_constraints.append((expr(xq[:ocp.nx], u), lo, hi))
        if euler:
            xq = xq + dt * f(xq, t)
        else:
            k1 = f(xq, t)
            k2 = f(xq + dt / 2 * k1, t + dt / 2)
            k3 = f(xq + dt / 2 * k2, t + dt / 2)
            k4 = f(xq + dt * k3, t + dt)
            xq = xq + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t + dt
    return xq[:ocp.nx], xq[ocp.nx]


def lagrange_coefficients(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """C[r, j] = dl_r/dtau at tau_j, D[r] = l_r(1), B[j] = integral of l_j over [0, 1]."""
    points = np.concatenate([[0.0], tau])
    d = len(tau)
    C, D, B = np.zeros((d + 1, d)), np.zeros(d + 1), np.zeros(d)
    for r in range(d + 1):
        poly = np.poly1d([1.0])
        for s in range(d + 1):
            if s != r:
                poly *= np.poly1d([1.0, -points[s]]) / (points[r] - points[s])
        D[r] = poly(1.0)
        dpoly = np.polyder(poly)
        C[r] = [dpoly(tj) for tj in tau]
        if r > 0:
            B[r - 1] = np.polyint(poly)(1.0)
    return C, D, B


def solve(ocp: Ocp, method: str = "rk4", steps: int = 1, degree: int = 3,
          scheme: str = "radau") -> tuple[float, Any, Any]:
    """Solve by multiple shooting ('rk4', 'euler') or collocation ('collocation') with ipopt.

    Returns (objective, X (nx x N+1), T).
    """
    opti = ca.Opti()
    N = ocp.N
    X = opti.variable(ocp.nx, N + 1)
    U = opti.variable(ocp.nu, N)
    if ocp.T is None:
        T = opti.variable()
        opti.subject_to(opti.bounded(ocp.T_bounds[0], T, ocp.T_bounds[1]))
        opti.set_initial(T, ocp.T_bounds[2])
    else:
        T = ocp.T
    h = T / N
    J = 0
    Zk = opti.variable(ocp.nz, N + 1) if ocp.nz else None
    for k in range(N):
        t = k * h
        if method == "collocation":
            # `steps` finite elements of `degree` points each per interval
            tau = _points(degree, scheme)
            C, D, B = lagrange_coefficients(tau)
            he, start = h / steps, X[:, k]
            for m in range(steps):
                te = t + m * he
                Xc = opti.variable(ocp.nx, degree)
                Zc = opti.variable(ocp.nz, degree) if ocp.nz else None
                pts = ca.horzcat(start, Xc)
                for j in range(degree):
                    zj = Zc[:, j] if ocp.nz else None
                    tj = te + tau[j] * he
                    opti.subject_to(he * ocp.ode(Xc[:, j], U[:, k], zj, tj) == pts @ C[:, j])
                    at_end = m == steps - 1 and j == degree - 1 and abs(tau[j] - 1) < 1e-12
                    skip = (ocp.inner_all_but_last and k == N - 1) or \
                        (ocp.inner_skip_end and at_end)
                    for expr, lo, hi in [] if skip else ocp.path_inner:  # collocation points
                        opti.subject_to(opti.bounded(lo, expr(Xc[:, j], U[:, k]), hi))
                    if ocp.nz:
                        opti.subject_to(ocp.alg(Xc[:, j], U[:, k], zj, tj) == 0)
                        opti.set_initial(Zc[:, j], ocp.z_guess)
                    if ocp.integral:
                        J += he * B[j] * ocp.integral(Xc[:, j], U[:, k], zj, tj)
                    if ocp.x_guess:
                        opti.set_initial(Xc[:, j], ocp.x_guess(k + (m + 0.5) / steps))
                if m < steps - 1:
                    end = opti.variable(ocp.nx)
                    opti.subject_to(end == pts @ D)
                    if ocp.x_guess:
                        opti.set_initial(end, ocp.x_guess(k + (m + 1) / steps))
                    start = end
                else:
                    opti.subject_to(X[:, k + 1] == pts @ D)
        elif ocp.discrete:
            opti.subject_to(X[:, k + 1] == ocp.discrete(X[:, k], U[:, k], h))
        else:
            inner: list = []
            xn, q = _rk4(ocp, X[:, k], U[:, k], t, h, steps, method == "euler", inner)
            for e, lo, hi in inner:
                opti.subject_to(opti.bounded(lo, e, hi))
            opti.subject_to(X[:, k + 1] == xn)
            J += q
    if ocp.nz:
        for k in range(N + 1):
            opti.subject_to(ocp.alg(X[:, k], U[:, min(k, N - 1)], Zk[:, k], k * h) == 0)
            opti.set_initial(Zk[:, k], ocp.z_guess)
    for k in range(N):
        if ocp.stage_sum:
            J += ocp.stage_sum(X[:, k], U[:, k], None, k)
        if ocp.stage_sum_h:
            J += ocp.stage_sum_h(X[:, k], U[:, k], h)
        previous = U[:, k - 1] if k > 0 else ocp.u_prev
        if ocp.rate_cost:
            J += ocp.rate_cost(U[:, k], previous)
        if ocp.rate_bounds:
            opti.subject_to(opti.bounded(ocp.rate_bounds[0], U[:, k] - previous,
                                         ocp.rate_bounds[1]))
    if ocp.terminal:
        J += ocp.terminal(X[:, N], T)
    if ocp.x0 is not None:
        opti.subject_to(X[:, 0] == ocp.x0)
    for i, value in ocp.xf.items():
        opti.subject_to(X[i, N] == value)
    if ocp.u_bounds:
        opti.subject_to(opti.bounded(ocp.u_bounds[0], U, ocp.u_bounds[1]))
    for expr, lo, hi, first, last in ocp.path:
        for k in range(N + 1):
            if (k == 0 and not first) or (k == N and not last):
                continue
            opti.subject_to(opti.bounded(lo, expr(X[:, k], U[:, min(k, N - 1)]), hi))
    for expr, lo, hi, linear, quadratic, at in ocp.soft:
        for k in (range(N + 1) if at == "path" else [N]):
            e = expr(X[:, k], U[:, min(k, N - 1)])
            for bound, sign in ((lo, 1), (hi, -1)):
                if np.isfinite(bound):
                    slack = opti.variable()
                    opti.subject_to(slack >= 0)
                    opti.subject_to(sign * (e - bound) + slack >= 0)
                    J += linear * slack + quadratic * slack ** 2
    if ocp.x_guess:
        for k in range(N + 1):
            opti.set_initial(X[:, k], ocp.x_guess(k))
    if ocp.u_guess is not None:
        for k in range(N):
            opti.set_initial(U[:, k], ocp.u_guess)
    opti.minimize(J)
    opti.solver("ipopt", {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                         "tol": 1e-12,
                                                         "bound_relax_factor": 0}})
    sol = opti.solve()
    return float(sol.value(J)), sol.value(X), sol.value(T) if ocp.T is None else ocp.T


def _points(degree: int, scheme: str) -> np.ndarray:
    """Radau IIA (right end included) or Gauss-Legendre points on [0, 1]."""
    if scheme == "legendre":
        roots = np.polynomial.legendre.leggauss(degree)[0]
        return np.sort((roots + 1) / 2)
    # Radau IIA: roots of P_d(2t-1) - P_{d-1}(2t-1)
    coeffs = np.zeros(degree + 1)
    coeffs[degree], coeffs[degree - 1] = 1, -1
    roots = np.polynomial.legendre.legroots(coeffs)
    return np.sort((roots + 1) / 2)
