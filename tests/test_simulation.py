"""Closed loops: `impactc simulate`, the compiled controller, and the paper's offset-free MPC."""

from __future__ import annotations

import csv
import shutil
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impactc.export.build import build
from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import CasadiController, CompiledController, Event, simulate
from impactc.simulate.plants import file_plant, model_plant
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli

sys.path.insert(0, str(ROOT / "examples" / "motor_offset_free"))
import offset_free  # noqa: E402

MOTOR = ROOT / "problems" / "motor.yaml"


def rk4_motor(x: np.ndarray, u: float, dt: float, b: float = 230.0, substeps: int = 20):
    def f(s):
        return np.array([s[1], -12.5 * s[1] + b * u])
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def casadi_motor_mpc(x_meas: np.ndarray, x_s: np.ndarray) -> float:
    """The motor OCP written directly with CasADi (Opti, multiple shooting, RK4)."""
    opti, N, T = ca.Opti(), 50, 0.1666
    X, U = opti.variable(2, N + 1), opti.variable(1, N)
    Q, R, h = np.diag([100.0, 1.0]), 0.01, T / N
    J = 0
    for k in range(N):
        def f(x, u):
            return ca.vertcat(x[1], -12.5 * x[1] + 230 * u, (x - x_s).T @ Q @ (x - x_s)
                              + R * u ** 2)
        z = ca.vertcat(X[:, k], 0)
        k1 = f(z[:2], U[k])
        k2 = f(z[:2] + h / 2 * k1[:2], U[k])
        k3 = f(z[:2] + h / 2 * k2[:2], U[k])
        k4 = f(z[:2] + h * k3[:2], U[k])
        step = h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        opti.subject_to(X[:, k + 1] == X[:, k] + step[:2])
        J += step[2]
    J += (X[:, N] - x_s).T @ Q @ (X[:, N] - x_s)
    opti.subject_to(X[:, 0] == x_meas)
    opti.subject_to(opti.bounded(-10, U, 10))
    opti.minimize(J)
    opti.solver("ipopt", {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                         "tol": 1e-12,
                                                         "bound_relax_factor": 0}})
    return float(opti.solve().value(U[0]))


@pytest.mark.slow
def test_nominal_closed_loop_matches_a_loop_written_in_casadi() -> None:
    nlp = compile_nlp(MOTOR)
    dt, steps = nlp.problem.sample_time, 25
    p = nlp.p_default.copy()
    result = simulate(nlp, steps, CasadiController(nlp, p), model_plant(nlp, dt), p)
    x, X, U = np.zeros(2), [np.zeros(2)], []
    for _ in range(steps):
        u = casadi_motor_mpc(x, np.array([-3.0, 0.0]))
        x = rk4_motor(x, u, dt)
        X.append(x)
        U.append(u)
    np.testing.assert_allclose(result.U[0], U, atol=1e-6)
    np.testing.assert_allclose(result.X, np.array(X).T, atol=1e-6, rtol=1e-7)


def test_schedule_and_disturbance() -> None:
    nlp = compile_nlp(MOTOR)
    dt, p = nlp.problem.sample_time, nlp.p_default.copy()
    events = [Event(10 * dt, {"x_s": [-1, 0]})]
    result = simulate(nlp, 30, CasadiController(nlp, p), model_plant(nlp, dt), p, events,
                      (np.array([0.5]), 20 * dt))
    assert result.references["x_s"][9].tolist() == [-3, 0]
    assert result.references["x_s"][10].tolist() == [-1, 0]
    # the plant got u + 0.5 from step 20 on: integrate the applied inputs independently
    x = np.zeros(2)
    for k in range(30):
        x = rk4_motor(x, result.U[0, k] + (0.5 if k >= 20 else 0.0), dt)
    np.testing.assert_allclose(result.X[:, -1], x, rtol=1e-12, atol=1e-12)


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_compiled_controller_gives_the_casadi_trajectory(tmp_path: Path) -> None:
    nlp = compile_nlp(MOTOR)
    folder = build(nlp, tmp_path / "motor", "motor.yaml").directory
    dt, steps = nlp.problem.sample_time, 60
    events = [Event(20 * dt, {"x_s": [-1, 0]})]
    runs = []
    for controller in (CasadiController(nlp, nlp.p_default.copy()),
                       CompiledController(folder, nlp, nlp.p_default.copy())):
        runs.append(simulate(nlp, steps, controller, model_plant(nlp, dt), nlp.p_default, events,
                             (np.array([0.5]), 40 * dt)))
    np.testing.assert_allclose(runs[1].U, runs[0].U, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(runs[1].X, runs[0].X, rtol=1e-8, atol=1e-8)


def test_another_model_file_as_plant(tmp_path: Path) -> None:
    plant = tmp_path / "plant.yaml"
    plant.write_text("differential_states: [{name: theta}, {name: omega}]\n"
                     "controls: [{name: v}]\nconstants: {inline: {b: 184}}\n"
                     "equations: {inline: {ode: {theta: omega, omega: -12.5*omega + b*v}}}\n")
    nlp = compile_nlp(MOTOR)
    dt, p = nlp.problem.sample_time, nlp.p_default.copy()
    result = simulate(nlp, 20, CasadiController(nlp, p), file_plant(str(plant), nlp, dt), p)
    x = np.zeros(2)
    for k in range(20):
        x = rk4_motor(x, result.U[0, k], dt, b=184.0)
    np.testing.assert_allclose(result.X[:, -1], x, rtol=1e-12, atol=1e-12)


def test_simulate_command(tmp_path: Path) -> None:
    png, table = tmp_path / "motor.png", tmp_path / "motor.csv"
    schedule = tmp_path / "schedule.yaml"
    schedule.write_text("schedule:\n  - {t: 0.05, set: {x_s: [-1, 0]}}\n")
    result = run_cli("simulate", "problems/motor.yaml", "--duration", "0.1", "--plot", str(png),
                     "--csv", str(table), "--schedule", str(schedule), "--disturbance", "0.5@0.08")
    assert result.returncode == 0, result.stderr
    assert "30 steps of 0.003332 s: solve time median" in result.stdout
    assert "failed steps: 0" in result.stdout and "final state: theta =" in result.stdout
    assert png.read_bytes()[:4] == b"\x89PNG"
    rows = list(csv.reader(table.open()))
    assert rows[0] == ["t", "theta", "omega", "v", "x_s[0]", "x_s[1]"] and len(rows) == 31
    # t_k = 0.0533 (k = 16, row 17) is the first sample at or after t = 0.05
    assert float(rows[17][4]) == -1.0 and float(rows[16][4]) == -3.0


def test_simulate_command_usage_errors(tmp_path: Path) -> None:
    bad = run_cli("simulate", "problems/motor.yaml", "--disturbance", "half@2")
    assert bad.returncode == 2 and "--disturbance takes" in bad.stderr
    no_x = run_cli("simulate", "problems/min_time.yaml")
    assert no_x.returncode == 2 and "no x_current" in no_x.stderr
    schedule = tmp_path / "s.yaml"
    schedule.write_text("schedule:\n  - {t: 1}\n")
    wrong = run_cli("simulate", "problems/motor.yaml", "--schedule", str(schedule))
    assert wrong.returncode == 1 and f"{schedule}:2:5: error: each event is" in wrong.stderr


@pytest.fixture(scope="module")
def offset_free_runs() -> dict[str, offset_free.Run]:
    return {"offset-free": offset_free.run(True), "plain": offset_free.run(False)}


def motor_feedback_gain() -> float:
    """du/dtheta of the MPC at rest near its target, from the solver itself (unconstrained)."""
    nlp = compile_nlp(MOTOR)
    solver, delta = Solver(nlp), 1e-3
    p = nlp.parameter_vector({"x_meas": [delta, 0.0], "x_s": [0.0, 0.0], "u_s": 0.0})
    return -solver.solve(p).U[0, 0] / delta


@pytest.mark.slow
def test_offset_free_mpc_removes_the_offset(offset_free_runs) -> None:
    run = offset_free_runs["offset-free"]
    assert run.failed_steps == 0
    assert run.steady_state_error < 1e-3


@pytest.mark.slow
def test_plain_mpc_has_the_offset_the_physics_gives(offset_free_runs) -> None:
    # at rest the plant needs u = -d to hold still (its friction vanishes at rest), and the
    # plain MPC gives u = -K theta near its target: theta settles at d / K
    expected = offset_free.DISTURBANCE / motor_feedback_gain()
    plain = offset_free_runs["plain"]
    assert plain.failed_steps == 0
    assert plain.steady_state_error == pytest.approx(expected, rel=0.02)
    assert plain.steady_state_error > 100 * offset_free_runs["offset-free"].steady_state_error


@pytest.mark.slow
def test_offset_free_figure(tmp_path: Path, offset_free_runs) -> None:
    path = tmp_path / "figure.png"
    offset_free.plot(offset_free_runs, str(path))
    assert path.read_bytes()[:4] == b"\x89PNG" and path.stat().st_size > 20_000


def test_the_plot_knows_the_references_the_objective_tracks() -> None:
    """x - x_ref in the objective: x_ref is drawn; a weight Q of the same size is not."""
    from impactc.simulate.closed_loop import tracked_references
    found = {name: [p.name for p in tracked_references(compile_nlp(
        ROOT / "problems" / f"{name}.yaml").problem)] for name in ("motor", "cart_pendulum")}
    assert found == {"motor": ["x_s"], "cart_pendulum": ["x_ref"]}
