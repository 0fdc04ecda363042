"""Stage: export, impactc_sqp's exact Hessian composed from one integrator step's
(export/backends/step_hessian.py). The reference is CasADi's Hessian of the class's own
functions, the whole interval differentiated at once, at random points, for problems whose
Lagrangian reaches the steps' outputs every way it can: the dynamics and the quadrature, a
term at the interval's end (a terminal term in u), a nonlinear `grid: integrator`
constraint at the points where the steps meet, a free horizon (T inside every step), a
time-varying model, scaled states, and Euler."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impactc.export.backends.impactc_sqp import class_functions
from impactc.pipeline import compile_nlp

from conftest import ROOT

# a nonlinear model whose stage Lagrangian depends on the steps' outputs in every way above
EVERY_WAY = """\
impactc: 1
name: every_way
model:
  differential_states:
    - {{name: p, scale: 2}}
    - {{name: v}}
  controls:
    - {{name: a}}
  equations:
    inline:
      ode:
        p: v
        v: a - sin(p) - 0.1*v*v*t
horizon:
  T: {horizon}
initial_guess:
  p: {{from: 0, to: 1}}
  v: 0.5
objective:
  integral: p*p*v + a*a
  terminal: {terminal}
constraints:
  - {{at: t0, expr: x == 0}}
  - {{expr: "p*v <= 2", grid: integrator}}
  - expr: -1 <= a <= 1
method:
  type: multiple_shooting
  N: 4
  integrator: {integrator}
  steps: {steps}
solver:
  name: impactc_sqp
"""

VARIANTS = {
    "free T, terminal in u, rk4, 3 steps": dict(
        horizon="{free: true, guess: 1.5, min: 0.1, max: 10}", terminal="T + a*a*p*v",
        integrator="rk4", steps=3),
    "fixed T, euler, 2 steps": dict(horizon="1.5", terminal="p*p*v", integrator="euler",
                                    steps=2),
    "one rk4 step": dict(horizon="1.5", terminal="a*a*p", integrator="rk4", steps=1),
}


def _written(tmp_path: Path, variant: str) -> Path:
    path = tmp_path / "every_way.yaml"
    path.write_text(EVERY_WAY.format(**VARIANTS[variant]))
    return path


def _reference(c) -> ca.Function:
    """CasADi's Hessian of the class's own (expanded) functions."""
    x, u = ca.SX.sym("x", c.nx), ca.SX.sym("u", c.nu)
    ps, lam = ca.SX.sym("ps", c.bounds.size1_in(0)), ca.SX.sym("lam", c.nx_next)
    mu, sigma = ca.SX.sym("mu", c.ng), ca.SX.sym("sigma")
    v = ca.vertcat(x, u)
    lagrangian = sigma * c.cost(x, u, ps) + ca.dot(lam, c.dynamics(x, u, ps)) + \
        ca.dot(mu, c.constraints(x, u, ps))
    H = ca.hessian(lagrangian, v)[0]
    return ca.Function("reference", [x, u, ps, lam, mu, sigma],
                       [H[:c.nx, :c.nx], H[c.nx:, :c.nx], H[c.nx:, c.nx:]])


def _assert_composed_equals_reference(nlp, points: int = 3) -> int:
    """Every class with steps: the composed Hessian calls the step's Hessian and equals the
    reference at random points; returns how many classes were compared."""
    rng = np.random.default_rng(7)
    compared = 0
    for c in nlp.stages.classes:
        if c.composition is None:
            continue
        hess = class_functions(c, "exact")["hess"]
        assert "step_hessian" in {f.name() for f in hess.find_functions()}
        reference = _reference(c)
        for _ in range(points):
            args = [rng.uniform(-1, 1, reference.size1_in(i)) for i in range(6)]
            args[5] = rng.uniform(0.5, 2)
            if c.block("T") is not None:  # a free horizon: keep T positive
                args[0][c.block("T").offset] = rng.uniform(0.5, 2)
            for got, want in zip(hess(*args), reference(*args), strict=True):
                np.testing.assert_allclose(np.array(ca.densify(got)),
                                           np.array(ca.densify(want)), rtol=1e-11, atol=1e-11)
        compared += 1
    return compared


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_the_composed_hessian_is_the_intervals(tmp_path: Path, variant: str) -> None:
    nlp = compile_nlp(_written(tmp_path, variant))
    assert _assert_composed_equals_reference(nlp) >= 1


@pytest.mark.parametrize("name", ["chain", "cart_pendulum"])
def test_the_composed_hessian_of_the_examples(name: str) -> None:
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml")
    assert _assert_composed_equals_reference(nlp, points=2) >= 1


def test_the_end_of_the_horizon_is_composed_too(tmp_path: Path) -> None:
    """A terminal term in u is taken at the last interval's end: that class's Lagrangian has
    curvature in its last step's output, and it is composed like the others."""
    nlp = compile_nlp(_written(tmp_path, "free T, terminal in u, rk4, 3 steps"))
    ends = [c for c in nlp.stages.classes if len(c.points) == 2]
    assert ends and all(c.composition is not None for c in ends)


def test_the_chains_composed_hessian_is_a_fraction_of_the_code() -> None:
    """What the composition is for: the chain's exact Hessian was one function of 50,809
    instructions; composed, it and the step's derivatives are well under half of that."""
    nlp = compile_nlp(ROOT / "problems" / "chain.yaml")
    c = next(c for c in nlp.stages.classes if c.composition is not None)
    hess = class_functions(c, "exact")["hess"]
    total = hess.n_instructions() + sum(f.n_instructions() for f in hess.find_functions())
    whole = _reference(c).n_instructions()
    assert total < 0.6 * whole, (total, whole)
