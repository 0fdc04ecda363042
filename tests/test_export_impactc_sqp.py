"""Stage: C export with impactc_sqp, impactc's own SQP. The exported folders are built, run and
compared with independent answers: the CasADi closed loop, the Python bindings, ipopt's
optimum; heap use, sanitizers, the C API contract and the RTI phases are checked for real.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from c_programs import (
    C_TESTS,
    SANITIZE,
    STRICT,
    beside,
    compile_library,
    is_generated,
    library_sources,
    loop_program,
    parse_loop,
    program_for,
    sh,
)

from impactc.export.backends.impactc_sqp import class_functions, functions
from impactc.export.build import build
from impactc.frontend.overrides import Overrides
from impactc.frontend.problem import SolverConfig
from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import closed_loop
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli

pytestmark = [pytest.mark.c,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]

# the problems the qrqp export fails on (max_iter, another local optimum, a stall), and two
# of the originals; rti: the motor in real-time iterations; tight: to ipopt's tolerance; gn:
# the Gauss-Newton Hessian throughout
TIGHT = {"options": {"tol_stationarity": 1e-10, "tol_feasibility": 1e-10,
                     "tol_complementarity": 1e-10, "qp_tol": 1e-12}}
BUILDS = {"motor": {}, "cart_pendulum": {}, "cart_pendulum_mpc": {}, "obstacle": {},
          "swingup": {}, "race_car": {}, "motor_rti": {"options": {"rti": True}},
          "motor_tight": TIGHT, "cart_pendulum_tight": TIGHT,
          "cart_pendulum_gn": {"options": {"hessian": "gauss_newton"}}}


def problem_of(name: str) -> str:
    return name.removesuffix("_rti").removesuffix("_tight").removesuffix("_gn")


def nlp_for(name: str, **extra):
    problem = problem_of(name)
    options = BUILDS.get(name, {}).get("options", {})
    return compile_nlp(ROOT / "problems" / f"{problem}.yaml",
                       Overrides(solver="impactc_sqp", solver_options=options, **extra))


class Folders(dict):
    """The BUILDS, each exported when a test first asks for it (once per session)."""

    def __init__(self, builds):
        super().__init__()
        self.builds = builds

    def __missing__(self, name: str) -> Path:
        problem = problem_of(name)
        if name == problem:  # the file as it is: the build other modules share
            folder = self.builds.of(name, f"impactc_sqp-{name}", solver="impactc_sqp")
        else:
            folder = self.builds.folder(f"impactc_sqp-{name}", lambda out: build(
                nlp_for(name), out, f"{problem}.yaml"))
        self[name] = folder
        return folder


@pytest.fixture(scope="session")
def folders(builds) -> Folders:
    return Folders(builds)


def test_build_exports_the_problems_qrqp_fails_on(folders: dict[str, Path]) -> None:
    for name in ("cart_pendulum_mpc", "obstacle", "swingup", "race_car"):
        manifest = (folders[name] / "manifest.json").read_text()
        assert '"name": "impactc_sqp"' in manifest
        assert "step  9: status 0" in sh([str(folders[name] / f"hello_world_{name}")],
                                         folders[name])


@pytest.mark.parametrize("name", ["cart_pendulum_mpc", "obstacle", "swingup", "race_car"])
def test_first_solve_in_c_is_ipopts_optimum(name: str, folders: dict[str, Path]) -> None:
    """The exported C from the file's guess against ipopt on the same transcription."""
    c = parse_loop(sh([str(loop_program(folders[name], name)), "1"], folders[name]))
    assert c["status"] == [0]
    reference = Solver(nlp_for(name), SolverConfig("ipopt")).solve()
    assert reference.success
    assert c["objective"][0] == pytest.approx(reference.objective, rel=1e-6, abs=1e-8)
    np.testing.assert_allclose(np.reshape(c["x_opt"], reference.X.shape, order="F"),
                               reference.X, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", ["motor", "cart_pendulum"])
def test_closed_loop_equals_the_casadi_loop(name: str, folders: dict[str, Path]) -> None:
    """C, and the Python bindings over the same C, against a CasADi loop with ipopt, both
    tight. (Not against sqpmethod + qrqp: its warm-started loop on the cart pendulum passes
    a 1e-6 residual test 3e-5 away from the optimum ipopt and impactc_sqp agree on.)"""
    folder, steps = folders[f"{name}_tight"], 60
    # the pendulum's feedback gains amplify a state's difference: ipopt to 1e-12
    reference_nlp = compile_nlp(ROOT / "problems" / f"{name}.yaml", Overrides(
        solver="ipopt", solver_options={"ipopt": {"tol": 1e-12}}))
    x0 = reference_nlp.problem.parameter(reference_nlp.problem.x_current).values[0]
    reference = closed_loop(reference_nlp, x0, steps)
    c = parse_loop(sh([str(loop_program(folder, name)), str(steps)], folder))
    assert set(c["status"]) == {0}
    np.testing.assert_allclose(np.array(c["u"]).T, reference.U, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(np.array(c["x"]).T, reference.X[:, 1:], rtol=1e-7, atol=1e-8)
    python = closed_loop(nlp_for(f"{name}_tight"), x0, steps)  # the bindings' path
    np.testing.assert_allclose(python.U, np.array(c["u"]).T, rtol=1e-12, atol=1e-12)


def test_rti_on_a_linear_quadratic_problem_is_the_exact_solve(folders: dict[str, Path]) -> None:
    """The motor is linear with a quadratic cost: one QP is the NLP, so real-time iterations
    (prepare, then feedback after the measurement) give the converged loop."""
    folder, steps = folders["motor_rti"], 40
    exact = parse_loop(sh([str(loop_program(folders["motor"], "motor")), str(steps)],
                          folders["motor"]))
    rti = parse_loop(sh([str(loop_program(folder, "motor")), str(steps)], folder))
    assert set(rti["status"]) <= {0, 7}  # IMPACT_RTI_STEP: one step, not a claim of convergence
    np.testing.assert_allclose(rti["u"], exact["u"], rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("name, nx", [("motor", 2), ("cart_pendulum", 4), ("race_car", 4)])
def test_the_runtime_is_compiled_for_the_problems_number_of_states(
        name: str, nx: int, folders: dict[str, Path]) -> None:
    """Every stage of these has the same number of states: the solver compiles the runtime
    for it (its loops over the states of known length), so that the tests against ipopt and
    CasADi above hold for the runtime sized at compile time; tests/test_runtime.py holds it
    with sizes at run time."""
    assert f"#define IC_FIXED_NX {nx}\n" in (folders[name] / f"{name}.c").read_text()


@pytest.mark.sanitize
@pytest.mark.parametrize("name", ["cart_pendulum", "cart_pendulum_gn"])
def test_the_kept_gauss_newton_hessian_is_the_functions_where_it_was_made(
        name: str, folders: dict[str, Path]) -> None:
    """The cart pendulum's jac gives the Gauss-Newton Hessian too, which the glue keeps: the
    SQP's Gauss-Newton Hessian (hessian_gn with auto, hessian with gauss_newton) is then the
    generated Hessian function's at the kept point, and where x, u or an entry it reads
    differ (tests/c/kept_gauss_newton.c, under the sanitizers)."""
    folder = folders[name]
    exe = beside(folder, "kept_gauss_newton")
    sh(["cc", *STRICT, *SANITIZE, "-DPREFIX=cart_pendulum", '-DSOURCE="cart_pendulum.c"',
        f"-I{folder}", "-o", str(exe), str(C_TESTS / "kept_gauss_newton.c"),
        *[str(folder / f"{Path(s).stem}.o") for s in library_sources(folder)
          if s != "cart_pendulum.c"], "-lm"], folder)
    assert sh([str(exe)], folder) == "ok\n"


@pytest.mark.parametrize("name, kept", [("motor", False), ("cart_pendulum", True),
                                        ("chain", True)])
def test_the_jacobians_give_the_gauss_newton_hessian_where_that_saves(name: str,
                                                                      kept: bool) -> None:
    """In one function with the Jacobians where that saves GN_SAVING instructions a call (the
    chain's and the cart pendulum's integrators), apart where it does not (the motor's): its
    Hessian the Gauss-Newton function's at sigma 1, its Jacobians the plain ones'."""
    nlp = nlp_for(name)
    c = nlp.stages.classes[nlp.stages.class_of[1]]
    functions, plain = class_functions(c, "auto"), class_functions(c, "exact")
    jac = functions["jac"]
    assert (jac.n_out() == 12) is kept
    rng = np.random.default_rng(3)
    point = [rng.uniform(0.2, 0.8, jac.size1_in(i)) for i in range(3)]
    for got, want in zip(jac(*point), plain["jac"](*point), strict=False):
        np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-12, atol=1e-12)
    if kept:
        gn = functions["hess_gn"](*point, np.zeros(c.nx_next), np.zeros(c.ng), 1.0)
        for got, want in zip(jac(*point)[9:], gn, strict=True):
            np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name, own", [("motor", True), ("cart_pendulum", False),
                                       ("chain", False)])
def test_a_gauss_newton_hessian_that_the_jacobians_give_is_not_generated_again(
        name: str, own: bool) -> None:
    """With `hessian: auto`, a class whose jac function gives the Gauss-Newton Hessian has no
    Gauss-Newton function of its own (hess_gn -1: the glue calls jac for it where the kept one
    is not at the point, tests/c/kept_gauss_newton.c); the motor's jac gives none, and keeps
    its own. Every generated Hessian is one a class uses."""
    import impactc.export.backends.impactc_sqp as backend
    nlp = nlp_for(name)
    (distinct,), uses = backend._distinct(nlp.stages, "auto")
    middle = uses[nlp.stages.class_of[1]]
    assert (middle["hess_gn"] >= 0) is own
    used = {u["hess"] for u in uses} | {u["hess_gn"] for u in uses if u["hess_gn"] >= 0}
    assert used == set(range(len(distinct["hess"])))


def test_classes_that_differ_in_their_bounds_alone_share_their_derivatives(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The chain's first and middle stages differ in their bounds alone (x_current, the
    wall's include_first): their derivatives are built once and shared, each keeps its own
    bounds; the last stage's are its own."""
    import impactc.export.backends.impactc_sqp as backend
    built = []
    monkeypatch.setattr(backend, "class_functions",
                        lambda c, mode: built.append(c.name) or class_functions(c, mode))
    nlp = nlp_for("chain")
    (distinct,), uses = backend._distinct(nlp.stages, "auto")
    first, middle, last = uses
    assert built == ["first", "last"]
    assert {k: first[k] for k in ("eval", "jac", "hess", "hess_gn")} == \
        {k: middle[k] for k in ("eval", "jac", "hess", "hess_gn")}
    assert len({first["bounds"], middle["bounds"], last["bounds"]}) == 3
    assert last["jac"] != first["jac"]
    lbx = [np.array(distinct["bounds"][u["bounds"]](nlp.stages.classes[0].bounds.size1_in(0)
                                                      * [0.5])[0]).ravel() for u in uses[:2]]
    assert not np.array_equal(lbx[0], lbx[1])  # x_current fixes the first stage's alone


def test_no_heap_use_while_solving(folders: dict[str, Path]) -> None:
    folder = folders["motor"]
    wrap = [f"-Wl,--wrap={f}" for f in ("malloc", "calloc", "realloc", "free")]
    out = sh([str(program_for(folder, "motor", "malloc_count.c", *wrap))], folder)
    assert "allocations in initialize: 1" in out
    assert "allocations during 100 closed-loop steps: 0" in out
    assert "failed solves: 0" in out


@pytest.mark.sanitize
@pytest.mark.parametrize("name", ["motor", "cart_pendulum_mpc", "obstacle"])
def test_clean_under_address_and_undefined_behaviour_sanitizers(name: str,
                                                                folders: dict[str, Path],
                                                                tmp_path: Path) -> None:
    folder = folders[name]
    exe = tmp_path / "loop_sanitized"
    flags = SANITIZE
    objects = compile_library(folder, tmp_path, flags)
    sh(["cc", *STRICT, *flags, f"-DPREFIX={name}", f'-DHEADER="{name}.h"', f"-I{folder}", "-o",
        str(exe), str(C_TESTS / "run_loop.c"), *objects, "-lm"], folder)
    result = subprocess.run([str(exe), "20"], cwd=folder, capture_output=True, text=True,
                            timeout=600, env={"ASAN_OPTIONS": "detect_leaks=1"})
    assert result.returncode == 0, result.stderr[-3000:]
    assert "runtime error" not in result.stderr and "Sanitizer" not in result.stderr
    assert set(parse_loop(result.stdout)["status"]) == {0}


def test_c_api_contract(folders: dict[str, Path]) -> None:
    folder = folders["motor"]
    exe = program_for(folder, "motor", "api_checks.c")
    result = subprocess.run([str(exe)], cwd=folder, capture_output=True, text=True, timeout=60)
    assert "FAIL" not in result.stdout, result.stdout
    assert result.returncode == 0 and "0 failures" in result.stdout


def test_own_c_compiles_strictly_and_as_cpp(folders: dict[str, Path]) -> None:
    if shutil.which("c++") is None:
        pytest.skip("no C++ compiler")
    folder = folders["obstacle"]
    own = [s for s in library_sources(folder) if not is_generated(s)]
    assert own == ["obstacle.c", "obstacle_qp.c", "obstacle_sqp.c"]
    for source in (*own, "hello_world_obstacle.c"):
        sh(["cc", *STRICT, "-O2", "-fsyntax-only", source], folder)
        sh(["c++", "-x", "c++", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fsyntax-only",
            source], folder)


def test_generated_code_does_not_grow_with_the_horizon(tmp_path: Path) -> None:
    """Per-stage functions, generated once: N 200 has the C of N 20, and its memory grows
    linearly."""
    sizes, memory = {}, {}
    for N in (20, 200):
        report = build(nlp_for("motor", N=N), tmp_path / f"motor{N}", "motor.yaml",
                       compile_and_run=True, smoke=False)
        sizes[N] = (report.directory / "motor_casadi.c").stat().st_size
        memory[N] = report.static_memory
    assert abs(sizes[200] - sizes[20]) < 0.001 * sizes[20]  # h = T/N's digits only
    assert memory[200] < 11 * memory[20]


def test_solve_command_runs_the_compiled_c(tmp_path: Path) -> None:
    result = run_cli("solve", "problems/obstacle.yaml", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["solver"] == "impactc_sqp" and data["status"] == "solved"


def test_bindings_refuse_what_would_misread_memory(folders: dict[str, Path]) -> None:
    """Short arrays, a stage beyond C's int, a NUL inside a name: errors, not reads."""
    folder = folders["motor"]
    script = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "from motor import Motor\n"
        "m = Motor()\n"
        "for call in (lambda: m.simulate([0.0], [1.0]), lambda: m.simulate([0, 0], []),\n"
        "             lambda: m.get('u_opt', stage=2**40), lambda: m.get('u_opt', stage=51),\n"
        "             lambda: m.get('u_opt', stage=True), lambda: m.set('x_current\\0x', [0, 0]),\n"
        "             lambda: m.set('x_current', [0, 0, 0])):\n"
        "    try:\n"
        "        call()\n"
        "        print('accepted')\n"
        "    except ValueError as err:\n"
        "        print('refused', err)\n")
    out = sh([sys.executable, "-c", script, str(folder)], folder)
    assert out.count("refused") == 7 and "accepted" not in out, out


def test_compiled_folder_of_another_problem_is_refused(folders: dict[str, Path]) -> None:
    result = run_cli("simulate", "problems/motor.yaml", "--N", "20", "--steps", "2",
                     "--compiled", str(folders["motor"]))
    assert result.returncode == 2 and "built from another problem" in result.stderr
    ok = run_cli("simulate", "problems/motor.yaml", "--solver", "impactc_sqp", "--steps", "2",
                 "--compiled", str(folders["motor"]))
    assert ok.returncode == 0, ok.stderr



@pytest.mark.parametrize("problem, sparse", [("motor", set()),
                                             ("cart_pendulum", {("hess_1", "Hxx")})])
def test_derivative_outputs_half_full_or_more_are_written_whole(problem: str,
                                                                sparse: set) -> None:
    """The stage functions' outputs with half their entries or more structurally nonzero are
    dense, so that the C writes them in place (the motor's every output); a mostly empty one
    keeps its sparsity and the glue scatters its nonzeros (the cart pendulum's terminal Hxx,
    4 of 16). The closed loops' numbers are the references' (the tests above)."""
    nlp = compile_nlp(ROOT / "problems" / f"{problem}.yaml")
    kept = set()
    for role, f in functions(nlp).items():
        for o in range(f.n_out()):
            sp = f.sparsity_out(o)
            if not sp.is_dense():
                assert 2 * sp.nnz() < sp.numel(), (role, f.name_out(o))
                kept.add((role, f.name_out(o)))
    assert kept == sparse
