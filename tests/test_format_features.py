"""Stage: the format's features of real problems (constraints between grid points, input rates,
finite elements, guesses, N and dt, discrete models, soft constraints, scaling), each against
an independent reference written directly in CasADi with the same discretization."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import reference_ocp as ref
from test_transcription import (
    assert_same_objective,
    mass_spring,
    mass_spring_step,
    min_time,
    motor,
)

from impactc.errors import ProblemError
from impactc.export.build import build
from impactc.frontend.overrides import Overrides
from impactc.frontend.problem import SolverConfig
from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import CasadiController, CompiledController, simulate
from impactc.simulate.plants import model_plant
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli, solvers


def edited(tmp_path: Path, name: str, *replacements: tuple[str, str]) -> Path:
    """problems/NAME.yaml with each (old, new) replaced once; every old must be there."""
    text = (ROOT / "problems" / f"{name}.yaml").read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def solve_file(path: Path, solver: str = "ipopt", **overrides):
    nlp = compile_nlp(path, Overrides(solver=solver, **overrides))
    result = Solver(nlp).solve()
    assert result.success, result.status
    return nlp, result


def diagnostics_of(path: Path) -> list[str]:
    with pytest.raises(ProblemError) as err:
        compile_nlp(path, Overrides())
    return [str(d) for d in err.value.diagnostics]


# -- N and dt ----------------------------------------------------------------------------------

@pytest.mark.parametrize("N", [20, 13])
def test_dt_is_the_interval_length_of_a_free_end_time(tmp_path: Path, N: int) -> None:
    path = edited(tmp_path, "min_time", ("  terminal: T", "  terminal: T\n  sum: dt*a**2"))
    _, result = solve_file(path, N=N)
    expected, _, _ = ref.solve(dataclasses.replace(min_time(N), stage_sum_h=lambda x, u, h:
                                                   h * u ** 2))
    assert_same_objective(result.objective, expected)


def test_N_and_dt_in_a_fixed_horizon(tmp_path: Path) -> None:
    path = edited(tmp_path, "motor", ("+ R*(v - u_s)**2", "+ R*(v - u_s)**2*(dt*N/T)"))
    _, result = solve_file(path, N=25)
    expected, _, _ = ref.solve(motor(25))
    assert_same_objective(result.objective, expected)


# -- guesses -----------------------------------------------------------------------------------

def guess_of(path: Path, **overrides):
    nlp = compile_nlp(path, Overrides(**overrides))
    X, U, _, T = nlp.functions()["trajectories"](nlp.w0, nlp.parameter_vector())
    return np.array(X), np.array(U), float(T)


def test_guesses_as_expressions_lists_and_lines(tmp_path: Path) -> None:
    N = 8
    theta = ", ".join(str(0.1 * k) for k in range(N + 1))
    path = edited(tmp_path, "pendulum", ("  N: 40", f"  N: {N}"), ("parameters:", f"""\
initial_guess:
  pos: pi/2
  dpos: sin(pi*t/T) + N*dt/T
  theta: [{theta}]
  dtheta: {{from: -L, to: 2*L}}
  F: "-1.5"

parameters:"""))
    X, U, _ = guess_of(path)
    t = np.linspace(0, 2.0, N + 1)  # the pendulum's horizon is 2 s, its L 2
    np.testing.assert_allclose(X[0], np.pi / 2, rtol=1e-15)
    np.testing.assert_allclose(X[1], 0.1 * np.arange(N + 1), rtol=1e-15)
    np.testing.assert_allclose(X[2], np.sin(np.pi * t / 2.0) + 1, atol=1e-15)
    np.testing.assert_allclose(X[3], np.linspace(-2.0, 4.0, N + 1), atol=1e-15)
    np.testing.assert_allclose(U, -1.5)


def test_a_guess_on_every_method_reaches_the_grid(tmp_path: Path) -> None:
    path = edited(tmp_path, "pendulum", ("parameters:", "initial_guess:\n  theta: pi*t/T\n\n"
                                         "parameters:"))
    for method in ("multiple_shooting", "direct_collocation"):
        X, _, _ = guess_of(path, method=method)
        np.testing.assert_allclose(X[1], np.linspace(0, np.pi, X.shape[1]), atol=1e-14)


def test_bad_guesses_are_positioned_errors(tmp_path: Path) -> None:
    path = edited(tmp_path, "pendulum", ("  N: 40", "  N: 4"), ("parameters:", """\
initial_guess:
  pos: [1, 2, 3]
  theta: 2*dpos
  dpos: {from: 0, to: t}
  dtheta: log(0)
  F: [1, 2, 3, 4]

parameters:"""))
    text = path.read_text().splitlines()

    def line(prefix: str) -> int:
        return next(n for n, t in enumerate(text, 1) if t.startswith(prefix))

    messages = diagnostics_of(path)
    assert any(f":{line('  pos:')}:" in m and "5 here (N = 4), not 3" in m for m in messages)
    assert any(f":{line('  theta:')}:" in m and "unknown name 'dpos'" in m for m in messages)
    assert any(f":{line('  dpos:')}:" in m and "without t" in m for m in messages)
    assert any(f":{line('  dtheta:')}:" in m and "not finite" in m for m in messages)
    assert len(messages) == 4, messages  # a control has N values: F's four are right


def test_a_guess_file_from_solve_json_seeds_the_next_solve(tmp_path: Path) -> None:
    solution = run_cli("solve", "problems/min_time.yaml", "--json", "--solver", "ipopt")
    assert solution.returncode == 0, solution.stderr
    (tmp_path / "previous.json").write_text(solution.stdout)
    previous = json.loads(solution.stdout)
    path = edited(tmp_path, "min_time", ("  p: {from: 0, to: 1}\n  v: 0.5",
                                         "  file: previous.json"),
                  ("guess: 1.5", "guess: 1.0"))
    X, U, T = guess_of(path)
    np.testing.assert_allclose(X[0], previous["x_opt"]["p"], rtol=1e-15)
    np.testing.assert_allclose(U[0], previous["u_opt"]["a"], rtol=1e-15)
    assert T == previous["T"]
    _, result = solve_file(path)
    assert_same_objective(result.objective, 2.0)
    assert result.iterations < previous["iterations"]
    # on a grid twice as fine: resampled in normalized time
    X, _, _ = guess_of(path, N=40)
    fine = np.interp(np.linspace(0, 1, 41), np.linspace(0, 1, 21), previous["x_opt"]["v"])
    np.testing.assert_allclose(X[1], fine, rtol=1e-14)


def test_a_missing_guess_file_is_a_positioned_error(tmp_path: Path) -> None:
    path = edited(tmp_path, "min_time", ("  p: {from: 0, to: 1}", "  file: nowhere.json"))
    messages = diagnostics_of(path)
    assert len(messages) == 1 and "the guess file 'nowhere.json' does not exist" in messages[0]
    assert f"min_time.yaml:{path.read_text().splitlines().index('  file: nowhere.json') + 1}:" \
        in messages[0]


# -- discrete-time models ----------------------------------------------------------------------

def test_a_discrete_model_is_a_qp_when_its_map_is_linear() -> None:
    nlp = compile_nlp(ROOT / "problems" / "mass_spring.yaml", Overrides())
    result = Solver(nlp, SolverConfig("clarabel")).solve()
    assert result.success, result.status
    expected, X, _ = ref.solve(mass_spring())
    assert_same_objective(result.objective, expected)


@pytest.mark.c
def test_a_discrete_model_is_its_own_plant() -> None:
    nlp = compile_nlp(ROOT / "problems" / "mass_spring.yaml", Overrides())
    p = nlp.p_default.copy()
    result = simulate(nlp, 5, CasadiController(nlp, p), model_plant(nlp, 0.1), p)
    for k in range(5):
        expected = mass_spring_step(result.X[:, k], result.U[0, k], 0.1)
        np.testing.assert_allclose(result.X[:, k + 1], np.array(expected).ravel(), rtol=1e-14)


def test_what_a_discrete_model_cannot_have_is_a_positioned_error(tmp_path: Path) -> None:
    path = edited(tmp_path, "mass_spring", ("  N: 40", "  N: 40\n  integrator: rk4\n  steps: 2"),
                  ("  sum: dt*", "  integral: 1.0\n  sum: dt*"),
                  ("      discrete:", "      ode: {p1: v1}\n      discrete:"))
    text = path.read_text().splitlines()
    messages = diagnostics_of(path)

    def at(prefix: str) -> str:
        return f"mass_spring.yaml:{next(n for n, t in enumerate(text, 1) if t.startswith(prefix))}:"
    assert any(at("  integrator:") in m and "'integrator' does not apply" in m for m in messages)
    assert any(at("  steps:") in m and "'steps' does not apply" in m for m in messages)
    assert any(at("  integral:") in m and "has no integral: use 'sum'" in m for m in messages)
    assert any(at("      discrete:") in m and "not both" in m for m in messages)
    collocation = diagnostics_of_overridden(ROOT / "problems" / "mass_spring.yaml",
                                            method="direct_collocation")
    assert any("a discrete model has no collocation" in m for m in collocation)


def diagnostics_of_overridden(path: Path, **overrides) -> list[str]:
    with pytest.raises(ProblemError) as err:
        compile_nlp(path, Overrides(**overrides))
    return [str(d) for d in err.value.diagnostics]


# -- input rates: previous() -------------------------------------------------------------------

RATE = "  integral: (x - x_s).T @ Q @ (x - x_s) + R*(v - u_s)**2"


@pytest.mark.parametrize("method", ["multiple_shooting", "direct_collocation"])
@pytest.mark.parametrize("u_prev", [None, 2.0])
def test_an_input_rate_penalty_and_bound_match_the_reference(tmp_path: Path, method: str,
                                                             u_prev: float | None) -> None:
    path = edited(tmp_path, "motor", (RATE, RATE + "\n  sum: 0.05*(v - previous(v))**2"),
                  ("constraints:", "constraints:\n  - expr: -1.5 <= v - previous(u) <= 1.5"))
    nlp = compile_nlp(path, Overrides(method=method, N=20, parameters={} if u_prev is None else
                                      {"u_prev": u_prev}))
    result = Solver(nlp, SolverConfig("ipopt")).solve()
    assert result.success, result.status
    ocp = dataclasses.replace(motor(20), rate_cost=lambda u, up: 0.05 * (u - up) ** 2,
                              rate_bounds=(-1.5, 1.5), u_prev=u_prev or 0.0)
    expected, _, _ = ref.solve(ocp, method="collocation" if method != "multiple_shooting"
                               else "rk4")
    assert_same_objective(result.objective, expected)
    steps = np.diff(np.concatenate([[u_prev or 0.0], result.U[0]]))
    assert np.max(np.abs(steps)) == pytest.approx(1.5, abs=1e-7)  # the bound is active


@pytest.mark.c
def test_the_exported_solver_takes_previous_as_a_stage_state(tmp_path: Path) -> None:
    nlp, result = solve_file(ROOT / "problems" / "mass_spring.yaml", solver="impactc_sqp")
    expected, _, _ = ref.solve(mass_spring())
    assert_same_objective(result.objective, expected)
    stages = nlp.stages
    assert all(stages.stage(k).block("up") is not None for k in range(nlp.N + 1))


@pytest.mark.c
def test_simulate_keeps_u_prev_at_what_was_applied() -> None:
    nlp = compile_nlp(ROOT / "problems" / "mass_spring.yaml", Overrides())
    p = nlp.p_default.copy()
    result = simulate(nlp, 12, CasadiController(nlp, p), model_plant(nlp, 0.1), p)
    rates = np.diff(np.concatenate([[0.0], result.U[0]]))
    assert np.all(np.abs(rates) <= 0.2 + 1e-7)
    # with u_prev left at 0, every force would stay within 0.2 of 0
    assert np.max(np.abs(result.U[0])) > 0.5


def test_bad_uses_of_previous_are_positioned_errors(tmp_path: Path) -> None:
    path = edited(tmp_path, "mass_spring", ("  terminal: 10*sumsqr(x)",
                                            "  terminal: 10*sumsqr(x) + previous(F)"),
                  ("  - {at: t0, expr: x == x_0}", "  - {at: t0, expr: x == x_0}\n"
                   "  - {at: tf, expr: previous(F) == 0}\n  - expr: previous(p1) <= 3"))
    text = path.read_text().splitlines()

    def at(prefix: str) -> str:
        return f"mass_spring.yaml:{next(n for n, t in enumerate(text, 1) if t.startswith(prefix))}:"
    messages = diagnostics_of(path)
    assert any(at("  terminal:") in m and "sum terms and path constraints only" in m
               for m in messages), messages
    assert any(at("  - {at: tf") in m and "sum terms and path constraints only" in m
               for m in messages), messages
    assert any(at("  - expr: previous(p1)") in m and "takes one control by name (F)" in m
               for m in messages), messages


def test_u_prev_is_a_name_previous_owns(tmp_path: Path) -> None:
    path = edited(tmp_path, "mass_spring", ("parameters:", "parameters:\n  u_prev: {value: 1}"))
    messages = diagnostics_of(path)
    line = path.read_text().splitlines().index("  u_prev: {value: 1}") + 1
    assert any(f"mass_spring.yaml:{line}:3:" in m and "give yours another name" in m
               for m in messages), messages
    result = run_cli("solve", "problems/motor.yaml", "--set", "u_prev=1")
    assert result.returncode == 2 and "the problem has no previous()" in result.stderr


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_c_api_takes_u_prev_and_simulate_keeps_it(tmp_path: Path) -> None:
    nlp = compile_nlp(ROOT / "problems" / "mass_spring.yaml", Overrides())
    folder = build(nlp, tmp_path / "mass_spring", "mass_spring.yaml").directory
    p = nlp.p_default.copy()
    runs = [simulate(nlp, 15, controller, model_plant(nlp, 0.1), p) for controller in
            (CasadiController(nlp, p.copy()), CompiledController(folder, nlp, p.copy()))]
    np.testing.assert_allclose(runs[1].U, runs[0].U, rtol=1e-7, atol=1e-8)
    assert np.max(np.abs(runs[1].U)) > 0.5


# -- soft constraints --------------------------------------------------------------------------

SOFT_OMEGA = "  - {expr: omega >= -20, soft: {linear: 0.01, quadratic: 0.05}}"


@pytest.mark.parametrize("solver", solvers("ipopt", "impactc_sqp"))
def test_a_soft_state_bound_the_optimum_violates(tmp_path: Path, solver: str) -> None:
    path = edited(tmp_path, "motor", ("constraints:", "constraints:\n" + SOFT_OMEGA))
    nlp, result = solve_file(path, solver=solver, N=20)
    ocp = dataclasses.replace(motor(20), soft=[(lambda x, u: x[1], -20, np.inf, 0.01,
                                                           0.05, "path")])
    expected, _, _ = ref.solve(ocp)
    assert_same_objective(result.objective, expected)
    # the slacks are what the solution violates the bound by, and the report says so
    violation = np.maximum(0, -20 - result.X[1])
    assert violation.max() > 1.5
    (report,) = result.to_json(nlp)["slacks"]
    assert report["grid_points"] == list(range(21)) and report["constraint"] == "omega >= -20"
    np.testing.assert_allclose(report["below"], violation, atol=1e-6)
    assert report["above"] == [0.0] * 21  # omega >= -20 has no upper side
    # and the objective holds their penalty: without it, the rest of the cost
    hard = dataclasses.replace(motor(20), path=[(lambda x, u: x[1], -20, np.inf, True, True)])
    without, _, _ = ref.solve(hard)
    assert result.objective < without


def test_a_soft_terminal_equality(tmp_path: Path) -> None:
    path = edited(tmp_path, "mass_spring", ("  - {at: t0, expr: x == x_0}",
                                            "  - {at: t0, expr: x == x_0}\n"
                                            "  - {at: tf, expr: p1 == 0.3, soft: {quadratic: 5}}"))
    nlp, result = solve_file(path)
    ocp = dataclasses.replace(mass_spring(), soft=[(lambda x, u: x[0], 0.3, 0.3, 0, 5, "tf")])
    expected, _, _ = ref.solve(ocp)
    assert_same_objective(result.objective, expected)
    (report,) = result.to_json(nlp)["slacks"]
    assert report["grid_points"] == [40]
    gap = result.X[0, -1] - 0.3
    assert abs(gap) > 1e-3
    assert report["above" if gap > 0 else "below"][0] == pytest.approx(abs(gap), abs=1e-7)


def test_bad_soft_weights_are_positioned_errors(tmp_path: Path) -> None:
    for soft, message in (("{linear: -1}", "'linear' must be >= 0, not -1"),
                          ("{linear: 0}", "a soft constraint needs a positive weight"),
                          ("{}", "'soft' needs at least 1 entry")):
        path = edited(tmp_path, "motor", ("constraints:", "constraints:\n  - {expr: omega >= "
                                          f"-20, soft: {soft}}}"))
        result = run_cli("check", str(path))
        line = path.read_text().splitlines().index(f"  - {{expr: omega >= -20, soft: {soft}}}")
        assert result.returncode == 1
        assert f"motor.yaml:{line + 1}:" in result.stderr and message in result.stderr, \
            result.stderr


# -- where a path constraint holds: grid: integrator -------------------------------------------

VAN_DER_POL = """\
impactc: 1
name: van_der_pol
model:
  differential_states: [{name: x1}, {name: x2}]
  controls: [{name: F}]
  equations:
    inline:
      ode: {x1: (1 - x2**2)*x1 - x2 + F, x2: x1}
horizon: {T: 10.0}
objective:
  integral: x1**2 + x2**2 + F**2
constraints:
  - {at: t0, expr: x1 == 0}
  - {at: t0, expr: x2 == 1}
  - expr: -1 <= F <= 1
  - {expr: x1 >= -0.25, grid: integrator}
method: {type: direct_collocation, N: 20, degree: 3}
solver: {name: ipopt}
"""


def van_der_pol(inner: bool) -> ref.Ocp:
    bound = (lambda x, u: x[0], -0.25, np.inf)
    return ref.Ocp(nx=2, nu=1, N=20, T=10.0,
                   ode=lambda x, u, z, t: ca.vertcat((1 - x[1] ** 2) * x[0] - x[1] + u, x[0]),
                   integral=lambda x, u, z, t: x[0] ** 2 + x[1] ** 2 + u ** 2,
                   x0=[0, 1], u_bounds=(-1, 1), path=[(*bound, True, True)],
                   path_inner=[bound] if inner else [])


@pytest.mark.parametrize("solver", solvers("ipopt", "impactc_sqp"))
def test_a_bound_at_the_collocation_points_matches_casadis_example(tmp_path: Path,
                                                                   solver: str) -> None:
    path = tmp_path / "van_der_pol.yaml"
    path.write_text(VAN_DER_POL)
    _, result = solve_file(path, solver=solver)
    expected, _, _ = ref.solve(van_der_pol(inner=True), method="collocation")
    assert_same_objective(result.objective, expected)
    grid_only, _, _ = ref.solve(van_der_pol(inner=False), method="collocation")
    assert abs(grid_only - expected) > 1e-3  # the points inside the intervals matter here
    # the collocation integrator of multiple shooting has the same points
    _, shooting = solve_file(path, method="multiple_shooting", integrator="collocation")
    assert_same_objective(shooting.objective, expected)


@pytest.mark.slow
def test_a_bound_where_rk4_steps_meet(tmp_path: Path) -> None:
    path = tmp_path / "van_der_pol.yaml"
    path.write_text(VAN_DER_POL.replace("type: direct_collocation, N: 20, degree: 3",
                                        "type: multiple_shooting, N: 20, steps: 4"))
    _, result = solve_file(path)
    expected, _, _ = ref.solve(van_der_pol(inner=True), steps=4)
    assert_same_objective(result.objective, expected)
    grid_only, _, _ = ref.solve(van_der_pol(inner=False), steps=4)
    assert abs(grid_only - expected) > 1e-4


def test_grid_integrator_is_for_path_constraints(tmp_path: Path) -> None:
    path = tmp_path / "van_der_pol.yaml"
    path.write_text(VAN_DER_POL.replace("{at: t0, expr: x1 == 0}",
                                        "{at: t0, expr: x1 == 0, grid: integrator}"))
    messages = diagnostics_of(path)
    assert len(messages) == 1 and "van_der_pol.yaml:13:" in messages[0]
    assert "grid: integrator applies to path constraints" in messages[0]


# -- scaling -----------------------------------------------------------------------------------

REACTOR = ROOT / "tests" / "data" / "reactor.yaml"


def reactor() -> ref.Ocp:
    k0, E, tau, cin, Tin, dH, rho_cp = 7.2e10, 8750, 100, 1, 350, 5, 4000

    def ode(x, u, z, t):
        rate = k0 * ca.exp(-E / x[1]) * x[0]
        return ca.vertcat(-rate + (cin - x[0]) / tau, (Tin - x[1]) / tau + dH * rate + u / rho_cp)
    return ref.Ocp(nx=2, nu=1, N=40, T=100.0, ode=ode,
                   integral=lambda x, u, z, t: 10 * (x[0] - 0.5) ** 2 + 1e-2 * (x[1] - 340) ** 2
                   + 1e-9 * u ** 2,
                   x0=[0.9, 310], u_bounds=(-30000, 30000),
                   path=[(lambda x, u: x[1], -np.inf, 400, True, True)],
                   x_guess=lambda k: [0.9, 310])


def unscaled(tmp_path: Path) -> Path:
    text = REACTOR.read_text().replace(", scale: 100}", "}").replace(", scale: 10000}", "}")
    assert ", scale:" not in text
    path = tmp_path / "reactor.yaml"
    path.write_text(text)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("solver", solvers("ipopt", "impactc_sqp"))
def test_scaling_keeps_the_optimum_in_physical_units(tmp_path: Path, solver: str) -> None:
    expected, X, _ = ref.solve(reactor(), steps=2)
    nlp, scaled = solve_file(REACTOR, solver=solver)
    _, plain = solve_file(unscaled(tmp_path), solver=solver)
    for result in (scaled, plain):
        assert_same_objective(result.objective, expected)
        np.testing.assert_allclose(result.X, X, rtol=1e-6, atol=1e-6)
    # and the solver did see variables of order one
    temperature = nlp.x_index[:, 1]
    assert np.max(np.abs(scaled.w[temperature])) < 5
    np.testing.assert_allclose(scaled.w[temperature] * 100, scaled.X[1], rtol=1e-15)


def test_scaling_saves_ipopt_iterations(tmp_path: Path) -> None:
    _, scaled = solve_file(REACTOR)
    _, plain = solve_file(unscaled(tmp_path))
    assert scaled.iterations < plain.iterations, (scaled.iterations, plain.iterations)


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
@pytest.mark.parametrize("solver", ["impactc_sqp", "sqpmethod"])
def test_the_exported_pools_stay_physical_with_scaling(tmp_path: Path, solver: str) -> None:
    path = edited(tmp_path, "motor", ("{name: omega, unit: rad/s}",
                                      "{name: omega, unit: rad/s, scale: 20}"),
                  ("{name: v, unit: V", "{name: v, scale: 5, unit: V"))
    nlp = compile_nlp(path, Overrides(solver=solver))
    # the build's smoke run compares the C API's first solve with impactc's own
    folder = build(nlp, tmp_path / "out", "motor.yaml").directory
    p = nlp.p_default.copy()
    runs = [simulate(nlp, 10, controller, model_plant(nlp, nlp.problem.sample_time), p)
            for controller in (CasadiController(nlp, p.copy()),
                               CompiledController(folder, nlp, p.copy()))]
    np.testing.assert_allclose(runs[1].U, runs[0].U, rtol=1e-7, atol=1e-7)
    plain = compile_nlp(ROOT / "problems" / "motor.yaml", Overrides(solver="ipopt"))
    first = Solver(plain).solve()
    assert runs[1].U[0, 0] == pytest.approx(first.U[0, 0], rel=1e-6, abs=1e-6)


def test_scale_on_an_output_is_a_positioned_error(tmp_path: Path) -> None:
    path = edited(tmp_path, "pendulum", ("{name: den, description:", "{name: den, scale: 2, "
                                                                   "description:"))
    messages = diagnostics_of(path)
    assert any("'scale' applies to states, controls and algebraic states" in m for m in messages)


# -- one round of errors -----------------------------------------------------------------------

def test_schema_and_expression_errors_come_in_one_round(tmp_path: Path) -> None:
    path = edited(tmp_path, "motor", ("  N: 50", "  N: 50\n  bogus: 1"),
                  ("terminal: (x - x_s).T @ Qf @ (x - x_s)", "terminal: (x - x_s).T @ Qf @ "
                                                           "(x - y_s)"),
                  ("  - expr: -10 <= v <= 10", "  - {expr: -10 <= v <= 10, soft: {linear: -1}}"))
    result = run_cli("check", str(path))
    assert result.returncode == 1
    lines = result.stderr.splitlines()
    text = path.read_text().splitlines()

    def line_of(fragment: str) -> int:
        return next(n for n, t in enumerate(text, 1) if fragment in t)
    expected = [(line_of("bogus: 1"), "unknown key 'bogus'"),
                (line_of("y_s)"), "unknown name 'y_s'"),
                (line_of("soft: {linear: -1}"), "'linear' must be >= 0")]
    for line, message in expected:
        assert sum(f"motor.yaml:{line}:" in entry and message in entry for entry in lines) == 1, \
            result.stderr
    assert len(lines) == 3, result.stderr  # each once, nothing that follows from another


def test_a_broken_required_key_stops_at_the_schema(tmp_path: Path) -> None:
    path = edited(tmp_path, "motor", ("  N: 50", "  N: fifty"),
                  ("terminal: (x - x_s).T @ Qf @ (x - x_s)", "terminal: y_s"))
    result = run_cli("check", str(path))
    assert result.returncode == 1 and "'N' must be an integer" in result.stderr, result.stderr
    assert "Traceback" not in result.stderr


def test_a_single_control_named_u_is_no_shadowing(tmp_path: Path) -> None:
    text = VAN_DER_POL.replace("name: F", "name: u").replace("+ F,", "+ u,").replace(
        "F**2", "u**2").replace("<= F <=", "<= u <=")
    (tmp_path / "vdp.yaml").write_text(text)
    result = run_cli("check", str(tmp_path / "vdp.yaml"))
    assert result.returncode == 0 and "warning" not in result.stderr, result.stderr
    (tmp_path / "two.yaml").write_text(text.replace("controls: [{name: u}]",
                                                    "controls: [{name: u}, {name: w}]"))
    result = run_cli("check", str(tmp_path / "two.yaml"))
    assert "warning: the control 'u' hides the built-in 'u'" in result.stderr, result.stderr


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_exported_guess_pools_start_from_the_files_guess(tmp_path: Path) -> None:
    # a matrix parameter's entry, a vector's, the time: the pools hold their values
    path = edited(tmp_path, "motor", ("parameters:", "initial_guess:\n  theta: x_s[0]*t/T\n"
                                      "  omega: [" + ", ".join(["-18"] * 51) + "]\n"
                                      "  v: -1.5*Q[1, 1]\n\nparameters:"))
    nlp = compile_nlp(path, Overrides())
    folder = build(nlp, tmp_path / "out", "motor.yaml").directory
    controller = CompiledController(folder, nlp, nlp.p_default.copy())
    X = controller.m.get("x_initial_guess")
    np.testing.assert_allclose(X[0], np.linspace(0, -3, 51), atol=1e-15)
    np.testing.assert_allclose(X[1], -18)
    np.testing.assert_allclose(controller.m.get("u_initial_guess"), -1.5)
