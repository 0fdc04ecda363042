"""Stage: solve. Success means solved: a status is a success only when impactc's own check of
the residuals agrees, for every solver; the JSON output is strict."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver
from impactc.transcription.optimality import OptimalityCheck

from conftest import ROOT, run_cli

INTEGRATOR = """impactc: 1
name: chain
model:
  differential_states: [{name: p}]
  controls: [{name: u}]
  equations: {inline: {ode: {p: u}}}
method: {N: 10}
"""

UNBOUNDED = INTEGRATOR + "objective: {terminal: -p}\n"
# no control can reach p(T) = 5 from p(0) = 0 with |u| <= 1 over T = 1
INFEASIBLE = INTEGRATOR + """objective: {sum: u**2}
constraints:
  - {at: t0, expr: p == 0}
  - {at: tf, expr: p == 5}
  - expr: -1 <= u <= 1
"""
NEVER_TRUE = INTEGRATOR + """objective: {sum: u**2}
constraints:
  - expr: u**2 <= -1
"""

NLP_SOLVERS = ["sqpmethod", "ipopt", "fatrop"]
QP_SOLVERS = ["clarabel", "piqp", "osqp", "qrqp"]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "problem.yaml"
    path.write_text(text)
    return path


def strict_json(text: str) -> dict:
    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} is not JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("solver", NLP_SOLVERS + QP_SOLVERS)
def test_an_unbounded_problem_is_not_solved(tmp_path: Path, solver: str) -> None:
    result = run_cli("solve", "--json", str(write(tmp_path, UNBOUNDED)), "--solver", solver)
    assert result.returncode == 3, (solver, result.stdout, result.stderr)
    data = strict_json(result.stdout)
    assert data["success"] is False and data["status"] != "solved"
    if solver in ("clarabel", "piqp", "osqp"):
        assert data["status"] == "unbounded", data["solver_status"]


@pytest.mark.parametrize("solver", NLP_SOLVERS + QP_SOLVERS)
def test_an_infeasible_problem_is_not_solved(tmp_path: Path, solver: str) -> None:
    result = run_cli("solve", "--json", str(write(tmp_path, INFEASIBLE)), "--solver", solver)
    assert result.returncode == 3, (solver, result.stdout, result.stderr)
    data = strict_json(result.stdout)
    assert data["success"] is False
    if solver in ("ipopt", "clarabel", "piqp", "osqp"):
        assert data["status"] == "infeasible", data["solver_status"]


@pytest.mark.parametrize("solver", NLP_SOLVERS)
def test_a_constraint_that_never_holds_is_not_solved(tmp_path: Path, solver: str) -> None:
    result = run_cli("solve", "--json", str(write(tmp_path, NEVER_TRUE)), "--solver", solver)
    assert result.returncode == 3, (solver, result.stdout, result.stderr)
    assert strict_json(result.stdout)["success"] is False


@pytest.mark.parametrize("solver", NLP_SOLVERS)
def test_an_absurd_measurement_is_not_solved_and_the_json_stays_json(solver: str) -> None:
    result = run_cli("solve", "--json", "problems/motor.yaml", "--solver", solver,
                     "--set", "x_meas=[1e300, 0]")
    assert result.returncode == 3, (solver, result.stdout, result.stderr)
    data = strict_json(result.stdout)
    assert data["success"] is False and data["status"] in ("not_finite", "not_solved")


def test_crossed_bounds_from_a_parameter_are_infeasible_not_a_crash(tmp_path: Path) -> None:
    text = INTEGRATOR + """parameters: {umax: {value: 1}}
objective: {sum: u**2}
constraints:
  - expr: 0.5 <= u <= umax
"""
    result = run_cli("solve", "--json", str(write(tmp_path, text)), "--set", "umax=0")
    assert result.returncode == 3, result.stderr
    data = strict_json(result.stdout)
    assert data["status"] == "infeasible" and data["solver_status"] == "crossed bounds"


def test_the_check_is_impactc_s_own_and_catches_a_false_claim() -> None:
    """A point that is not a KKT point fails, whatever multipliers are offered."""
    nlp = compile_nlp(ROOT / "problems" / "motor.yaml")
    check = OptimalityCheck(nlp)
    solved = Solver(nlp).solve()
    assert solved.success and check.measure(solved.w, nlp.p_default).within()
    moved = solved.w.copy()
    moved[nlp.u_index[5]] += 1e-3  # off the optimum, still feasible (a control)
    assert not check.measure(moved, nlp.p_default, solved.lam_w, solved.lam_g).within()
    assert not check.measure(moved, nlp.p_default).within()  # nor with estimated multipliers


def test_the_check_accepts_every_solver_s_true_solution() -> None:
    for solver in ("ipopt", "clarabel", "piqp", "fatrop"):
        nlp = compile_nlp(ROOT / "problems" / "tracking.yaml", Overrides(solver=solver))
        result = Solver(nlp).solve()
        assert result.success, (solver, result.solver_status, result.residuals)
        assert np.isfinite(result.objective)
