"""The format's second pass, the small things: messages that say what they mean (a solve is not
an export, which number is not finite, no shadowing warning where the name is clearly the
user's, iterations a solver does not report), and hello worlds that run the loop `impactc
simulate` runs (feeding previous(u) back, printing the state they propagate)."""

from __future__ import annotations

import dataclasses
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import closed_loop
from impactc.solve.solver import Solver

from conftest import ROOT, nlp_of, run_cli

SINGLE = ("--solver", "impactc_sqp", "--method", "single_shooting")


def test_a_solve_that_impactc_sqp_cannot_take_says_solve() -> None:
    result = run_cli("solve", str(ROOT / "problems" / "motor.yaml"), *SINGLE)
    assert result.returncode == 1
    assert "impactc_sqp cannot solve this problem: single shooting" in result.stderr
    assert "export" not in result.stderr.split("single shooting")[0]


@pytest.mark.parametrize("where, expected", [
    ("parameter", "not finite: the parameter 'x_s'"),
    ("start", "not finite: the start of omega at grid point 3"),
])
def test_a_start_that_is_not_finite_names_the_number(where: str, expected: str) -> None:
    nlp = nlp_of("motor")
    p, w0 = nlp.p_default.copy(), nlp.w0.copy()
    if where == "parameter":
        p[nlp.p_index["x_s"].ravel()[0]] = np.nan
    else:
        w0[nlp.x_index[3, 1]] = np.inf
    result = Solver(nlp).solve(p, w0=w0)
    assert not result.success and result.status == "not_finite"
    assert result.solver_status == expected


def _shadowing(tmp_path: Path, text: str) -> str:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = run_cli("check", str(path))
    assert result.returncode == 0, result.stderr
    return result.stderr


CRANE = """\
impactc: 1
name: crane
model:
  differential_states: [{name: {state}}, {name: v}]
  controls: [{name: F}, {name: {control}}]
  equations:
    inline:
      ode: {{state}: {control}*v, v: {control}*F}
horizon: {T: 1.0}
objective:
  sum: {control}
constraints:
  - {at: t0, expr: {state} == 0}
  - {at: t0, expr: v == 0}
  - {at: tf, expr: {state} == 1}
  - expr: -1 <= F <= 1
  - expr: 0.01 <= {control} <= 1
method: {type: multiple_shooting, N: 10}
solver: {name: ipopt}
"""


@pytest.mark.parametrize("state, control, warned", [
    ("z", "dt", False),   # no algebraic state: z hides nothing; dt a time step the user owns
    ("p", "T", False),    # the horizon as a control
    ("t", "h", True),     # a state named t still hides time, which expressions mean often
])
def test_the_shadowing_warning_only_where_a_built_in_is_hidden(tmp_path: Path, state: str,
                                                                control: str,
                                                                warned: bool) -> None:
    stderr = _shadowing(tmp_path, CRANE.replace("{state}", state).replace("{control}",
                                                                          control))
    assert ("hides the built-in" in stderr) == warned, stderr


def test_iterations_a_solver_does_not_report_are_not_minus_one() -> None:
    result = run_cli("solve", str(ROOT / "problems" / "tracking.yaml"), "--solver", "osqp",
                     "--json")
    assert result.returncode == 0, result.stderr
    assert '"iterations": null' in result.stdout
    text = run_cli("solve", str(ROOT / "problems" / "tracking.yaml"), "--solver", "osqp")
    assert "iterations not reported" in text.stdout


def _hello_steps(output: str) -> list[float]:
    return [float(m[1]) for m in re.finditer(r"u = \[?\s*(-?[0-9.e+-]+)", output)]


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_hello_worlds_run_simulates_loop_with_previous_u_fed_back(builds) -> None:
    """mass_spring's objective penalizes previous(u): the hello worlds' controls equal those of
    the Python closed loop (which feeds the applied control back, as `impactc simulate`)."""
    folder = builds.of("mass_spring", "impactc_sqp-mass_spring", solver="impactc_sqp")
    nlp = nlp_of("mass_spring", solver="impactc_sqp")
    x0 = np.asarray(nlp.problem.parameter(nlp.problem.x_current).values[0], dtype=float)
    expected = closed_loop(nlp, x0, 10).U[0]
    c = subprocess.run([str(folder / "hello_world_mass_spring")], cwd=folder,
                       capture_output=True, text=True, check=True).stdout
    py = subprocess.run([sys.executable, "-B", "hello_world_mass_spring.py"], cwd=folder,
                        capture_output=True, text=True, check=True).stdout
    for output in (c, py):
        np.testing.assert_allclose(_hello_steps(output), expected, rtol=1e-5, atol=1e-6)
        assert "final state:" in output


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_a_hello_world_without_a_measured_state_prints_no_final_state(builds) -> None:
    folder = builds.of("min_time", "impactc_sqp-min_time", solver="impactc_sqp")
    out = subprocess.run([str(folder / "hello_world_min_time")], cwd=folder,
                         capture_output=True, text=True, check=True).stdout
    assert "step  0: status 0" in out and "final state" not in out


# -- the plant's integrator ---------------------------------------------------------------------

STIFF = """\
impactc: 1
name: stiff
model:
  differential_states: [{name: y}]
  controls: [{name: v}]
  equations: {inline: {ode: {y: -100000*(y - v)}}}
parameters:
  y_meas: {value: [1.0]}
horizon: {T: 1.0}
objective: {integral: y**2 + 0.1*v**2}
constraints:
  - {at: t0, expr: y == y_meas}
  - {expr: -1 <= v <= 1}
method: {type: multiple_shooting, N: 10, integrator: collocation}
solver: {name: ipopt}
"""


def test_a_stiff_plant_is_stopped_with_a_reason_and_integrated_by_cvodes(tmp_path: Path) -> None:
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import compile_nlp
    from impactc.simulate.plants import model_plant
    path = tmp_path / "stiff.yaml"
    path.write_text(STIFF)
    rk4 = run_cli("simulate", str(path), "--steps", "5")
    assert rk4.returncode == 3
    assert "the plant's state is not finite after step" in rk4.stderr
    assert "--plant-integrator cvodes" in rk4.stderr
    ok = run_cli("simulate", str(path), "--steps", "5", "--plant-integrator", "cvodes")
    assert ok.returncode == 0 and "failed steps: 0" in ok.stdout, ok.stderr
    # one sample by cvodes against the exact solution v + (y - v) exp(-k dt)
    nlp = compile_nlp(path, Overrides())
    plant = model_plant(nlp, 0.1, integrator="cvodes")
    y = plant(np.array([1.0]), np.array([0.3]), nlp.p_default, 1.0)
    assert y[0] == pytest.approx(0.3 + 0.7 * np.exp(-1e4), abs=1e-8)


def test_idas_integrates_the_dae_plant_as_the_collocation_plant_does() -> None:
    from impactc.errors import UsageError
    from impactc.simulate.plants import model_plant
    nlp = nlp_of("cart_pendulum_dae")
    dt = nlp.problem.sample_time
    x = np.asarray(nlp.problem.parameter(nlp.problem.x_current).values[0], dtype=float)
    x = x.ravel() + 0.1
    u = np.array([1.5])
    fine = model_plant(nlp, dt, substeps=200)(x, u, nlp.p_default, nlp.problem.nominal_T)
    idas = model_plant(nlp, dt, integrator="idas")(x, u, nlp.p_default,
                                                   nlp.problem.nominal_T)
    np.testing.assert_allclose(idas, fine, rtol=1e-6, atol=1e-8)
    with pytest.raises(UsageError, match="use idas"):
        model_plant(nlp, dt, integrator="cvodes")


# -- slacks per component -----------------------------------------------------------------------

def test_the_slacks_of_a_vector_soft_constraint_are_reported_entry_by_entry(
        tmp_path: Path) -> None:
    """x >= vertcat(-2.5, -20), soft, on the motor: theta's entry and omega's, each the
    violation the solution has, computed here from its trajectory."""
    from test_format_features import edited, solve_file
    path = edited(tmp_path, "motor", (
        "constraints:", "constraints:\n  - {expr: 'x >= vertcat(-2.5, -20)', soft: {linear: 0.01, "
        "quadratic: 0.05}}"))
    nlp, result = solve_file(path, N=20)
    (report,) = result.to_json(nlp)["slacks"]
    violation = np.maximum(0, np.array([[-2.5], [-20.0]]) - result.X)  # (2, N + 1)
    assert violation[0].max() > 0.1 and violation[1].max() > 1.0  # both entries are violated
    entries = np.array(report["below_entries"])
    assert entries.shape == (21, 2)
    np.testing.assert_allclose(entries, violation.T, atol=1e-6)
    np.testing.assert_allclose(report["below"], violation.sum(axis=0), atol=1e-6)
    assert report["above_entries"] == [[0.0, 0.0]] * 21


# -- which intervals a grid: integrator constraint covers ---------------------------------------

DESCENT = """\
impactc: 1
name: descent
model:
  differential_states: [{name: p}]
  controls: [{name: w}]
  equations: {inline: {ode: {p: w}}}
horizon: {T: 1.0}
objective:
  integral: 0.1*w**2
  terminal: 100*(p + 1)**2
constraints:
  - {at: t0, expr: p == 1}
  - {expr: -5 <= w <= 5}
  - {expr: p >= 0, grid: integrator, include_last: false INTERVALS}
method: {type: direct_collocation, N: 10, degree: 3, scheme: radau}
solver: {name: ipopt}
"""


@pytest.mark.parametrize("intervals", ["all", "all_but_last"])
def test_the_intervals_a_grid_integrator_constraint_covers(tmp_path: Path,
                                                          intervals: str) -> None:
    """p >= 0 at every grid point but x_N and inside the intervals, against Opti: `all`
    bounds the last interval's points inside it (not x_N, Radau's last point, which
    include_last: false leaves free), `all_but_last` leaves that interval free."""
    import reference_ocp as ref
    from test_format_features import solve_file
    path = tmp_path / "descent.yaml"
    path.write_text(DESCENT.replace(" INTERVALS", f", intervals: {intervals}"))
    nlp, result = solve_file(path)
    bound = (lambda x, u: x[0], 0.0, np.inf)
    ocp = ref.Ocp(nx=1, nu=1, N=10, T=1.0, ode=lambda x, u, z, t: u,
                  integral=lambda x, u, z, t: 0.1 * u ** 2,
                  terminal=lambda x, T: 100 * (x[0] + 1) ** 2, x0=[1.0], u_bounds=(-5, 5),
                  path=[(*bound, True, False)], path_inner=[bound],
                  inner_all_but_last=intervals == "all_but_last", inner_skip_end=True)
    expected, X, _ = ref.solve(ocp, method="collocation", degree=3, scheme="radau")
    assert result.objective == pytest.approx(expected, rel=1e-7)
    assert result.X[0, -1] < -0.05  # x_N left free in both: include_last: false
    other = ref.solve(dataclasses.replace(ocp, inner_all_but_last=not ocp.inner_all_but_last),
                      method="collocation", degree=3, scheme="radau")[0]
    assert abs(other - expected) > 1e-3  # the last interval's inner points matter here


def test_intervals_without_grid_integrator_is_a_positioned_error(tmp_path: Path) -> None:
    path = tmp_path / "descent.yaml"
    text = DESCENT.replace(", grid: integrator, include_last: false INTERVALS",
                           ", intervals: all_but_last")
    path.write_text(text)
    result = run_cli("check", str(path))
    line = text.splitlines().index(next(s for s in text.splitlines() if "intervals" in s)) + 1
    assert result.returncode == 1 and f"descent.yaml:{line}:" in result.stderr
    assert "add grid: integrator" in result.stderr


# -- T as an expression --------------------------------------------------------------------------

T_EXPRESSION = """\
impactc: 1
name: th
model:
  differential_states: [{name: p}]
  controls: [{name: w}]
  constants: {inline: {omega0: 2.0}}
  equations: {inline: {ode: {p: w}}}
parameters:
  p0: {value: [1.0]}
horizon: {T: HORIZON}
objective: {integral: p**2 + w**2}
constraints:
  - {at: t0, expr: p == p0}
method: {type: multiple_shooting, N: 10}
solver: {name: ipopt}
"""


def test_a_horizon_that_names_a_parameter_is_that_parameter(tmp_path: Path) -> None:
    from impactc.pipeline import load_problem
    (tmp_path / "a.yaml").write_text(T_EXPRESSION.replace("HORIZON", "p0"))
    (tmp_path / "b.yaml").write_text(T_EXPRESSION.replace("HORIZON", "{parameter: p0}"))
    assert load_problem(tmp_path / "a.yaml").horizon == load_problem(tmp_path / "b.yaml").horizon
    assert load_problem(tmp_path / "a.yaml").horizon.kind == "parameter"


def test_a_horizon_of_constants_is_that_number(tmp_path: Path) -> None:
    from test_format_features import solve_file
    (tmp_path / "a.yaml").write_text(T_EXPRESSION.replace("HORIZON", "2*pi/omega0"))
    (tmp_path / "b.yaml").write_text(T_EXPRESSION.replace("HORIZON", repr(np.pi)))
    nlp, expression = solve_file(tmp_path / "a.yaml")
    _, number = solve_file(tmp_path / "b.yaml")
    assert nlp.problem.horizon.value == np.pi
    assert expression.objective == pytest.approx(number.objective, rel=1e-12)


T_OF_PARAMETERS = T_EXPRESSION.replace("  p0: {value: [1.0]}\n",
                                       "  p0: {value: [1.0]}\n  Tp: {value: [2.0]}\n"
                                       "  wide: {shape: 2, value: [1.0, 2.0]}\n")


def test_a_horizon_of_parameters_is_that_expression_at_their_values(tmp_path: Path) -> None:
    """ipopt on T = Tp/omega0 + 0.5 against the same problem with T the number, at Tp's
    default (T 1.5) and at Tp set to 3 (T 2)."""
    from test_format_features import solve_file
    (tmp_path / "a.yaml").write_text(T_OF_PARAMETERS.replace("HORIZON", "Tp/omega0 + 0.5"))
    nlp, nominal = solve_file(tmp_path / "a.yaml")
    assert nlp.problem.horizon.kind == "expression" and nlp.problem.nominal_T == 1.5
    for T, parameters in ((1.5, {}), (2.0, {"Tp": 3.0})):
        (tmp_path / "b.yaml").write_text(T_OF_PARAMETERS.replace("HORIZON", str(T)))
        _, number = solve_file(tmp_path / "b.yaml")
        _, expression = solve_file(tmp_path / "a.yaml", parameters=parameters)
        assert expression.T == pytest.approx(T, rel=1e-15)
        assert expression.objective == pytest.approx(number.objective, rel=1e-10)
    assert abs(expression.objective - nominal.objective) > 1e-3  # T moved the optimum


@pytest.mark.c
@pytest.mark.parametrize("solver", ["impactc_sqp", "sqpmethod"])
def test_the_exported_horizon_of_parameters_follows_them(tmp_path: Path, solver: str) -> None:
    """The exported controller's pool T is the expression at its parameters, read only, and
    its solve with Tp set equals ipopt's solve of the fixed horizon."""
    from test_format_features import solve_file

    from impactc.solve.compiled import compiled_folder, load_controller
    path = tmp_path / "a.yaml"
    path.write_text(T_OF_PARAMETERS.replace("HORIZON", "Tp/omega0 + 0.5"))
    (tmp_path / "b.yaml").write_text(T_OF_PARAMETERS.replace("HORIZON", "2.0"))
    _, reference = solve_file(tmp_path / "b.yaml")
    nlp = compile_nlp(path, Overrides(solver=solver))
    if solver == "sqpmethod":
        from impactc.export.build import build
        build(nlp, tmp_path / "out", path.name)
        m = load_controller(tmp_path / "out", "th")
    else:
        m = load_controller(compiled_folder(nlp), "th")
    m.freshstart()
    assert float(np.ravel(m.get("T"))[0]) == pytest.approx(1.5, rel=1e-15)
    m.set("p", nlp.parameter_vector({"Tp": 3.0}))
    assert float(np.ravel(m.get("T"))[0]) == pytest.approx(2.0, rel=1e-15)
    assert m.solve() == 0
    assert m.stats["objective"] == pytest.approx(reference.objective, rel=1e-7)
    assert float(np.ravel(m.get("T"))[0]) == pytest.approx(2.0, rel=1e-15)
    with pytest.raises(Exception, match="code -5"):  # IMPACT_ERR_READ_ONLY
        m.set("T", [4.0])


@pytest.mark.parametrize("horizon, message", [
    ("2*wide", "the horizon T must be a scalar, not 2x1"),
    ("'wide[0]*Tp'", "the horizon T takes scalar parameters without grid; 'wide' is not one"),
    ("Tp - 3", "the horizon T = Tp - 3 is -1.0 at the parameters' values; it must be finite "
               "and positive"),
    ("-omega0", "must be a finite positive number"),
    ("omega1", "unknown name 'omega1' (did you mean 'omega0'?)"),
])
def test_a_horizon_expression_that_cannot_be_is_a_positioned_error(tmp_path: Path,
                                                                    horizon: str,
                                                                    message: str) -> None:
    path = tmp_path / "th.yaml"
    path.write_text(T_OF_PARAMETERS.replace("HORIZON", horizon))
    result = run_cli("check", str(path))
    assert result.returncode == 1 and "th.yaml:12:" in result.stderr
    assert message in result.stderr, result.stderr


def test_a_plant_file_takes_the_plant_integrator_too() -> None:
    from impactc.simulate.plants import file_plant
    nlp = nlp_of("motor")
    path = str(ROOT / "examples" / "tour" / "motor_plant.yaml")
    dt = nlp.problem.sample_time
    x, u = np.array([0.3, -2.0]), np.array([1.5])
    rk4 = file_plant(path, nlp, dt, substeps=200)(x, u, nlp.p_default, 0.0)
    cvodes = file_plant(path, nlp, dt, integrator="cvodes")(x, u, nlp.p_default, 0.0)
    np.testing.assert_allclose(cvodes, rk4, rtol=1e-7, atol=1e-9)
    assert not np.allclose(rk4, x)  # it moved


def _plant_with(tmp_path: Path, simulation: str) -> str:
    text = (ROOT / "examples" / "tour" / "motor_plant.yaml").read_text()
    path = tmp_path / "plant.yaml"
    path.write_text(text + simulation)
    return str(path)


def test_a_plant_files_simulation_key_chooses_its_integrator(tmp_path: Path) -> None:
    """`simulation: {integrator, steps}` in a plant file, the command line's choice winning;
    the references are the same plant integrated as the arguments say."""
    from impactc.simulate.plants import file_plant
    nlp = nlp_of("motor")
    plain = str(ROOT / "examples" / "tour" / "motor_plant.yaml")
    dt = nlp.problem.sample_time
    x, u, p = np.array([0.3, -2.0]), np.array([1.5]), nlp.p_default

    def run(path: str, **how) -> np.ndarray:
        return file_plant(path, nlp, dt, **how)(x, u, p, 0.0)
    cvodes_file = _plant_with(tmp_path, "simulation: {integrator: cvodes}\n")
    np.testing.assert_array_equal(run(cvodes_file), run(plain, integrator="cvodes"))
    assert not np.array_equal(run(cvodes_file), run(plain))  # not the default RK4 x 20
    np.testing.assert_array_equal(run(cvodes_file, integrator="rk4", substeps=7),
                                  run(plain, substeps=7))
    steps_file = _plant_with(tmp_path, "simulation: {steps: 3}\n")
    np.testing.assert_array_equal(run(steps_file), run(plain, substeps=3))
    problem = str(ROOT / "problems" / "motor.yaml")
    ok = run_cli("simulate", problem, "--plant", cvodes_file, "--steps", "3")
    assert ok.returncode == 0, ok.stderr


def test_a_plant_files_unknown_integrator_is_a_positioned_error(tmp_path: Path) -> None:
    path = _plant_with(tmp_path, "simulation:\n  integrator: euler\n")
    result = run_cli("simulate", str(ROOT / "problems" / "motor.yaml"), "--plant", path,
                     "--steps", "2")
    assert result.returncode == 1
    line = len((ROOT / "examples" / "tour" / "motor_plant.yaml").read_text().splitlines()) + 2
    assert re.search(rf"plant\.yaml:{line}:\d+: error: .*euler", result.stderr), result.stderr
