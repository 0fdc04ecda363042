"""Stage: model. Inline, file, external .casadi and FMU models, and IMPACT's own model files."""

from __future__ import annotations

import os
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impactc.frontend.checking import check_one
from impactc.pipeline import load_problem

from conftest import ROOT, impact_models, run_cli

PROBLEM_AROUND_MODEL = """\
impactc: 1
name: {name}
model: {{file: {model}}}
objective:
  integral: sumsqr(x) + sumsqr(u)
method: {{N: 10, integrator: {integrator}}}
solver: {{name: ipopt}}
"""


def problem_around(tmp_path: Path, model: Path, integrator: str = "rk4") -> Path:
    path = tmp_path / "problem.yaml"
    path.write_text(PROBLEM_AROUND_MODEL.format(name="m", model=model, integrator=integrator))
    return path


def ode_function(problem):
    m = problem.model
    params = [p.symbol for p in problem.parameters]
    return ca.Function("f", [m.x, m.u, m.z, *params], [m.ode, m.alg])


def test_model_in_its_own_file_equals_the_equations() -> None:
    problem = load_problem(ROOT / "problems" / "cart_pendulum.yaml")
    assert [s.name for s in problem.model.states] == ["pos", "theta", "dpos", "dtheta"]
    f = ode_function(problem)
    x, u = np.array([0.1, 0.4, -0.3, 0.2]), np.array([1.5])
    mcart, m, L, g = 0.5, 1.0, 2.0, 9.81
    _, th, dp, dth = x
    F = u[0]
    den = mcart + m - m * np.cos(th) ** 2
    expected = [dp, dth,
                (-m * L * np.sin(th) * dth ** 2 + m * g * np.cos(th) * np.sin(th) + F) / den,
                (-m * L * np.cos(th) * np.sin(th) * dth ** 2 + F * np.cos(th)
                 + (mcart + m) * g * np.sin(th)) / (L * den)]
    params = [p.values[0] for p in problem.parameters]
    np.testing.assert_allclose(np.array(f(x, u, [], *params)[0]).ravel(), expected, rtol=1e-14)


def test_inline_dae_model() -> None:
    problem = load_problem(ROOT / "problems" / "cart_pendulum_dae.yaml")
    assert problem.model.nz == 1 and problem.model.nx == 6
    assert problem.method.integrator == "collocation"
    f = ode_function(problem)
    params = [p.values[0] for p in problem.parameters]
    # hanging at rest with lam = m*g/L: every acceleration and the rod equation vanish
    ode, alg = f([0, 0, -1, 0, 0, 0], [0], [0.5 * 9.81], *params)
    np.testing.assert_allclose(np.array(ode).ravel(), 0, atol=1e-12)
    np.testing.assert_allclose(float(alg), 0, atol=1e-12)


def test_outputs_usable_in_objective_and_constraints(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "pendulum.yaml").read_text()
    text = text.replace("integral: Wt[0]*F**2 + Wt[1]*dtheta**2",
                        "integral: Wt[0]*F**2 + Wt[1]*dtheta**2 + den")
    text = text.replace("  - expr: -2 <= F <= 2", "  - expr: -2 <= F <= 2\n  - expr: den >= 0.1")
    path = tmp_path / "p.yaml"
    path.write_text(text)
    problem = load_problem(path)
    assert len(problem.objective) == 1 and len(problem.constraints) == 4


def test_constants_refer_to_earlier_constants(tmp_path: Path) -> None:
    problem = load_problem(ROOT / "problems" / "cart_pendulum.yaml")
    assert float(problem.model.constants["mtot"]) == 1.5


def test_constant_using_a_later_constant_is_an_error(tmp_path: Path) -> None:
    model = tmp_path / "m.yaml"
    model.write_text("differential_states: [{name: p}]\ncontrols: [{name: a}]\n"
                     "constants:\n  inline:\n    c1: c2*2\n    c2: 3\n"
                     "equations: {inline: {ode: {p: a*c1}}}\n")
    result = check_one(str(problem_around(tmp_path, model)))
    assert not result.ok
    d = result.diagnostics[0]
    assert d.position.file.endswith("m.yaml") and (d.position.line, d.position.col) == (5, 9)
    assert "unknown name 'c2'" in d.message


def test_model_parameters_become_problem_parameters(tmp_path: Path) -> None:
    model = tmp_path / "m.yaml"
    model.write_text("differential_states: [{name: p}, {name: v}]\ncontrols: [{name: a}]\n"
                     "parameters:\n  - {name: drag, value: 0.25}\n  - {name: off, value: [1, 2]}\n"
                     "equations: {inline: {ode: {p: v, v: 'a - drag*v + off[1]'}}}\n")
    problem = load_problem(problem_around(tmp_path, model))
    drag = problem.parameter("drag")
    assert drag.shape == (1, 1) and drag.values.tolist() == [[0.25]]
    assert problem.parameter("off").shape == (2, 1)


def test_external_casadi_function(tmp_path: Path) -> None:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("p")
    f = ca.Function("motor", [x, u, p], [ca.vertcat(x[1], -12.5 * x[1] + p * u), x[0] * 2],
                    ["x", "u", "p"], ["ode", "y"])
    f.save(str(tmp_path / "motor.casadi"))
    model = tmp_path / "m.yaml"
    model.write_text("differential_states: [{name: theta}, {name: omega}]\n"
                     "controls: [{name: v}]\noutputs: [{name: twice}]\n"
                     "parameters: [{name: b, value: 230}]\n"
                     "equations: {external: {type: casadi_serialized, file_name: motor.casadi}}\n")
    problem = load_problem(problem_around(tmp_path, model))
    assert problem.model.external == "casadi_serialized" and problem.model.self_contained
    out = ode_function(problem)([1.0, 2.0], [0.5], [], [230])[0]
    np.testing.assert_allclose(np.array(out).ravel(), [2.0, -25 + 115])
    twice = ca.Function("y", [problem.model.x], [problem.model.output_exprs["twice"]])
    assert float(twice([3, 0])) == 6


def test_external_casadi_function_with_wrong_sizes(tmp_path: Path) -> None:
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u")
    ca.Function("f", [x, u], [x], ["x", "u"], ["ode"]).save(str(tmp_path / "f.casadi"))
    model = tmp_path / "m.yaml"
    model.write_text("differential_states: [{name: a}, {name: b}]\ncontrols: [{name: v}]\n"
                     "equations: {external: {type: casadi_serialized, file_name: f.casadi}}\n")
    result = check_one(str(problem_around(tmp_path, model)))
    assert not result.ok and "input 'x' is (3, 1), but the model says (2, 1)" in \
        result.diagnostics[0].message


def test_missing_external_file(tmp_path: Path) -> None:
    model = tmp_path / "m.yaml"
    model.write_text("differential_states: [{name: a}]\ncontrols: [{name: v}]\n"
                     "equations: {external: {type: casadi_serialized, file_name: nope.casadi}}\n")
    result = check_one(str(problem_around(tmp_path, model)))
    (d,) = result.diagnostics
    assert "file not found: nope.casadi" in d.message and d.position.line == 3


def make_fmu(directory: Path) -> Path:
    """A two-state FMU (the DC motor) made by CasADi, compiled against fmpy's FMI 3 headers."""
    fmpy = pytest.importorskip("fmpy", reason="fmpy provides the FMI 3 headers")
    dae = ca.DaeBuilder("motorfmu")
    v = dae.add("v", "input", {"start": 0.0})
    theta = dae.add("theta", "output", {"start": 0.0})
    omega = dae.add("omega", "output", {"start": 0.0})
    dae.eq(dae.der(theta), omega)
    dae.eq(dae.der(omega), -12.5 * omega + 230 * v)
    cwd = os.getcwd()
    os.chdir(directory)  # export_fmu and compile_fmu write into the current directory
    try:
        files = dae.export_fmu({"no_warning": True, "with_serialization": False})
        headers = str(Path(fmpy.__file__).parent / "c-code")
        files = dae.compile_fmu(files, {"include_dirs": [headers]})
        return directory / dae.pack_fmu(files, {})
    finally:
        os.chdir(cwd)


def fmu_model_file(tmp_path: Path, first_state: str = "theta") -> Path:
    """A model file over the FMU of make_fmu."""
    fmu = make_fmu(tmp_path)
    model = tmp_path / "m.yaml"
    model.write_text(f"differential_states: [{{name: {first_state}}}, {{name: omega}}]\n"
                     "controls: [{name: v}]\n"
                     f"equations: {{external: {{type: fmu, file_name: {fmu.name}, "
                     "native: true}}\n")
    return model


def test_fmu_model(tmp_path: Path) -> None:
    model = fmu_model_file(tmp_path)
    problem = load_problem(problem_around(tmp_path, model))
    assert problem.model.external == "fmu" and not problem.model.self_contained
    out = ode_function(problem)([1.0, 2.0], [0.5], [])[0]
    np.testing.assert_allclose(np.array(out).ravel(), [2.0, -25 + 115])


def test_fmu_with_other_state_names_is_refused(tmp_path: Path) -> None:
    model = fmu_model_file(tmp_path, first_state="angle")
    result = check_one(str(problem_around(tmp_path, model)))
    assert not result.ok and "the FMU's differential_states are [theta, omega]" in \
        result.diagnostics[0].message


# -- IMPACT's own model files, loaded unchanged --

def test_impact_cart_pendulum_model_loads_unchanged(tmp_path: Path) -> None:
    model = impact_models() / "cart_pendulum.yaml"
    problem = load_problem(problem_around(tmp_path, model))
    assert (problem.model.nx, problem.model.nu, problem.model.nz) == (4, 1, 0)
    f = ode_function(problem)
    x, F = np.array([0.1, 0.4, -0.3, 0.2]), 1.5
    mcart, m, L, g = 0.5, 1, 2, 9.81
    th, dth = x[1], x[3]
    den = mcart + m - m * np.cos(th) ** 2
    ddpos = (-m * L * np.sin(th) * dth ** 2 + m * g * np.cos(th) * np.sin(th) + F) / den
    np.testing.assert_allclose(np.array(f(x, [F], [])[0]).ravel()[2], ddpos, rtol=1e-14)


def test_impact_dae_model_loads_unchanged(tmp_path: Path) -> None:
    model = impact_models() / "cart_pendulum_dae.yaml"
    problem = load_problem(problem_around(tmp_path, model, integrator="collocation"))
    assert (problem.model.nx, problem.model.nu, problem.model.nz) == (6, 1, 1)
    assert set(problem.model.output_exprs) == {"ddx", "ddy", "ddw"}
    f = ode_function(problem)
    X, Y, w, dx, dy, dw, xa, U = 0.3, -0.9, 0.1, 0.2, -0.1, 0.05, 2.0, 0.7
    ode, alg = f([X, Y, w, dx, dy, dw], [U], [xa])
    ddx, ddy, ddw = (w - X) * xa / 1, 9.81 - Y * xa / 1, ((X - w) * xa - U) / 1
    np.testing.assert_allclose(np.array(ode).ravel(), [dx, dy, dw, ddx, ddy, ddw], rtol=1e-14)
    expected_alg = (X - w) * (ddx - ddw) + Y * ddy + dy * dy + (dx - dw) ** 2
    np.testing.assert_allclose(float(alg), expected_alg, rtol=1e-14)


def test_impact_furuta_model_loads_unchanged(tmp_path: Path) -> None:
    model = impact_models() / "furuta.yaml"
    path = problem_around(tmp_path, model)
    problem = load_problem(path)
    assert (problem.model.nx, problem.model.nu) == (4, 1)
    assert [p.name for p in problem.parameters] == ["b1", "b2"]
    assert problem.parameter("b2").values.tolist() == [[0.00013347]]
    assert len(problem.model.outputs) == 8
    assert float(problem.model.constants["l1"]) == pytest.approx(0.043 / 2)
    pivot_z = ca.Function("z", [problem.model.x], [problem.model.output_exprs["pivot_z"]])
    assert float(pivot_z([0, 0, 0, 0])) == 0.1825
    # the model's output 'T' (kinetic energy) hides the horizon length: said as a warning
    result = run_cli("check", str(path))
    assert result.returncode == 0, result.stderr
    assert "warning: the output 'T' hides the built-in 'T' (the horizon length)" in result.stderr


def test_an_fmu_model_is_refused_for_export(tmp_path: Path) -> None:
    model = fmu_model_file(tmp_path)
    path = problem_around(tmp_path, model).read_text().replace("name: ipopt",
                                                               "name: sqpmethod")
    problem = tmp_path / "fmu_problem.yaml"
    problem.write_text(path)
    result = run_cli("build", str(problem), "--no-compile", "-o", str(tmp_path / "out"))
    assert result.returncode == 1
    assert "the model is an FMU: its binary is needed at run time" in result.stderr
    assert not (tmp_path / "out").exists()


def test_an_fmu_model_solves_to_the_optimum_of_the_same_equations_inline(tmp_path: Path) -> None:
    from impactc.pipeline import compile_nlp
    from impactc.solve.solver import Solver
    fmu = make_fmu(tmp_path)
    declarations = "differential_states: [{name: theta}, {name: omega}]\ncontrols: [{name: v}]\n"
    models = {"fmu": f"equations: {{external: {{type: fmu, file_name: {fmu.name}, "
                     "native: true}}\n",
              "inline": "equations: {inline: {ode: {theta: omega, omega: -12.5*omega + 230*v}}}\n"}
    objectives = {}
    for kind, equations in models.items():
        model = tmp_path / f"{kind}.yaml"
        model.write_text(declarations + equations)
        problem = problem_around(tmp_path, model)
        problem.write_text(problem.read_text().replace("objective:", "constraints:\n"
                           "  - {at: t0, expr: 'x == vertcat(1, 0)'}\n"
                           "  - {expr: '-1 <= v <= 1'}\nobjective:"))
        result = Solver(compile_nlp(problem)).solve()
        assert result.success, (kind, result.status)
        objectives[kind] = result.objective
    assert objectives["fmu"] == pytest.approx(objectives["inline"], rel=1e-6)
