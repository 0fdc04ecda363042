"""impactc_sqp you can trust: on problems taken from other tools' examples it reaches ipopt's
optimum from the file's guess, in Python and through the exported C's bindings; it never calls
a point solved when it stopped early (an iteration or time limit, a NaN) or when a huge
multiplier or an absurd scale would hide a residual; and "infeasible" is only ever said of a
problem that is (locally) infeasible."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_success_means_solved import INTEGRATOR as PLAIN_INTEGRATOR

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.registries import SOLVERS
from impactc.solve.solver import Solver
from impactc.transcription.optimality import OptimalityCheck

from conftest import ROOT, run_cli

PEERS = ROOT / "tests" / "data" / "peers"
# problem -> from which tool's examples; the bioreactor (eight collocation elements of degree
# four per interval) is the long one
PROBLEMS = {
    "cstr": "do-mpc: a reactor, scaled states, a soft bound, input rates, collocation",
    "bicycle": "Rockit/acados: a minimum-time car (a free end time)",
    "unicycle": "Rockit: a soft terminal goal that cannot be reached",
    "rocket": "CasADi: a badly scaled problem (SI units), no scale given",
    "furuta": "IMPACT/Rockit: a swing-up from a zero guess",
    "bioreactor": "do-mpc: collocation of a high degree",
}


def peer(name: str, **overrides):
    return compile_nlp(PEERS / f"{name}.yaml", Overrides(**overrides))


@pytest.fixture(scope="module")
def optima() -> dict[str, float]:
    """ipopt's optimum of each peer problem, from the file's guess."""
    found = {}
    for name in PROBLEMS:
        result = Solver(peer(name, solver="ipopt")).solve()
        assert result.success, (name, result.solver_status)
        found[name] = result.objective
    return found


def close(a: float, b: float, tol: float = 1e-6) -> bool:
    return abs(a - b) <= tol * max(1.0, abs(b))


@pytest.mark.c
@pytest.mark.parametrize("name", [pytest.param(n, marks=[pytest.mark.slow]
                                               if n == "bioreactor" else [])
                                  for n in PROBLEMS])
def test_impactc_sqp_reaches_ipopts_optimum(name: str, optima: dict[str, float]) -> None:
    """The Python solve (the exported C through its bindings, started where the file says),
    and the exported controller's own fresh start (the guess compiled into its C)."""
    from impactc.solve.compiled import compiled_folder, load_controller, run_time_options
    nlp = peer(name, solver="impactc_sqp")
    result = Solver(nlp).solve()
    assert result.success, (name, result.status, result.solver_status, result.residuals)
    assert close(result.objective, optima[name]), (name, result.objective, optima[name])
    m = load_controller(compiled_folder(nlp), nlp.problem.name)
    for key, value in run_time_options(nlp).items():  # the file's (the swing-up's max_iter)
        m.set_option(key, value)
    m.set("p", nlp.p_default)
    m.freshstart()
    assert m.solve() == 0
    assert close(m.stats["objective"], optima[name]), (name, m.stats["objective"])


def edited_motor(tmp_path: Path, *replacements: tuple[str, str]) -> Path:
    text = (ROOT / "problems" / "motor.yaml").read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "motor.yaml"
    path.write_text(text)
    return path


SOFT_1E9 = ("  - expr: -10 <= v <= 10", "  - {expr: -10 <= v <= 10, soft: {linear: 1e9}}")
TINY_SCALE = ("    - {name: v, unit: V}", "    - {name: v, unit: V, scale: 1e-6}")
HUGE_SCALE = ("    - {name: v, unit: V}", "    - {name: v, unit: V, scale: 1e6}")
EARLY_STOPS = [("max_iter", "0"), ("max_iter", "1"), ("max_time", "1e-9")]


@pytest.mark.c
@pytest.mark.parametrize("variant", ["soft_1e9", "tiny_scale", "huge_scale"])
@pytest.mark.parametrize("option, value", EARLY_STOPS)
def test_an_early_stop_is_never_solved(tmp_path: Path, variant: str, option: str,
                                       value: str) -> None:
    """In Python (impactc solve, exit 3) and in C (the exported controller's own status)."""
    from impactc.solve.compiled import compiled_folder, load_controller
    change = {"soft_1e9": SOFT_1E9, "tiny_scale": TINY_SCALE, "huge_scale": HUGE_SCALE}[variant]
    # the motor is linear-quadratic: one iteration solves it; from a guess away from its
    # optimum, a start of x_meas = [1, 0] needs the second iteration for its active bounds
    path = edited_motor(tmp_path, change)
    result = run_cli("solve", "--json", str(path), "--solver", "impactc_sqp", "--option",
                     f"{option}={value}", "--set", "x_meas=[1,0]")
    data = json.loads(result.stdout)
    assert result.returncode == 3 and data["success"] is False, (result.stdout, result.stderr)
    assert data["status"] == {"max_iter": "max_iter", "max_time": "time_limit"}[option], data
    typed = int(value) if option == "max_iter" else float(value)
    nlp = compile_nlp(path, Overrides(solver="impactc_sqp", solver_options={option: typed}))
    m = load_controller(compiled_folder(nlp), "motor")
    m.set_option(option, typed)
    m.set("p", nlp.parameter_vector({"x_meas": [1.0, 0.0]}))
    m.freshstart()
    assert m.solve() != 0


@pytest.mark.c
@pytest.mark.parametrize("variant", ["soft_1e9", "tiny_scale", "huge_scale"])
def test_the_same_files_solve_when_not_stopped(tmp_path: Path, variant: str) -> None:
    """What an early stop is not: the same problems reach ipopt's optimum of the plain motor
    (a scale does not move the optimum, and a linear weight of 1e9 is an exact penalty: the
    soft bound holds). ipopt itself, on the soft one, stops 5e-6 above it: its interior
    point leaves slacks of 1e-14 that the weight makes 1e-3 of objective."""
    change = {"soft_1e9": SOFT_1E9, "tiny_scale": TINY_SCALE, "huge_scale": HUGE_SCALE}[variant]
    p = {"x_meas": [1.0, 0.0]}
    plain = compile_nlp(ROOT / "problems" / "motor.yaml", Overrides(solver="ipopt"))
    reference = Solver(plain).solve(plain.parameter_vector(p))
    nlp = compile_nlp(edited_motor(tmp_path, change), Overrides(solver="impactc_sqp"))
    result = Solver(nlp).solve(nlp.parameter_vector(p))
    assert reference.success and result.success, (result.status, result.residuals)
    assert close(result.objective, reference.objective)


@pytest.mark.c
def test_a_nan_in_a_function_is_not_finite_in_python_and_in_c(tmp_path: Path) -> None:
    from impactc.solve.compiled import compiled_folder, load_controller
    path = edited_motor(tmp_path, ("  R:      {value: 0.01}", "  R:      {value: 0.01}\n"
                                   "  c:      {value: 1}"),
                        ("+ R*(v - u_s)**2\n", "+ R*(v - u_s)**2 + sqrt(c)\n"))
    result = run_cli("solve", "--json", str(path), "--solver", "impactc_sqp", "--set", "c=-1")
    data = json.loads(result.stdout)
    assert result.returncode == 3 and data["status"] == "not_finite", result.stdout
    nlp = compile_nlp(path, Overrides(solver="impactc_sqp"))
    m = load_controller(compiled_folder(nlp), "motor")
    m.set("p", nlp.parameter_vector({"c": -1.0}))
    m.freshstart()
    assert m.solve() == 2  # IMPACT_NOT_FINITE


def test_a_huge_multiplier_does_not_shrink_the_residual(tmp_path: Path) -> None:
    """At the guess of the motor with a soft bound of weight 1e9, whose slacks' multipliers
    are 1e9, the residuals with impactc's own estimated multipliers are far from solved (the
    largest term once scaled the test by 1e9)."""
    nlp = compile_nlp(edited_motor(tmp_path, SOFT_1E9), Overrides(solver="ipopt"))
    check = OptimalityCheck(nlp)
    assert not check.measure(nlp.w0, nlp.p_default).within()
    solved = Solver(nlp).solve()
    assert solved.success and check.measure(solved.w, nlp.p_default, solved.lam_w,
                                            solved.lam_g).within()


def test_stationarity_counts_in_physical_units(tmp_path: Path) -> None:
    """With scale 1e-6 on the control, a control off its optimum by 1e-3 V changes the scaled
    gradient by 1e-9 only: the physical residual sees it."""
    nlp = compile_nlp(edited_motor(tmp_path, TINY_SCALE), Overrides(solver="ipopt"))
    solved = Solver(nlp).solve()
    assert solved.success
    moved = solved.w.copy()
    moved[nlp.u_index[5]] += 1e-3 / 1e-6  # 1 mV, in the solver's variable
    check = OptimalityCheck(nlp)
    assert not check.measure(moved, nlp.p_default).within()
    assert check.measure(solved.w, nlp.p_default).within()


def test_every_solver_says_which_of_its_statuses_are_success() -> None:
    assert all(info.success for info in SOLVERS.values()), \
        [name for name, info in SOLVERS.items() if not info.success]


INTEGRATOR = PLAIN_INTEGRATOR + "solver: {name: impactc_sqp}\n"


@pytest.mark.c
@pytest.mark.parametrize("constraint", ["{at: tf, expr: p == 5}", "expr: p**2 <= -1"])
def test_infeasible_only_where_the_problem_is(tmp_path: Path, constraint: str) -> None:
    """p(T) = 5 with |u| <= 1 over T = 1 from p(0) = 0, and p^2 <= -1: both locally
    infeasible, so impactc_sqp's restoration ends at a point of nonzero infeasibility."""
    path = tmp_path / "problem.yaml"
    path.write_text(INTEGRATOR + f"""objective: {{sum: u**2}}
constraints:
  - {{at: t0, expr: p == 0}}
  - {constraint}
  - expr: -1 <= u <= 1
""")
    result = run_cli("solve", "--json", str(path))
    data = json.loads(result.stdout)
    assert result.returncode == 3 and data["status"] == "infeasible", result.stdout


@pytest.mark.c
def test_a_feasible_problem_whose_first_qp_is_infeasible_is_solved(tmp_path: Path) -> None:
    """p(T)^2 >= 1/4 linearized at the guess p = 0.1 asks p(T) >= 1.3, beyond p(T) <= 0.6:
    no QP step satisfies both, yet p(T) = 0.5 is reachable. The elastic QP finds it; ipopt
    agrees."""
    path = tmp_path / "problem.yaml"
    path.write_text(INTEGRATOR + """initial_guess: {p: 0.1}
objective: {sum: u**2}
constraints:
  - {at: t0, expr: p == 0}
  - {at: tf, expr: p**2 >= 0.25}
  - {at: tf, expr: p <= 0.6}
  - expr: -1 <= u <= 1
""")
    results = [Solver(compile_nlp(path, Overrides(solver=s))).solve()
               for s in ("ipopt", "impactc_sqp")]
    assert all(r.success for r in results), [(r.status, r.solver_status) for r in results]
    assert close(results[1].objective, results[0].objective)
    np.testing.assert_allclose(results[1].X[0, -1], 0.5, atol=1e-8)


@pytest.mark.c
def test_a_collocation_problem_of_high_degree_exports_compact_c(tmp_path: Path) -> None:
    """Eight elements of degree four per interval: the derivatives' nonzeros alone are written
    (a dense Hessian of the stage made a 2.2 MB file that took ten minutes to compile)."""
    from impactc.export.build import build
    nlp = peer("bioreactor", solver="impactc_sqp")
    folder = build(nlp, tmp_path / "bioreactor", "bioreactor.yaml", compile_and_run=False)
    assert sum(p.stat().st_size for p in folder.directory.glob("bioreactor_casadi*.c")) < 600_000


def test_the_exported_readme_and_header_list_every_status(tmp_path: Path) -> None:
    """Each status the solver can return, with its code as the header defines it."""
    import re

    from impactc.export.backends import impactc_sqp, sqpmethod
    for backend, solver in ((impactc_sqp, "impactc_sqp"), (sqpmethod, "sqpmethod")):
        out = tmp_path / solver
        result = run_cli("build", "problems/motor.yaml", "--solver", solver, "--no-compile",
                         "-o", str(out))
        assert result.returncode == 0, result.stderr
        header, readme = (out / "motor.h").read_text(), (out / "README.md").read_text()
        defined = dict(re.findall(r"#define (IMPACT_[A-Z_]+) \(?(-?\d+)\)?", header))
        for macro, code, meaning in backend.STATUSES:
            assert defined[macro] == str(code), macro
            assert f"| {code} | `{macro}` | {meaning} |" in readme, macro
