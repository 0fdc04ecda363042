"""A stage's exact Hessian composed from one integrator step's, step by step.

A class with an explicit integrator of M steps is L(v) = Phi(v, y_1, ..., y_M), v = (x, u),
y_j = s(a_j(v, y_{j-1})) (stage_ocp.Composition). Differentiating the whole interval at once
writes the curvature of every step into one function of M times the code (the chain's
50,809 instructions, 20-28 s for GCC). Here the step's Jacobian and its weighted Hessian are
functions of their own, called once per step, and the Hessian is assembled from them:

    forward   D_j = dy_j/dv = C_j T_j,  T_j = da_j/dv = P_j E,  E = d(v, Y)/dv = [I; D_1; ...]
    reverse   ybar_j = dPhi/dy_j + sum_{k > j} (P_k' C_k' ybar_k)[y_j]
    Hessian   E' Phi'' E + sum_j T_j' (ybar_j' s)''(a_j) T_j

with C_j = ds/da at a_j, P_j = da_j/d(v, Y) (a_j is affine in them), abar_j = C_j' ybar_j.
The same numbers as the interval's own Hessian to rounding, in fewer instructions (the
chain's 11,830 and the step's derivatives against 50,809, a call 24 % faster) and a fifth
of the time to compile.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from impactc.transcription.curvature import symmetric_product
from impactc.transcription.stage_ocp import Composition

# the step's derivative functions, made once per step and set of varying inputs: every class
# of a problem calls the same ones (its generated code has them once)
_made: dict[tuple[str, tuple[int, ...]], tuple[ca.Function, ca.Function]] = {}


def composed_hessian(c: Composition, x: Any, u: Any, ps: Any, lam: Any, mu: Any,
                     sigma: Any) -> Any:
    """The Hessian in (x, u) of sigma l + lam'F + mu'g, through the steps one by one."""
    Y = ca.SX.sym("Y", c.cut.size1_in(3))
    F, cost, g = c.cut(x, u, ps, Y)
    lagrangian = sigma * cost + ca.dot(lam, F) + ca.dot(mu, g)
    v = ca.vertcat(x, u)
    W = ca.vertcat(v, Y)  # the cut's variables
    n, ny = v.shape[0], c.step.size1_out(0)
    count = Y.shape[0] // ny
    a_of = [_split(c.step, a) for a in c.inputs.call([x, u, ps, Y])]
    varying = tuple(i for i in range(c.step.n_in())
                    if any(ca.depends_on(a[i], W) for a in a_of))
    # a step's inputs are affine in the cut's variables (a state's scale, the controls, the
    # time ps T + j h, a free T): their own curvature, E' (abar' a)'' E, is zero
    assert not any(ca.depends_on(ca.jacobian(ca.vertcat(*a), W), W) for a in a_of)
    jacobian, hessian = _derivatives(c.step, varying)
    values = ca.SX.zeros(Y.shape[0])  # Y as the steps compute it, filled forward

    def at(expr: Any) -> Any:
        return ca.substitute(expr, Y, values)

    E = ca.SX(n + Y.shape[0], n)
    E[:n, :n] = ca.SX.eye(n)
    args, P, T, C = [], [], [], []
    for j, a in enumerate(a_of):
        args.append([at(part) for part in a])
        P.append(at(ca.jacobian(ca.vertcat(*(a[i] for i in varying)), W)))
        T.append(ca.mtimes(P[j], E))
        y, C_j = jacobian(*args[j])
        C.append(C_j)
        values[j * ny:(j + 1) * ny] = y
        E[n + j * ny: n + (j + 1) * ny, :] = ca.mtimes(C_j, T[j])
    W_bar = at(ca.gradient(lagrangian, W))
    H = symmetric_product(E, ca.mtimes(at(ca.hessian(lagrangian, W)[0]), E))
    for j in reversed(range(count)):
        y_bar = W_bar[n + j * ny: n + (j + 1) * ny]
        a_bar = ca.mtimes(C[j].T, y_bar)
        W_bar = W_bar + ca.mtimes(P[j].T, a_bar)
        H = H + symmetric_product(T[j], ca.mtimes(hessian(*args[j], y_bar), T[j]))
    return H


def _split(step: ca.Function, stacked: Any) -> list[Any]:
    """A step's stacked inputs as its inputs."""
    sizes = [0]
    for i in range(step.n_in()):
        sizes.append(sizes[-1] + step.size1_in(i))
    return [stacked[sizes[i]:sizes[i + 1]] for i in range(step.n_in())]


def _derivatives(step: ca.Function, varying: tuple[int, ...]) -> tuple[ca.Function,
                                                                        ca.Function]:
    """The step's (y, dy/da) and its Hessian in a of w'y, a the varying inputs: functions
    that the composed Hessian calls, not inlines (never_inline)."""
    key = (step.serialize(), varying)
    if key not in _made:
        inputs = step.sx_in()
        y = step(*inputs)
        a = ca.vertcat(*(inputs[i] for i in varying))
        w = ca.SX.sym("w", y.shape[0])
        options = {"never_inline": True, "cse": True}
        _made[key] = (
            ca.Function("step_jacobian", inputs, [y, ca.jacobian(y, a)], options),
            ca.Function("step_hessian", [*inputs, w], [ca.hessian(ca.dot(w, y), a)[0]],
                        options))
    return _made[key]
