"""Stage: solver configuration. Every solver and QP solver gives the reference optimum."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import reference_ocp as ref
from test_transcription import motor, pendulum, tracking

from impactc.errors import ProblemError
from impactc.frontend.overrides import Overrides
from impactc.frontend.problem import SolverConfig
from impactc.pipeline import compile_nlp
from impactc.registries import QPSOLS, SOLVERS
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli


@pytest.fixture(scope="module")
def references() -> dict[str, float]:
    return {"motor": ref.solve(motor())[0], "pendulum": ref.solve(pendulum())[0],
            "tracking": ref.solve(tracking())[0]}


def solve(name: str, config: SolverConfig, **overrides):
    nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml", Overrides(**overrides))
    return Solver(nlp, config).solve()


# the relative accuracy each QP solver reaches inside sqpmethod with our settings
QPSOL_TOLERANCE = {"qrqp": 1e-8, "osqp": 1e-7, "hpipm": 1e-8, "daqp": 1e-4, "piqp": 1e-7,
                   "proxqp": 1e-6, "ipqp": 1e-7}


def test_every_qpsol_has_a_tolerance() -> None:
    assert set(QPSOL_TOLERANCE) == set(QPSOLS)


@pytest.mark.parametrize("qpsol", sorted(QPSOLS))
@pytest.mark.parametrize("name", ["motor", "tracking"])
def test_sqpmethod_with_each_qpsol_on_a_qp(name: str, qpsol: str, references) -> None:
    result = solve(name, SolverConfig("sqpmethod", qpsol, {"max_iter": 50}))
    assert result.success, result.status
    assert result.objective == pytest.approx(references[name], rel=QPSOL_TOLERANCE[qpsol])


# osqp needs convex QP subproblems: the exact Hessian of the pendulum is indefinite
NONCONVEX_QPSOLS = sorted(set(QPSOLS) - {"osqp"})


@pytest.mark.parametrize("qpsol", NONCONVEX_QPSOLS)
def test_sqpmethod_with_each_qpsol_on_an_nlp(qpsol: str, references) -> None:
    result = solve("pendulum", SolverConfig("sqpmethod", qpsol, {"max_iter": 100}))
    assert result.success, result.status
    assert result.objective == pytest.approx(references["pendulum"],
                                             rel=max(QPSOL_TOLERANCE[qpsol], 1e-6))


@pytest.mark.parametrize("name", ["ipopt", "fatrop"])
@pytest.mark.parametrize("problem", ["motor", "pendulum"])
def test_nlp_solvers(name: str, problem: str, references) -> None:
    result = solve(problem, SolverConfig(name))
    assert result.success, result.status
    assert result.objective == pytest.approx(references[problem], rel=1e-6)


@pytest.mark.parametrize("name", ["clarabel", "piqp", "osqp", "qrqp"])
@pytest.mark.parametrize("problem", ["motor", "tracking"])
def test_qp_solvers_agree_with_sqpmethod_and_the_reference(name: str, problem: str,
                                                           references) -> None:
    sqp = solve(problem, SolverConfig("sqpmethod", "qrqp"))
    direct = solve(problem, SolverConfig(name))
    assert direct.success, direct.status
    assert direct.objective == pytest.approx(references[problem], rel=1e-6)
    assert direct.objective == pytest.approx(sqp.objective, rel=1e-6)
    np.testing.assert_allclose(direct.U, sqp.U, atol=1e-3)


@pytest.mark.parametrize("name", ["clarabel", "piqp", "osqp", "qrqp"])
def test_qp_solver_refused_on_an_nlp_with_the_nonlinear_term(name: str) -> None:
    with pytest.raises(ProblemError) as err:
        solve("pendulum", SolverConfig(name))
    messages = [(d.position.line, d.message) for d in err.value.diagnostics]
    assert "solves QPs only" in messages[0][1]
    # the ODEs of dpos and dtheta in problems/pendulum.yaml are nonlinear
    source = (ROOT / "problems" / "pendulum.yaml").read_text().splitlines()
    expected = {n for n, text in enumerate(source, 1) if re.match(r"\s+d(pos|theta): \(", text)}
    assert len(expected) == 2
    lines = {line for line, message in messages if "is nonlinear" in message}
    assert expected <= lines


def test_qp_refusal_from_the_command_line() -> None:
    result = run_cli("solve", "problems/cart_pendulum.yaml", "--solver", "clarabel")
    assert result.returncode == 1
    assert "problems/models/cart_pendulum_model.yaml:21:" in result.stderr
    assert "the ODE of 'dpos' is nonlinear" in result.stderr
    assert "Traceback" not in result.stderr


def test_free_time_is_not_a_qp() -> None:
    with pytest.raises(ProblemError) as err:
        solve("min_time", SolverConfig("clarabel"))
    assert any("free end time" in d.message for d in err.value.diagnostics)


def test_registry_knows_what_each_solver_accepts_and_exports() -> None:
    assert SOLVERS["sqpmethod"].accepts == "nlp" and SOLVERS["sqpmethod"].codegen
    assert SOLVERS["clarabel"].accepts == "qp" and not SOLVERS["clarabel"].codegen
    assert not SOLVERS["ipopt"].codegen and QPSOLS["qrqp"].codegen


# -- the command line --

def test_solve_json_has_the_documented_keys() -> None:
    result = run_cli("solve", "--json", "problems/motor.yaml")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ("success", "status", "solver_status", "residuals", "objective", "iterations",
                "t_wall", "T", "x_opt", "u_opt", "z_opt"):
        assert key in data
    assert data["status"] == "solved" and data["success"] is True
    assert set(data["residuals"]) == {"primal", "dual", "complementarity"}
    assert max(data["residuals"].values()) < 1e-6
    assert set(data["x_opt"]) == {"theta", "omega"} and len(data["x_opt"]["theta"]) == 51
    assert len(data["u_opt"]["v"]) == 50 and data["z_opt"] == {}
    assert data["objective"] == pytest.approx(ref.solve(motor())[0], rel=1e-6)


def test_solve_text_report() -> None:
    result = run_cli("solve", "problems/motor.yaml")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    for fragment in ("status     solved (success; sqpmethod+qrqp said no_step_taken)",
                     "residuals  primal ", "(impactc's check)", "objective", "iterations",
                     "wall time", "T          0.1666", "u(0)       v = -10", "theta [rad]",
                     "omega [rad/s]", "v [V]"):
        assert fragment in out


def test_set_changes_the_optimum_as_the_reference_says() -> None:
    result = run_cli("solve", "--json", "problems/motor.yaml", "--set", "x_s=[-1, 0]",
                     "--set", "R=0.1")
    assert result.returncode == 0, result.stderr
    Q, xs = np.diag([100.0, 1.0]), np.array([-1.0, 0.0])
    reference = motor()
    reference.integral = lambda x, u, z, t: (x - xs).T @ Q @ (x - xs) + 0.1 * u ** 2
    reference.terminal = lambda x, T: (x - xs).T @ Q @ (x - xs)
    assert json.loads(result.stdout)["objective"] == pytest.approx(ref.solve(reference)[0],
                                                                   rel=1e-6)


def test_set_with_a_wrong_shape_or_name_or_json() -> None:
    shape = run_cli("solve", "problems/motor.yaml", "--set", "x_s=[1, 2, 3]")
    assert shape.returncode == 1 and "shape 3 but the parameter's shape is 2" in shape.stderr
    name = run_cli("solve", "problems/motor.yaml", "--set", "x_z=[1, 2]")
    assert name.returncode == 2 and "unknown parameter 'x_z' (did you mean" in name.stderr
    bad = run_cli("solve", "problems/motor.yaml", "--set", "x_s=[1,")
    assert bad.returncode == 2 and "VALUE must be JSON" in bad.stderr


def test_overrides_of_method_and_solver() -> None:
    result = run_cli("solve", "--json", "problems/motor.yaml", "--method", "direct_collocation",
                     "--N", "20", "--solver", "ipopt")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["solver"] == "ipopt" and data["N"] == 20
    expected = ref.solve(motor(20), method="collocation")[0]
    assert data["objective"] == pytest.approx(expected, rel=1e-6)
    euler = run_cli("solve", "--json", "problems/motor.yaml", "--integrator", "euler",
                    "--qpsol", "osqp")
    assert euler.returncode == 0, euler.stderr
    data = json.loads(euler.stdout)
    assert data["solver"] == "sqpmethod+osqp"
    assert data["objective"] == pytest.approx(ref.solve(motor(), method="euler")[0], rel=1e-6)


def test_integrator_override_refused_on_a_dae() -> None:
    result = run_cli("solve", "problems/cart_pendulum_dae.yaml", "--integrator", "rk4")
    assert result.returncode == 1 and "cannot integrate a DAE" in result.stderr


def test_solver_failure_exits_3(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "pendulum.yaml").read_text().replace("max_iter: 50",
                                                                      "max_iter: 1")
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = run_cli("solve", str(path))
    assert result.returncode == 3
    assert "not solved: max_iter (sqpmethod+qrqp said Maximum_Iterations_Exceeded" in \
        result.stderr


def test_plot(tmp_path: Path) -> None:
    out = tmp_path / "motor.png"
    result = run_cli("solve", "problems/motor.yaml", "--plot", str(out))
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
