"""Scenario trees (robust multi-stage MPC): `uncertainty:` against do-mpc's own result on its
CSTR example, against trees written directly in CasADi (the way do-mpc builds them: one
variable per tree node), exported by sqpmethod, and its bad uses as positioned errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli

TREES = ROOT / "tests" / "data" / "trees"  # (not peers: impactc_sqp takes no tree)

# do-mpc 5.1.2 (CasADi 3.8.2, ipopt tol 1e-12, bound_relax_factor 0) on its CSTR example with
# n_robust = 1, the first step from x0 with u_prev = 0: tests/data/trees/cstr_robust_do_mpc.py
DO_MPC = {"objective": 0.016509994667765152, "u0": [10.209801367005362, -85.02431369384406],
          "C_b_N": [0.5998474283532392, 0.5998728786553958, 0.5998082637940273,
                    0.5999162086373463, 0.5999244757861559, 0.5999039686345453,
                    0.6000149524502668, 0.5999109123400812, 0.6001425305838677]}


def test_the_cstr_tree_reaches_do_mpcs_optimum() -> None:
    """Objective, first control and each scenario's final C_b. Q_dot's penalty is tiny (a
    move of 1 kW costs 2.5e-10), so it is compared in do-mpc's scaled units."""
    nlp = compile_nlp(TREES / "cstr_robust.yaml", Overrides(
        parameters={"u_prev": [0.0, 0.0]}, solver_options={"ipopt": {"tol": 1e-13}}))
    result = Solver(nlp).solve()
    assert result.success, result.status
    assert result.objective == pytest.approx(DO_MPC["objective"], rel=1e-6)
    F, Q_dot = result.U[:, 0]
    assert F == pytest.approx(DO_MPC["u0"][0], rel=1e-6)
    assert abs(Q_dot - DO_MPC["u0"][1]) / 2000 < 1e-5
    scenarios = len(DO_MPC["C_b_N"])
    one = nlp.nw // scenarios
    C_b_N = [result.w[s * one + nlp.x_index[-1, 1]] for s in range(scenarios)]
    np.testing.assert_allclose(C_b_N, DO_MPC["C_b_N"], atol=1e-6)
    assert np.ptp(C_b_N) > 1e-4  # the scenarios do differ


TOY = """\
impactc: 1
name: toy_tree
model:
  differential_states: [{name: x}]
  controls: [{name: u}]
  equations: {inline: {discrete: {x: x - a*u}}}
parameters:
  x0: {value: [1.0]}
  a: {value: [1.0]GRID}
uncertainty: {parameters: {a: [0.5, 1.5]}, robust_horizon: ROBUST}
horizon: {T: 3.0}
objective: {sum: x**2 + 0.1*u**2, terminal: x**2}
constraints:
  - {at: t0, expr: x == x0}
  - expr: -0.8 <= u <= 0.8
method: {type: multiple_shooting, N: 3}
solver: {name: SOLVER}
"""


def toy(tmp_path: Path, robust: int = 1, solver: str = "ipopt") -> Path:
    path = tmp_path / "toy_tree.yaml"
    path.write_text(TOY.replace("ROBUST", str(robust)).replace("SOLVER", solver)
                    .replace("GRID", ", grid: control" if robust > 1 else ""))
    return path


def direct_tree(robust: int, values=(0.5, 1.5), N: int = 3) -> tuple[float, float]:
    """The tree as do-mpc lays it out, in CasADi: a control per node (its path of branches,
    as long as robust_horizon), each scenario's states by its path's values."""
    paths = [(i,) if robust == 1 else (i, j) for i in range(2) for j in range(2 if robust > 1
                                                                              else 1)]
    controls: dict[tuple[int, ...], ca.SX] = {}

    def u(k: int, path: tuple[int, ...]) -> ca.SX:
        node = (k, *path[:min(k, robust)])
        controls.setdefault(node, ca.SX.sym(f"u{node}"))
        return controls[node]
    objective = 0
    for path in paths:
        x, cost = ca.SX(1.0), 0
        for k in range(N):
            a = values[path[min(k, robust - 1)]]
            cost += x**2 + 0.1 * u(k, path)**2
            x = x - a * u(k, path)
        objective += (cost + x**2) / len(paths)
    w = ca.vertcat(*controls.values())
    solver = ca.nlpsol("tree", "ipopt", {"x": w, "f": objective},
                       {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes",
                                                       "tol": 1e-12}})
    solution = solver(x0=0, lbx=-0.8, ubx=0.8)
    u0 = float(solution["x"][list(controls).index((0,))])
    return float(solution["f"]), u0


@pytest.mark.parametrize("robust", [1, 2])
def test_a_tree_is_the_tree_written_directly(tmp_path: Path, robust: int) -> None:
    expected, u0 = direct_tree(robust)
    nlp = compile_nlp(toy(tmp_path, robust))
    result = Solver(nlp).solve()
    assert result.success
    assert result.objective == pytest.approx(expected, rel=1e-9)
    assert result.U[0, 0] == pytest.approx(u0, rel=1e-7)
    assert abs(direct_tree(1, values=(0.5, 0.5))[0] - expected) > 1e-3  # the values matter


def test_a_single_shooting_tree_reports_its_first_scenarios_states(tmp_path: Path) -> None:
    """Single shooting integrates the states from the controls: the reported ones are the
    first scenario's (a = 0.5), not the parameter's own value's (a = 1)."""
    expected, u0 = direct_tree(1)
    nlp = compile_nlp(toy(tmp_path), Overrides(method="single_shooting"))
    result = Solver(nlp).solve()
    assert result.success
    assert result.objective == pytest.approx(expected, rel=1e-9)
    assert result.X[0, 1] == pytest.approx(1.0 - 0.5 * u0, rel=1e-9)


def test_a_tree_shares_only_what_its_nodes_share(tmp_path: Path) -> None:
    """robust_horizon 2: u_0 everyone's, u_1 shared by the scenarios of one first branch,
    u_2 each scenario's own."""
    nlp = compile_nlp(toy(tmp_path, 2))
    result = Solver(nlp).solve()
    one = nlp.nw // 4
    U = np.array([[result.w[s * one + nlp.u_index[k, 0]] for k in range(3)] for s in range(4)])
    np.testing.assert_allclose(U[:, 0], U[0, 0], atol=1e-9)
    np.testing.assert_allclose(U[1, 1], U[0, 1], atol=1e-9)
    np.testing.assert_allclose(U[3, 1], U[2, 1], atol=1e-9)
    assert abs(U[0, 1] - U[2, 1]) > 1e-3 and abs(U[0, 2] - U[1, 2]) > 1e-3


@pytest.mark.c
@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_exported_tree_solves_it_in_c(tmp_path: Path) -> None:
    """impactc build of a tree exports sqpmethod (impactc_sqp takes one chain): its C solve
    reaches the directly written tree's optimum."""
    from impactc.export.build import build
    from impactc.solve.compiled import load_controller
    expected, u0 = direct_tree(1)
    nlp = compile_nlp(toy(tmp_path, 1, solver="sqpmethod"))
    build(nlp, tmp_path / "out", "toy_tree.yaml")
    m = load_controller(tmp_path / "out", "toy_tree")
    assert m.solve() == 0
    assert m.stats["objective"] == pytest.approx(expected, rel=1e-8)
    assert float(np.ravel(m.get("u_opt"))[0]) == pytest.approx(u0, rel=1e-7)
    refused = run_cli("build", str(toy(tmp_path, 1, solver="impactc_sqp")), "-o",
                      str(tmp_path / "sqp"))
    assert refused.returncode == 1 and "a scenario tree is solved by ipopt or sqpmethod" in \
        refused.stderr, refused.stderr


@pytest.mark.parametrize("change, line, message", [
    (("{parameters: {a:", "{parameters: {b:"), 10, "unknown parameter 'b'"),
    (("  a: {value: [1.0]}", "  a: {shape: 2, value: [1.0, 2.0]}"), 10,
     "the uncertain parameter 'a' must be a scalar, not 2x1"),
    (("robust_horizon: 1", "robust_horizon: 2"), 10,
     "robust_horizon 2 branches at 2 stages, so 'a' takes a value per stage: give it grid: "
     "control"),
    (("robust_horizon: 1", "robust_horizon: 4"), 10, "robust_horizon 4 is more than the 3 "
     "stages of the horizon"),
    (("[0.5, 1.5]", "[" + ", ".join(["1"] * 40) + "]"), 10, "the tree has 1,600 scenarios"),
    (("{name: ipopt}", "{name: fatrop}"), 17, "a scenario tree is solved by ipopt or sqpmethod"),
])
def test_a_tree_that_cannot_be_is_a_positioned_error(tmp_path: Path, change: tuple[str, str],
                                                     line: int, message: str) -> None:
    path = toy(tmp_path)
    text = path.read_text()
    if "1,600" in message:
        text = text.replace("robust_horizon: 1", "robust_horizon: 2").replace(
            "[1.0]}", "[1.0], grid: control}")
    assert change[0] in text
    path.write_text(text.replace(change[0], change[1]))
    result = run_cli("check", str(path))
    assert result.returncode == 1 and f"toy_tree.yaml:{line}:" in result.stderr, result.stderr
    assert message in result.stderr, result.stderr


def test_a_tree_needs_a_fixed_initial_state(tmp_path: Path) -> None:
    path = toy(tmp_path)
    path.write_text(path.read_text().replace("  - {at: t0, expr: x == x0}\n", ""))
    result = run_cli("solve", str(path))
    assert result.returncode == 1 and "toy_tree.yaml:10:" in result.stderr
    assert "a scenario tree needs the initial state fixed" in result.stderr
