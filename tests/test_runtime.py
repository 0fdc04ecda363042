"""Stage: export, the hand-written C runtime, unit-tested on its own (strict flags, ASan,
UBSan): the generalized Riccati recursion against dense KKT solves with numpy, the QP solver
against clarabel and piqp."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from c_programs import compile_runtime_program
from runtime_problems import (
    braking_qp,
    dense_lq,
    dense_qp,
    lq_input,
    parse_output,
    parse_qp_output,
    qp_input,
    qp_stationarity,
    random_lq,
    random_qp,
    solve_clarabel,
    solve_piqp,
)

from conftest import ROOT

pytestmark = [pytest.mark.c, pytest.mark.sanitize,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]
C_RUNTIME_TESTS = ROOT / "tests" / "c" / "runtime"


@pytest.fixture(scope="module")
def lq_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_runtime_program(C_RUNTIME_TESTS / "lq_check.c",
                           tmp_path_factory.mktemp("runtime") / "lq_check")


def run_lq(program: Path, stages) -> tuple[str, dict]:
    result = subprocess.run([str(program)], input=lq_input(stages), capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    return parse_output(result.stdout)


def assert_same(c: dict, dense: dict, keys=("u", "x", "lam", "mu"), tol: float = 1e-8) -> None:
    for key in keys:
        for k, (got, want) in enumerate(zip(c[key], dense[key], strict=True)):
            scale = 1 + np.abs(want).max(initial=0)
            np.testing.assert_allclose(got, want, atol=tol * scale, err_msg=f"{key}[{k}]")


CASES = [  # N, nx, nu, rows per stage, terminal rows, x0 fixed
    (1, 1, 1, [0, 0], 0, True),
    (5, 2, 1, [0] * 6, 0, True),
    (8, 3, 2, [0] * 9, 3, True),          # terminal rows propagated over several stages
    (6, 4, 1, [0] * 7, 4, True),          # a full terminal state, one control per stage
    (6, 3, 3, [1, 2, 0, 3, 0, 1, 0], 0, True),  # rows the stage's u can satisfy
    (7, 2, 2, [0, 1, 0, 0, 1, 0, 0, 0], 2, False),  # x_0 free
    (10, 4, 2, [2, 0, 1, 0, 2, 0, 1, 0, 0, 1, 0], 1, True),
    (3, 5, 0, [0, 0, 0, 0], 0, True),     # no controls at all
]


@pytest.mark.parametrize("case", CASES, ids=[f"N{c[0]}-nx{c[1]}-nu{c[2]}" for c in CASES])
@pytest.mark.parametrize("seed", range(4))
def test_riccati_equals_the_dense_kkt_solve(lq_program: Path, case, seed: int) -> None:
    N, nx, nu, rows, terminal, fixed = case
    rng = np.random.default_rng(1000 * seed + N)
    stages = random_lq(rng, N, nx, nu, rows, terminal, fixed)
    dense = dense_lq(stages)
    if dense["residual"][0] > 1e-6:
        pytest.skip("the random rows happen to be inconsistent")
    status, c = run_lq(lq_program, stages)
    assert status == "0"
    assert_same(c, dense)


def test_dependent_consistent_rows_are_found_and_solved(lq_program: Path) -> None:
    rng = np.random.default_rng(7)
    stages = random_lq(rng, 6, 3, 1, [0] * 7, 2, True)
    last = stages[-1]  # the terminal rows twice, and their sum: consistent, dependent
    last.Ex = np.vstack([last.Ex, last.Ex, last.Ex.sum(axis=0)])
    last.Eu = np.zeros((last.Ex.shape[0], 0))
    last.e = np.concatenate([last.e, last.e, [last.e.sum()]])
    dense = dense_lq(stages)
    status, c = run_lq(lq_program, stages)
    assert status == "0"
    assert_same(c, dense, keys=("u", "x"))  # the multipliers are not unique


def test_inconsistent_rows_are_reported(lq_program: Path) -> None:
    rng = np.random.default_rng(8)
    stages = random_lq(rng, 4, 2, 1, [0] * 5, 0, True)
    last = stages[-1]  # x_N[0] = 1 and x_N[0] = 2
    last.Ex = np.array([[1.0, 0.0], [1.0, 0.0]])
    last.Eu = np.zeros((2, 0))
    last.e = np.array([-1.0, -2.0])
    status, _ = run_lq(lq_program, stages)
    assert status == "2"


def test_an_unreachable_terminal_state_is_inconsistent(lq_program: Path) -> None:
    """Two steps of one control cannot reach any 4-dimensional state from a fixed x_0."""
    rng = np.random.default_rng(9)
    stages = random_lq(rng, 2, 4, 1, [0] * 3, 4, True)
    status, _ = run_lq(lq_program, stages)
    assert status == "2"


def test_a_nonconvex_stage_is_reported(lq_program: Path) -> None:
    rng = np.random.default_rng(10)
    stages = random_lq(rng, 3, 2, 1, [0] * 4, 0, True)
    stages[1].R = np.array([[-5.0]])
    status, _ = run_lq(lq_program, stages)
    assert status == "1"


def test_the_runtime_compiles_strictly_as_c_and_as_cpp(tmp_path: Path) -> None:
    if shutil.which("c++") is None:
        pytest.skip("no C++ compiler")
    source = C_RUNTIME_TESTS / "lq_check.c"
    for compiler, flags in (("cc", ["-std=c99"]), ("c++", ["-x", "c++"])):
        result = subprocess.run([compiler, *flags, "-Wall", "-Wextra", "-pedantic", "-Werror",
                                 f"-I{ROOT / 'impactc' / 'export' / 'runtime'}",
                                 "-fsyntax-only", str(source)], capture_output=True, text=True)
        assert result.returncode == 0, (compiler, result.stderr)


@pytest.fixture(scope="module")
def qp_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_runtime_program(C_RUNTIME_TESTS / "qp_check.c",
                           tmp_path_factory.mktemp("runtime") / "qp_check")


def run_qp(program: Path, stages) -> dict:
    result = subprocess.run([str(program)], input=qp_input(stages), capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return parse_qp_output(result.stdout)


def c_vectors(solve: dict, stages) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    z = np.concatenate([np.concatenate([u, x]) for u, x in zip(solve["u"], solve["x"],
                                                              strict=True)])
    dyn = np.concatenate(solve["lam"][1:])
    mu = np.concatenate(solve["mu"])
    return z, dyn, mu


QP_CASES = [  # N, nx, nu, ng, width, terminal rows, x0 fixed
    (5, 2, 1, 0, 0.3, 0, True),
    (10, 2, 1, 1, 0.2, 0, True),
    (8, 4, 2, 2, 0.3, 0, True),
    (12, 3, 1, 1, 0.5, 2, True),
    (6, 3, 3, 0, 0.1, 0, False),
    (15, 4, 1, 2, 0.3, 1, True),
    (20, 2, 2, 1, 0.05, 0, True),    # almost everything active
]


@pytest.mark.parametrize("case", QP_CASES,
                         ids=[f"N{c[0]}-nx{c[1]}-nu{c[2]}-ng{c[3]}" for c in QP_CASES])
@pytest.mark.parametrize("seed", range(5))
def test_qp_equals_clarabel_and_piqp(qp_program: Path, case, seed: int) -> None:
    assert_qp_equals_clarabel_and_piqp(qp_program, case, seed)


# the runtime as a generated solver compiles it where every stage has 2 states
FIXED_NX = 2


def sized_programs(tmp_path_factory: pytest.TempPathFactory, nx: int) -> dict[str, Path]:
    """The recursion's and the QP's checks compiled as a generated solver compiles the runtime
    where every stage has nx states"""
    folder = tmp_path_factory.mktemp(f"runtime_nx{nx}")
    return {name: compile_runtime_program(C_RUNTIME_TESTS / f"{name}_check.c",
                                          folder / f"{name}_check",
                                          defines=(f"IC_FIXED_NX={nx}",))
            for name in ("lq", "qp")}


def assert_riccati_equals_dense(program: Path, case, seed: int) -> None:
    N, nx, nu, rows, terminal, fixed = case
    stages = random_lq(np.random.default_rng(seed), N, nx, nu, rows, terminal, fixed)
    status, c = run_lq(program, stages)
    assert status == "0"
    assert_same(c, dense_lq(stages))


@pytest.fixture(scope="module")
def fixed_nx_programs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return sized_programs(tmp_path_factory, FIXED_NX)


@pytest.mark.parametrize("case", [c for c in QP_CASES if c[1] == FIXED_NX],
                         ids=[f"N{c[0]}-nu{c[2]}-ng{c[3]}" for c in QP_CASES
                              if c[1] == FIXED_NX])
@pytest.mark.parametrize("seed", range(2))
def test_the_qp_sized_at_compile_time_equals_clarabel_and_piqp(
        fixed_nx_programs: dict[str, Path], case, seed: int) -> None:
    assert_qp_equals_clarabel_and_piqp(fixed_nx_programs["qp"], case, seed)


@pytest.mark.parametrize("case", [c for c in CASES if c[1] == FIXED_NX],
                         ids=[f"N{c[0]}-nu{c[2]}" for c in CASES if c[1] == FIXED_NX])
def test_the_riccati_sized_at_compile_time_equals_the_dense_kkt_solve(
        fixed_nx_programs: dict[str, Path], case) -> None:
    assert_riccati_equals_dense(fixed_nx_programs["lq"], case, case[0])


# and where every stage has 9 (IC_LARGE_BLOCKS: the kernels' paths for 8 rows and more)
LARGE_NX = 9


@pytest.fixture(scope="module")
def large_nx_programs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return sized_programs(tmp_path_factory, LARGE_NX)


@pytest.mark.parametrize("case", [
    (6, LARGE_NX, 3, [0] * 7, 0, True),
    (5, LARGE_NX, 2, [1, 0, 2, 0, 1, 0], 3, True),   # rows, and terminal ones propagated
    (4, LARGE_NX, 1, [0] * 5, 0, False),
], ids=["plain", "rows", "x0-free"])
def test_the_riccati_with_large_blocks_equals_the_dense_kkt_solve(
        large_nx_programs: dict[str, Path], case) -> None:
    assert_riccati_equals_dense(large_nx_programs["lq"], case, case[0] + 40)


@pytest.mark.parametrize("case", [(8, LARGE_NX, 3, 2, 0.3, 0, True),
                                  (6, LARGE_NX, 2, 1, 0.1, 2, True)],
                         ids=["bounds-rows", "tight-terminal"])
@pytest.mark.parametrize("seed", range(2))
def test_the_qp_with_large_blocks_equals_clarabel_and_piqp(
        large_nx_programs: dict[str, Path], case, seed: int) -> None:
    assert_qp_equals_clarabel_and_piqp(large_nx_programs["qp"], case, seed)


def test_the_runtime_sized_at_compile_time_refuses_other_sizes(
        fixed_nx_programs: dict[str, Path]) -> None:
    stages = random_lq(np.random.default_rng(3), 4, FIXED_NX + 1, 1, [0] * 5, 0, True)
    result = subprocess.run([str(fixed_nx_programs["lq"])], input=lq_input(stages),
                            capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stdout) == (1, "status setup\n")


def assert_qp_equals_clarabel_and_piqp(qp_program: Path, case, seed: int) -> None:
    N, nx, nu, ng, width, terminal, fixed = case
    rng = np.random.default_rng(7000 + 100 * seed + N)
    stages = random_qp(rng, N, nx, nu, ng, width, terminal, fixed)
    dense = dense_qp(stages)
    refs = [solve_clarabel(dense), solve_piqp(dense)]
    if any(r["status"] != "Solved" for r in refs):
        assert all(r["status"] != "Solved" for r in refs), [r["status"] for r in refs]
        solves = run_qp(qp_program, stages)
        assert solves["cold"]["status"] == 2, "an infeasible QP must be reported so"
        return
    for ref in refs:  # the references' multipliers, in our convention, satisfy the KKT
        assert qp_stationarity(dense, ref["x"], ref["dyn"], ref["mu"]) < 1e-7
    # where the references disagree, neither is trusted beyond their disagreement
    spread = {key: np.abs(refs[0][key] - refs[1][key]).max() for key in ("x", "dyn", "mu")}
    solves = run_qp(qp_program, stages)
    for label in ("cold", "warm"):
        solve = solves[label]
        assert solve["status"] == 0, (label, solve["status"])
        z, dyn, mu = c_vectors(solve, stages)
        assert qp_stationarity(dense, z, dyn, mu) < 1e-9
        assert np.all(dense.J @ z >= dense.lb - 1e-9) and np.all(dense.J @ z <= dense.ub + 1e-9)
        for ref in refs:
            scale = 1 + np.abs(ref["mu"]).max()
            # to 1e-8 where the two references agree; beyond that, piqp is often the less
            # accurate (clarabel's and our KKT residuals are 1e-15 where it is 1e-9)
            np.testing.assert_allclose(z, ref["x"], atol=1e-8 * (1 + np.abs(ref["x"]).max())
                                       + 2 * spread["x"])
            np.testing.assert_allclose(dyn, ref["dyn"], atol=1e-8 * scale + 2 * spread["dyn"])
            np.testing.assert_allclose(mu, ref["mu"], atol=1e-8 * scale + 2 * spread["mu"])
    assert solves["warm"]["ipm"] == 0 and solves["warm"]["as"] == 1  # one recursion, verified


def test_an_inconsistent_update_is_taken_back_not_left_to_the_interior_point(
        qp_program: Path) -> None:
    """From an empty active set, the active set's updates join the braking force's bounds and
    the wall's position bounds at once, more than the free forces can meet: the recursion
    finds the set inconsistent, and the update is taken back (its force joins first) instead
    of falling back to the interior point; the active set then reaches clarabel's and piqp's
    optimum on its own."""
    stages = braking_qp()
    dense = dense_qp(stages)
    refs = [solve_clarabel(dense), solve_piqp(dense)]
    assert all(r["status"] == "Solved" for r in refs)
    empty = run_qp(qp_program, stages)["empty"]
    assert empty["status"] == 0
    assert empty["back"] >= 1 and empty["ipm"] == 0, empty  # taken back, no interior point
    z, dyn, mu = c_vectors(empty, stages)
    assert qp_stationarity(dense, z, dyn, mu) < 1e-9
    for ref in refs:
        np.testing.assert_allclose(z, ref["x"], atol=1e-7 * (1 + np.abs(ref["x"]).max()))
        np.testing.assert_allclose(mu, ref["mu"], atol=1e-7 * (1 + np.abs(ref["mu"]).max()))


def bounded_at_qp(stages_bounded: tuple[int, ...]) -> list:
    """A QP of N 10 whose controls are bounded at the given stages alone (tightly: they are
    active at the optimum), the states free but for a fixed x_0."""
    stages = random_qp(np.random.default_rng(5), 10, 2, 1, 0, width=0.02)
    for k, s in enumerate(stages):
        kept = np.zeros(len(s.lb), dtype=bool)
        kept[:s.nu] = k in stages_bounded  # the control, first
        kept[s.nu:] = k == 0               # x_0
        s.lb[~kept], s.ub[~kept] = -np.inf, np.inf
    return stages


@pytest.mark.parametrize("bounded", [(0, 1), (8, 9)])
def test_an_active_set_update_refactors_the_stages_up_to_its_last_change(
        qp_program: Path, bounded: tuple[int, ...]) -> None:
    """From an empty active set every update joins bounds of the given stages: the first
    solve factors all 11 stages, each update after it those up to the last stage it changed
    (a stage's factors depend on the stages after it alone), and the solution is clarabel's
    (a stage left unfactored after its rows changed fails here, as does a full refactoring)."""
    stages = bounded_at_qp(bounded)
    dense = dense_qp(stages)
    ref = solve_clarabel(dense)
    assert ref["status"] == "Solved"
    empty = run_qp(qp_program, stages)["empty"]
    assert empty["status"] == 0 and empty["ipm"] == 0 and empty["as"] >= 2, empty
    updates = empty["as"] - 1
    assert 11 + updates * (min(bounded) + 1) <= empty["factored"], empty
    assert empty["factored"] <= 11 + updates * (max(bounded) + 1), empty
    z, dyn, mu = c_vectors(empty, stages)
    assert qp_stationarity(dense, z, dyn, mu) < 1e-9
    np.testing.assert_allclose(z, ref["x"], atol=1e-7 * (1 + np.abs(ref["x"]).max()))


@pytest.mark.parametrize("seed", range(3))
def test_the_interior_point_keeps_its_rows_qr_after_its_first_factorization(
        qp_program: Path, seed: int) -> None:
    """A cold solve's interior point has the equalities for rows in every iteration (x_0, the
    terminal rows, a general row held at equal bounds): each factorization after its first
    keeps their QR and propagation; it converges (before its 50 iterations: a kept
    factorization with a stale part does not) and, polished, reaches clarabel's optimum."""
    stages = random_qp(np.random.default_rng(20 + seed), 12, 3, 2, 1, width=0.5, terminal=2)
    stages[4].lb[-1] = stages[4].ub[-1] = 0.1  # an equality row in the middle
    dense = dense_qp(stages)
    ref = solve_clarabel(dense)
    assert ref["status"] == "Solved"
    cold = run_qp(qp_program, stages)["cold"]
    assert cold["status"] == 0 and 2 <= cold["ipm"] < 50, cold
    # the same stages (those with rows) in every factorization after the first
    assert cold["kept"] > 0 and cold["kept"] % (cold["ipm"] - 1) == 0, cold
    z, _, _ = c_vectors(cold, stages)
    np.testing.assert_allclose(z, ref["x"], atol=1e-6 * (1 + np.abs(ref["x"]).max()))


def twin_controls_qp(gap: float) -> list:
    """Two controls of one effect (equal columns of B) whose own Hessian [[1, 1 - gap],
    [1 - gap, 1]] nearly agrees: the recursion's Quu is singular but for gap along u1 - u2,
    its second Cholesky pivot about gap of its diagonal; the gradient is the same in both, so
    that the optimum splits the effect evenly. The controls are free, x_0 is fixed."""
    stages = random_qp(np.random.default_rng(11), 6, 2, 2, 0, width=0.5)
    for s in stages[:-1]:
        s.R = np.array([[1.0, 1.0 - gap], [1.0 - gap, 1.0]])
        s.S = np.zeros((2, 2))
        s.r = np.full(2, s.r[0])
        s.B = np.repeat(s.B[:, :1], 2, axis=1)
        s.lb[:2], s.ub[:2] = -np.inf, np.inf
    return stages


@pytest.mark.parametrize("gap, checked", [(0.5, False), (1e-10, True)])
def test_the_qps_own_check_runs_where_its_factorization_is_nearly_singular(
        qp_program: Path, gap: float, checked: bool) -> None:
    """The recursion's solution is checked against its KKT conditions only where a pivot of
    its factorization kept less than sqrt(eps) of its own size: every active-set solve of the
    nearly singular twin controls is checked, none of the well-conditioned ones (a check the
    runtime skipped or always ran fails here); both reach clarabel's optimum."""
    stages = twin_controls_qp(gap)
    dense = dense_qp(stages)
    ref = solve_clarabel(dense)
    assert ref["status"] == "Solved"
    solves = run_qp(qp_program, stages)
    for label in ("cold", "warm"):
        solve = solves[label]
        assert solve["status"] == 0, (label, solve)
        assert solve["as"] >= 1
        assert solve["checks"] == (solve["as"] if checked else 0), (label, solve)
        z, dyn, mu = c_vectors(solve, stages)
        assert qp_stationarity(dense, z, dyn, mu) < 1e-9
        u = np.array([solve["u"][k] for k in range(len(stages) - 1)])
        np.testing.assert_allclose(u[:, 0], u[:, 1], atol=1e-5)  # the even split
        np.testing.assert_allclose(z, ref["x"], atol=1e-5 * (1 + np.abs(ref["x"]).max()))


def test_qp_with_crossed_bounds_is_infeasible(qp_program: Path) -> None:
    stages = random_qp(np.random.default_rng(1), 4, 2, 1, 0)
    stages[2].lb[0], stages[2].ub[0] = 1.0, -1.0
    assert run_qp(qp_program, stages)["cold"]["status"] == 2


def test_qp_with_an_unreachable_target_is_infeasible(qp_program: Path) -> None:
    """|u| <= 0.01 cannot bring x_N to 5 from a fixed x_0."""
    rng = np.random.default_rng(2)
    stages = random_qp(rng, 5, 2, 1, 0, width=0.01, terminal=2)
    stages[-1].lb[-2:] = stages[-1].ub[-2:] = 5.0
    dense = dense_qp(stages)
    assert solve_clarabel(dense)["status"] != "Solved"
    assert run_qp(qp_program, stages)["cold"]["status"] == 2


@pytest.fixture(scope="module")
def memory_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_runtime_program(C_RUNTIME_TESTS / "memory_check.c",
                                   tmp_path_factory.mktemp("runtime") / "memory_check")


@pytest.mark.parametrize("sizes", [
    "3 2 1 0 2 1 0 2 1 1 2 0 0 5",            # N, then nx nu ng per stage, then nps
    "5 4 2 1 4 2 1 4 2 0 4 2 3 4 3 0 3 0 2 17",
    "1 6 2 1 6 0 0 9",
    "2 15 3 0 15 3 1 15 0 4 40",
])
def test_memory_macros_are_what_the_setup_takes(memory_program: Path, sizes: str) -> None:
    out = subprocess.run([str(memory_program), *sizes.split()], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    words = out.stdout.split()
    assert words[1] == words[2] and words[4] == words[5], out.stdout


# ---- the SQP on a hand-written toy OCP (tests/c/runtime/sqp_check.c, no CasADi) ----

@pytest.fixture(scope="module")
def sqp_program(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_runtime_program(C_RUNTIME_TESTS / "sqp_check.c",
                                   tmp_path_factory.mktemp("runtime") / "sqp_check")


def run_sqp(program: Path, scenario: str, print_level: int | None = None) -> dict[str, float]:
    """The last line's numbers (with print_level, the lines before it are the iterations')"""
    args = [str(program), scenario] + ([str(print_level)] if print_level is not None else [])
    result = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and "runtime error" not in result.stderr, result.stderr
    words = result.stdout.splitlines()[-1].split()
    return {words[i]: float(words[i + 1]) for i in range(0, len(words), 2)}


def toy_optimum(a: float = 1.0, x0: float = 0.0, xr: float = 1.0, umax: float = 2.0,
                row: str = "", xN: float = 0.0) -> float:
    """sqp_check.c's toy OCP written directly with CasADi (Opti, ipopt)."""
    import casadi as ca
    N, h, r, wN = 20, 0.1, 0.1, 10.0
    opti = ca.Opti()
    x, u = opti.variable(N + 1), opti.variable(N)
    opti.subject_to(x[0] == x0)
    for k in range(N):
        opti.subject_to(x[k + 1] == x[k] + h * (a * ca.sin(x[k]) + u[k]))
    opti.subject_to(opti.bounded(-umax, u, umax))
    if row == "equal":
        opti.subject_to(x[N] == xN)
    if row == "cube":
        opti.subject_to(x[N] ** 3 == 1)
        opti.set_initial(x, 1.0)
    opti.minimize(0.5 * ca.sumsqr(x[:N] - xr) + 0.5 * r * ca.sumsqr(u)
                  + 0.5 * wN * (x[N] - xr) ** 2)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "tol": 1e-12})
    return float(opti.solve().value(opti.f))


@pytest.mark.parametrize("scenario, reference", [
    ("solve", {}), ("terminal", {"row": "equal", "xN": 1.5}),
    ("first_qp_infeasible", {"row": "cube"}),
    ("unstable", {"a": 8.0, "x0": 0.1, "xr": 0.0, "row": "equal", "xN": 0.0}),
])
def test_the_sqp_reaches_the_toys_optimum(sqp_program: Path, scenario: str,
                                          reference: dict) -> None:
    out = run_sqp(sqp_program, scenario)
    assert out["status"] == 0, out
    assert out["objective"] == pytest.approx(toy_optimum(**reference), rel=1e-8)
    if scenario == "first_qp_infeasible":  # x_N^3 = 1 linearized at 0 has no solution
        assert out["elastic"] >= 1 and out["xN"] == pytest.approx(1.0, abs=1e-9)
    if scenario == "unstable":  # from states far off, through the restoration
        assert out["restorations"] >= 1


@pytest.mark.parametrize("x0_hot", [0.3, 1.5])
def test_auto_hessian_is_gauss_newton_in_a_hot_solves_first_iterations(
        sqp_program: Path, x0_hot: float) -> None:
    """options.hessian 2: a cold solve takes the exact Hessian throughout; a hot one (the last
    solution kept, x_0 moved) the Gauss-Newton one for its first iteration and the exact
    one after, and reaches the optimum from the new x_0 (CasADi and ipopt's)."""
    result = subprocess.run([str(sqp_program), f"auto_{x0_hot}"], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0 and "runtime error" not in result.stderr, result.stderr
    lines = {}
    for line in result.stdout.splitlines():
        words = line.split()
        lines[words[0]] = {words[i]: float(words[i + 1]) for i in range(1, len(words), 2)}
    cold, hot, stages = lines["cold"], lines["hot"], 21
    assert cold["status"] == 0 and cold["gn"] == 0
    assert cold["exact"] == cold["iterations"] * stages
    assert hot["status"] == 0 and hot["iterations"] >= 1
    gn_iterations = min(hot["iterations"], 1)
    assert hot["gn"] == gn_iterations * stages
    assert hot["exact"] == (hot["iterations"] - gn_iterations) * stages
    assert hot["objective"] == pytest.approx(toy_optimum(x0=x0_hot), rel=1e-8)
    if x0_hot == 1.5:  # far enough that one Gauss-Newton iteration does not converge
        assert hot["exact"] > 0


def test_a_hot_solve_keeps_the_linearizations_nothing_changed(sqp_program: Path) -> None:
    """A stage's derivatives are evaluated again only where its point or a parameter it
    reads changed; what the solves reach is the optimum all the same (CasADi's)."""
    result = subprocess.run([str(sqp_program), "kept"], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0 and "runtime error" not in result.stderr, result.stderr
    lines = {}
    for line in result.stdout.splitlines():
        words = line.split()
        lines[words[0]] = {words[i]: float(words[i + 1]) for i in range(1, len(words), 2)}
    stages = 21
    for name in lines:
        assert lines[name]["status"] == 0, (name, lines[name])
    cold, same, unread, read, moved = (lines[n] for n in ("cold", "same", "unread", "read",
                                                           "moved"))
    # (within a solve too, a stage whose step was zero keeps its own: x_0 and a u at its
    # bound, so at most one evaluation per stage and linearization)
    assert stages < cold["lin"] <= (cold["iterations"] + 1) * stages
    assert same["iterations"] == 0 and same["lin"] == 0
    assert unread["iterations"] == 0 and unread["lin"] == 0
    assert read["iterations"] >= 1 and stages <= read["lin"] <= (read["iterations"] + 1) * stages
    assert moved["iterations"] >= 1 and moved["lin"] <= 1 + moved["iterations"] * stages
    assert cold["objective"] == pytest.approx(toy_optimum(), rel=1e-8)
    assert same["objective"] == cold["objective"] == unread["objective"]
    assert read["objective"] == pytest.approx(toy_optimum(xr=1.2), rel=1e-8)
    assert moved["objective"] == pytest.approx(toy_optimum(xr=1.2, x0=0.1), rel=1e-8)


@pytest.mark.parametrize("scenario", ["unstable_max_iter_0", "max_iter_1", "runaway"])
def test_a_solve_ends_with_all_its_residuals(sqp_program: Path, scenario: str) -> None:
    """The residual test stops at the first stage past the primal tolerance (a hot solve's
    start, x_current moved), but a solve's stats end whole: the same as where every residual
    is computed each time (print_level 1), finite, and not converged. unstable_max_iter_0
    stops at its start, whose dynamics' gaps are large."""
    lazy, whole = run_sqp(sqp_program, scenario), run_sqp(sqp_program, scenario, 1)
    assert lazy["status"] != 0 and lazy["primal"] > 1e-6
    for key in ("primal", "dual", "comp", "objective"):
        assert lazy[key] == whole[key], key
        assert np.isfinite(lazy[key]), key


@pytest.mark.parametrize("scenario, status", [
    ("max_iter_0", 1), ("max_iter_1", 1), ("max_time", 6), ("nan", 2), ("line_search", 5),
    ("infeasible", 4), ("runaway", 4),
])
def test_every_way_the_sqp_stops_early_is_its_own_status(sqp_program: Path, scenario: str,
                                                         status: int) -> None:
    """Never 0: an iteration or time limit, a NaN, a step the objective refuses at a feasible
    point; and 'infeasible' (4) only after a restoration ended at a point it could not make
    feasible (x_N = 5 with |u| <= 0.1; an unstable state that runs away from |u| <= 2)."""
    out = run_sqp(sqp_program, scenario)
    assert out["status"] == status, out
    if status == 4:
        assert out["restorations"] >= 1
