"""Stage: export, impactc_sqp's default Hessian (`hessian: auto`): which problems get it (a
quadratic objective, affine constraints: tracking MPC), and that the exported controller
takes the Gauss-Newton Hessian in a hot solve (its first iteration: tests/test_runtime.py
counts them on a toy in C) and the exact one in a cold solve. The references are the
solver's two explicit modes."""

from __future__ import annotations

import numpy as np
import pytest
from c_programs import run_loop

from impactc.export.backends.impactc_sqp import hessian_mode
from impactc.export.build import build
from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp

from conftest import ROOT, nlp_of


@pytest.mark.parametrize("name, mode", [
    ("chain", "auto"), ("cart_pendulum", "auto"), ("motor", "auto"), ("swingup", "auto"),
    ("race_car", "exact"),   # a nonlinear path constraint: its curvature would be dropped
    ("obstacle", "exact"),   # the obstacle's distance: the same
])
def test_least_squares_problems_get_the_auto_mode(name: str, mode: str) -> None:
    assert hessian_mode(nlp_of(name, solver="impactc_sqp")) == mode


def test_an_explicit_hessian_is_kept() -> None:
    options = {"hessian": "exact"}
    nlp = nlp_of("cart_pendulum", solver="impactc_sqp", solver_options=options)
    assert hessian_mode(nlp) == "exact"


def _rti_loop(builds, hessian: str, steps: int = 30) -> dict[str, list]:
    options = {"rti": True, "hessian": hessian}
    nlp = compile_nlp(ROOT / "problems" / "cart_pendulum.yaml",
                      Overrides(solver="impactc_sqp", solver_options=options))
    folder = builds.folder(f"cart_pendulum-rti-{hessian}",
                           lambda out: build(nlp, out, "cart_pendulum.yaml", smoke=False))
    return run_loop(folder, "cart_pendulum", steps)


@pytest.mark.c
@pytest.mark.slow
def test_a_hot_real_time_iteration_is_gauss_newtons(builds) -> None:
    """Real-time iterations: the first (cold, from the guess, its multipliers zero) is the same
    for all three; every later one is hot, and the auto mode's step is Gauss-Newton's, not the
    exact Hessian's (the exported glue wires both Hessians)."""
    auto, gn, exact = (_rti_loop(builds, h) for h in ("auto", "gauss_newton", "exact"))
    for loop in (auto, gn, exact):
        assert set(loop["status"]) <= {0, 7}  # 7: a real-time iteration's step
    u_auto, u_gn, u_exact = (np.array(loop["u"]) for loop in (auto, gn, exact))
    np.testing.assert_allclose(u_auto[0], u_exact[0], rtol=1e-12, atol=1e-12)
    # (the gauss_newton build's first, cold step was Gauss-Newton's too: what that left
    # behind fades in the later steps, as the loops contract)
    np.testing.assert_allclose(u_auto, u_gn, rtol=1e-8, atol=1e-8)
    assert np.abs(u_auto - u_exact).max() > 1e3 * np.abs(u_auto - u_gn).max()


PENDULUM_LIKE = """\
impactc: 1
name: swing
model:
  differential_states: [{name: x}]
  controls: [{name: u}]
  equations: {inline: {ode: {x: -2*sin(x) + u}}}
parameters:
  x0: {value: [0.5]}
horizon: {T: 1.0}
objective: {integral: 3*x**2 + u**2}
constraints:
  - {at: t0, expr: x == x0}
method: {type: multiple_shooting, N: 4, integrator: rk4, steps: 2}
solver: {name: impactc_sqp}
"""


def _rk4_samples(x: float, u: float, h: float, steps: int) -> list[tuple[float, float]]:
    """RK4 on x' = -2 sin(x) + u, written out: (state, weight) where the Gauss-Newton
    Hessian samples J'HJ, Simpson's rule: over the points where the steps meet (steps
    even), or over each step with the mean of RK4's two midpoint stages (steps odd)."""
    def f(y: float) -> float:
        return -2 * np.sin(y) + u
    points, mids = [x], []
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        mids.append(x + h / 4 * (k1 + k2))  # the mean of x + h/2 k1 and x + h/2 k2
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        points.append(x)
    if steps % 2 == 0:
        return [(y, h / 3 * (1 if j in (0, steps) else 4 if j % 2 else 2))
                for j, y in enumerate(points)]
    samples = []
    for j in range(steps):
        samples += [(points[j], h / 6 * (1 if j == 0 else 2)), (mids[j], 4 * h / 6)]
    return samples + [(points[-1], h / 6)]


@pytest.mark.parametrize("steps", [2, 3])
def test_the_gauss_newton_hessian_of_an_integral_drops_the_integrators_curvature(
        tmp_path, steps: int) -> None:
    """J'HJ by Simpson's rule, J by central differences of RK4 written out, against the
    stage's Gauss-Newton function; it differs from the cost's own Hessian (which has the
    curvature of RK4's states) and is positive semidefinite."""
    import casadi as ca
    path = tmp_path / "swing.yaml"
    path.write_text(PENDULUM_LIKE.replace("steps: 2", f"steps: {steps}"))
    nlp = compile_nlp(path, Overrides())
    c = nlp.stages.stage(1)
    assert c.gauss_newton is not None and c.nx == 1
    x, u, h, eps = 0.7, -0.4, 1.0 / 4 / steps, 1e-6
    ps = nlp.stages.stage_parameters(1, nlp.p_default)
    H = np.array(c.gauss_newton()(x, u, ps)).reshape(2, 2)
    expected = np.zeros((2, 2))
    samples = _rk4_samples(x, u, h, steps)
    assert sum(w for _, w in samples) == pytest.approx(1.0 / 4)
    for j, (_, weight) in enumerate(samples):
        dy_dx, dy_du = ((_rk4_samples(x + dx, u + du, h, steps)[j][0] -
                         _rk4_samples(x - dx, u - du, h, steps)[j][0]) / (2 * eps)
                        for dx, du in ((eps, 0.0), (0.0, eps)))
        J = np.array([[dy_dx, dy_du], [0.0, 1.0]])
        expected += weight * J.T @ np.diag([6.0, 2.0]) @ J
    np.testing.assert_allclose(H, expected, rtol=1e-7)
    assert np.all(np.linalg.eigvalsh(H) >= -1e-12)
    xs, us = ca.SX.sym("x"), ca.SX.sym("u")
    own = ca.Function("own", [xs, us], [ca.hessian(c.cost(xs, us, ps), ca.vertcat(xs, us))[0]])
    assert np.max(np.abs(np.array(own(x, u)) - H)) > 1e-4


def test_simpsons_gauss_newton_hessian_is_the_integral_of_jhj(tmp_path) -> None:
    """The rule's point: int_0^T/N J(t)' H J(t) dt, computed by a fine trapezoid over a fine
    RK4 of the written-out model, within 1e-3 of the stage's Gauss-Newton Hessian (3e-4
    here; J'HJ at RK4's own eight nodes is within 6e-5: both far closer than the curvature
    Gauss-Newton drops, 0.066 in H[0, 0] above)."""
    path = tmp_path / "swing.yaml"
    path.write_text(PENDULUM_LIKE)
    nlp = compile_nlp(path, Overrides())
    c = nlp.stages.stage(1)
    x, u, eps, fine = 0.7, -0.4, 1e-6, 2000
    ps = nlp.stages.stage_parameters(1, nlp.p_default)
    H = np.array(c.gauss_newton()(x, u, ps)).reshape(2, 2)

    def trajectory(x0: float, u0: float) -> np.ndarray:
        h, ys = 0.25 / fine, [x0]
        for _ in range(fine):
            ys.append(_rk4_samples(ys[-1], u0, h, 1)[-1][0])
        return np.array(ys)
    dx = (trajectory(x + eps, u) - trajectory(x - eps, u)) / (2 * eps)
    du = (trajectory(x, u + eps) - trajectory(x, u - eps)) / (2 * eps)
    integrand = np.array([np.array([[a, b], [0.0, 1.0]]).T @ np.diag([6.0, 2.0]) @
                          np.array([[a, b], [0.0, 1.0]]) for a, b in zip(dx, du, strict=True)])
    weights = np.full(fine + 1, 0.25 / fine)
    weights[[0, -1]] /= 2
    np.testing.assert_allclose(H, np.tensordot(weights, integrand, axes=1), atol=1e-3)


def test_a_linear_models_gauss_newton_hessian_is_the_costs_own() -> None:
    """The motor's states are linear in x_k and u_k: no curvature to drop."""
    import casadi as ca
    nlp = nlp_of("motor", solver="impactc_sqp")
    c = nlp.stages.stage(1)
    ps = nlp.stages.stage_parameters(1, nlp.p_default)
    v = ca.SX.sym("v", c.nx + c.nu)
    own = ca.hessian(c.cost(v[:c.nx], v[c.nx:], ps), v)[0]
    point = np.linspace(-1.0, 2.0, c.nx + c.nu)
    np.testing.assert_allclose(np.array(c.gauss_newton()(point[:c.nx], point[c.nx:], ps)),
                               np.array(ca.Function("own", [v], [own])(point)), rtol=1e-12,
                               atol=1e-12)
