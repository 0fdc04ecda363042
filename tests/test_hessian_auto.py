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
    np.testing.assert_allclose(u_auto, u_gn, rtol=1e-9, atol=1e-9)
    assert np.abs(u_auto - u_exact).max() > 1e-6
