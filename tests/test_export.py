"""Stage: C export. Every generable example is built, compiled with strict flags, run, and its
numbers agree with the Python solve; memory, dependencies and the C API are checked for real."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from c_programs import C_TESTS, STRICT, loop_program, parse_loop, program_for, sh

from impactc.export.build import BOARD_FILES, BOARDS, build
from impactc.simulate.closed_loop import closed_loop
from impactc.solve.solver import Solver

from conftest import GENERABLE, nlp_of, run_cli, run_process

pytestmark = [pytest.mark.c,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]


@pytest.mark.parametrize("name", sorted(GENERABLE))
def test_c_solution_equals_impactc_solve(name: str, exported: dict[str, Path]) -> None:
    folder = exported[name]
    c = parse_loop(sh([str(loop_program(folder, name)), "1"], folder))
    nlp = nlp_of(name)
    py = Solver(nlp).solve()
    assert py.success and c["status"] == [0]
    assert c["iterations"][0] == py.iterations
    np.testing.assert_allclose(c["objective"][0], py.objective, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(c["u"][0], py.U[:, 0], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.reshape(c["x_opt"], py.X.shape, order="F"), py.X, rtol=1e-8,
                               atol=1e-8)
    np.testing.assert_allclose(c["T"][0], py.T, rtol=1e-10)


@pytest.mark.parametrize("name", ["motor", "cart_pendulum"])
def test_closed_loop_c_and_python_bindings_equal_casadi(name: str, exported: dict[str, Path],
                                                        tmp_path: Path) -> None:
    folder, steps = exported[name], 100
    nlp = nlp_of(name)
    x0 = nlp.problem.parameter(nlp.problem.x_current).values[0]
    reference = closed_loop(nlp, x0, steps)
    c = parse_loop(sh([str(loop_program(folder, name)), str(steps)], folder))
    np.testing.assert_allclose(np.array(c["u"]).T, reference.U, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.array(c["x"]).T, reference.X[:, 1:], rtol=1e-8, atol=1e-8)
    script = (f"import sys, numpy as np; sys.path.insert(0, {str(folder)!r})\n"
              f"from {name} import *\n"
              f"m = {''.join(p.title() for p in name.split('_'))}()\n"
              f"x = np.array({list(map(float, x0))})\nX, U = [], []\n"
              f"for _ in range({steps}):\n"
              "    m.set('x_current', x)\n    assert m.solve() == 0\n"
              "    u = m.get('u_opt', stage=0)\n    x = m.simulate(x, u)\n"
              "    X.append(x); U.append(u)\n"
              "np.save(sys.argv[1], np.hstack([np.array(U), np.array(X)]))\n")
    out = tmp_path / "loop.npy"
    sh([sys.executable, "-c", script, str(out)], folder)
    data = np.load(out)
    nu = nlp.problem.model.nu
    np.testing.assert_allclose(data[:, :nu].T, reference.U, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(data[:, nu:].T, reference.X[:, 1:], rtol=1e-8, atol=1e-8)


def test_no_heap_use_while_solving(exported: dict[str, Path]) -> None:
    folder = exported["motor"]
    wrap = [f"-Wl,--wrap={f}" for f in ("malloc", "calloc", "realloc", "free")]
    out = sh([str(program_for(folder, "motor", "malloc_count.c", *wrap))], folder)
    assert "allocations in initialize: 1" in out  # the one calloc of the controller
    assert "allocations during 100 closed-loop steps: 0" in out
    assert "failed solves: 0" in out


def test_static_memory_build_allocates_nothing(exported: dict[str, Path], tmp_path: Path) -> None:
    folder = exported["motor"]
    shutil.copytree(folder, tmp_path / "motor")
    work = tmp_path / "motor"
    sh(["make", "clean"], work)
    sh(["make", "CFLAGS=-O2 -DMOTOR_STATIC_MEMORY"], work)
    wrap = [f"-Wl,--wrap={f}" for f in ("malloc", "calloc", "realloc", "free")]
    sh(["cc", *STRICT, "-O2", "-DMOTOR_STATIC_MEMORY", f"-I{work}", "-o", "mc",
        str(C_TESTS / "malloc_count.c"), "libmotor.a", "-lm", *wrap], work)
    out = sh(["./mc"], work)
    assert "allocations in initialize: 0" in out
    assert "allocations during 100 closed-loop steps: 0" in out


def test_c_api_contract(exported: dict[str, Path]) -> None:
    folder = exported["motor"]
    exe = program_for(folder, "motor", "api_checks.c")
    result = subprocess.run([str(exe)], cwd=folder, capture_output=True, text=True, timeout=60)
    assert "FAIL" not in result.stdout, result.stdout
    assert result.returncode == 0 and "0 failures" in result.stdout
    assert result.stdout.count("ok ") >= 40


def test_own_c_compiles_strictly_and_as_cpp(exported: dict[str, Path]) -> None:
    if shutil.which("c++") is None:
        pytest.skip("no C++ compiler")
    folder = exported["cart_pendulum_dae"]
    for source in ("cart_pendulum_dae.c", "hello_world_cart_pendulum_dae.c"):
        sh(["cc", *STRICT, "-O2", "-fsyntax-only", source], folder)
        sh(["c++", "-x", "c++", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fsyntax-only",
            source], folder)


# the folders of either backend: the sqpmethod export (one translation unit) and impactc_sqp's
# (the runtime's QP and SQP in units of their own, whose shared functions carry the prefix);
# a solution's tolerance against the reference solve
BACKENDS = [pytest.param("exported", 1e-9, id="sqpmethod"),
            pytest.param("sqp_folders", 1e-6, id="impactc_sqp")]


@pytest.mark.parametrize("folders, tolerance", BACKENDS)
def test_two_controllers_in_one_program(folders: str, tolerance: float, tmp_path: Path,
                                        request: pytest.FixtureRequest) -> None:
    exported = request.getfixturevalue(folders)
    motor, pendulum = exported["motor"], exported["pendulum"]
    exe = tmp_path / "two"
    sh(["cc", *STRICT, "-O2", f"-I{motor}", f"-I{pendulum}", "-o", str(exe),
        str(C_TESTS / "two_controllers.c"), str(motor / "libmotor.a"),
        str(pendulum / "libpendulum.a"), "-lm"], tmp_path)
    out = sh([str(exe)], tmp_path)
    values = dict(line.rsplit(" ", 1) for line in out.splitlines())
    nlp = nlp_of("motor")
    p = nlp.parameter_vector({"x_meas": [0.1, 0]})
    assert float(values["motor a u0"]) == pytest.approx(Solver(nlp).solve(p).U[0, 0],
                                                        abs=tolerance)
    assert float(values["motor b u0"]) == pytest.approx(Solver(nlp).solve().U[0, 0],
                                                        abs=tolerance)
    assert float(values["pendulum pos0"]) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize("name, folders", [("motor", "exported"),
                                           ("cart_pendulum_dae", "exported"),
                                           ("cart_pendulum", "sqp_folders")])
def test_exported_symbols_all_carry_the_prefix(name: str, folders: str,
                                               request: pytest.FixtureRequest) -> None:
    out = sh(["nm", "-g", "--defined-only", f"lib{name}.a"],
             request.getfixturevalue(folders)[name])
    symbols = [line.split()[-1] for line in out.splitlines() if re.match(r"^[0-9a-f]+ [A-Z] ",
                                                                         line)]
    assert symbols and all(s.startswith(f"{name}_") for s in symbols), \
        [s for s in symbols if not s.startswith(f"{name}_")]
    if folders == "sqp_folders":  # what one runtime unit calls in another, under the prefix
        assert f"{name}_ic_qp_solve" in symbols and f"{name}_solve" in symbols


def test_self_contained_libm_only(exported: dict[str, Path]) -> None:
    folder = exported["cart_pendulum"]
    makefile = (folder / "Makefile").read_text()
    assert "LDLIBS = -lm\n" in makefile and "/" not in makefile.split("LDLIBS = ")[1].split()[0]
    out = sh(["ldd", "libcart_pendulum.so"], folder) + sh(["ldd", "hello_world_cart_pendulum"],
                                                           folder)
    libraries = {line.split()[0] for line in out.splitlines() if line.strip()}
    allowed = re.compile(r"^(linux-vdso\.so\.1|libc\.so\.6|libm\.so\.6|/lib.*ld-linux.*|"
                         r"libcart_pendulum\.so:|hello_world_cart_pendulum:)$")
    assert all(allowed.match(lib) for lib in libraries), libraries
    assert "casadi" not in out


def test_folder_builds_with_cmake_after_a_move(sqp_folders, tmp_path: Path) -> None:
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    moved = tmp_path / "elsewhere" / "motor"
    shutil.copytree(sqp_folders["motor"], moved)
    for artifact in moved.glob("*.o"):
        artifact.unlink()
    sh(["cmake", "-S", ".", "-B", "cmake-build"], moved)
    sh(["cmake", "--build", "cmake-build", "-j2"], moved)
    out = sh(["./cmake-build/hello_world_motor"], moved)
    assert "step  9: status 0" in out


def test_the_makefiles_own_flags_build_under_strict_warnings(builds, tmp_path: Path) -> None:
    """The tests build at -O1 (CFLAGS, see conftest); the Makefile's default is -O2, whose
    flow analysis warns of more: the impactc_sqp folder builds there too, -Werror."""
    folder = tmp_path / "motor"
    shutil.copytree(builds.of("motor", "impactc_sqp-motor-default-flags", solver="impactc_sqp"),
                    folder)
    sh(["make", "clean"], folder)
    environment = {k: v for k, v in os.environ.items() if k not in ("CFLAGS", "GENERATED_OPT")}
    result = subprocess.run(["make", "-j2"], cwd=folder, capture_output=True, text=True,
                            env=environment, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert " -O2 " in result.stdout and "-Werror" in result.stdout


def test_generated_files_are_marked_and_have_no_leftover_tags(exported: dict[str, Path]) -> None:
    folder = exported["motor"]
    for path in folder.iterdir():
        if path.suffix in (".c", ".h", ".py", ".md", ".txt") or path.name == "Makefile":
            text = path.read_text()
            if path.name.startswith("motor_casadi"):
                assert "automatically generated by CasADi" in text
                continue
            if path.name in BOARD_FILES:  # copied as they are, and the same
                assert text == (BOARDS / path.name).read_text()
                continue
            assert "generated by impactc" in text.splitlines()[0], path
            assert "do not edit" in text.splitlines()[0], path
            assert "{{" not in text and "{%" not in text, path
            assert not re.search(r"20\d\d-\d\d-\d\d", text), path


def test_build_twice_gives_byte_identical_sources(tmp_path: Path) -> None:
    nlp = nlp_of("motor")
    a = build(nlp, tmp_path / "a", "motor.yaml", compile_and_run=False).directory
    b = build(nlp_of("motor"), tmp_path / "b", "motor.yaml", compile_and_run=False).directory
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n


def test_failed_build_leaves_the_earlier_output(tmp_path: Path) -> None:
    out = tmp_path / "motor"
    first = run_cli("build", "problems/motor.yaml", "-o", str(out), "--no-compile")
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    result = run_process("build", "problems/motor.yaml", "-o", str(out),
                         env={"CC": "/nonexistent/cc"})
    assert result.returncode == 2 and "no C compiler: '/nonexistent/cc'" in result.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["motor"]  # no staging folder left


def test_build_exports_impactc_sqp_for_a_solver_that_cannot_be_exported(tmp_path: Path) -> None:
    out = tmp_path / "min_time"
    result = run_cli("build", "problems/min_time.yaml", "--no-compile", "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert "note: the solver 'ipopt' cannot be exported as self-contained C: exporting " \
        "impactc_sqp" in result.stderr
    assert '"name": "impactc_sqp"' in (out / "manifest.json").read_text()
    qp = run_cli("build", "problems/motor.yaml", "--qpsol", "osqp", "--no-compile", "-o",
                 str(tmp_path / "osqp"))
    assert qp.returncode == 1 and "the QP solver 'osqp' cannot be exported" in qp.stderr
    assert not (tmp_path / "osqp").exists()


def test_build_command_prints_files_time_memory(tmp_path: Path) -> None:
    result = run_cli("build", "problems/motor.yaml", "-o", str(tmp_path / "m"))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    for fragment in ("motor_casadi.c", "libmotor.so", "generated in", "compiled in",
                     "static memory of one controller:", "self-contained: yes",
                     "hello world (c):", "hello world (python):"):
        assert fragment in out
    manifest = (tmp_path / "m" / "manifest.json").read_text()
    assert '"self_contained": true' in manifest and '"source_sha256"' in manifest


def test_registry_codegen_flags_are_what_casadi_generates(tmp_path: Path) -> None:
    """For each QP solver inside sqpmethod: does CasADi's generated C compile on its own?"""
    import casadi as ca

    from impactc.registries import QPSOLS
    x = ca.SX.sym("x", 2)
    problem = {"x": x, "f": ca.sumsqr(x - 1), "g": x[0] + x[1]}
    for name, info in QPSOLS.items():
        solver = ca.nlpsol(f"s_{name}", "sqpmethod", problem, {
            "qpsol": name, "qpsol_options": info.options, "print_header": False,
            "print_iteration": False, "print_time": False})
        generator = ca.CodeGenerator(f"{name}.c", {"verbose": False})
        generator.add(solver)
        generator.generate(str(tmp_path) + "/")
        compiled = subprocess.run(["cc", "-std=c99", "-c", f"{name}.c", "-o", f"{name}.o"],
                                  cwd=tmp_path, capture_output=True, text=True)
        assert (compiled.returncode == 0) == info.codegen, (name, compiled.stderr[:300])


def test_smoke_run_judges_the_library_not_the_loop(tmp_path: Path) -> None:
    """The race car's qrqp export (N 30) solves its first step and fails at step 1 of the
    hello world's loop: the build succeeds and says so. min_time has no x_current: one
    solve."""
    result = run_cli("build", "problems/race_car.yaml", "--solver", "sqpmethod", "--qpsol",
                     "qrqp", "--N", "30", "-o", str(tmp_path / "race_car"))
    assert result.returncode == 0, result.stderr
    assert "closed loop did not solve step 1" in result.stderr
    assert "step  0: status 0" in result.stdout
    once = run_cli("build", "problems/min_time.yaml", "--solver", "sqpmethod", "-o",
                   str(tmp_path / "min_time"))
    assert once.returncode == 0, once.stderr
    assert "step  0: status 0" in once.stdout and "step  1:" not in once.stdout


def test_large_generated_functions_go_to_two_files_compiled_side_by_side(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Above SPLIT_ABOVE instructions the generated functions go to two files (the chain's
    compile in 30 s and 13 s side by side instead of 39 s in one): the motor made to split
    builds with make and with cmake, every function in one file of the two, and solves in
    the smoke run as its one-file build does."""
    from impactc.export import codegen
    x = ca.SX.sym("x")
    functions = {"a": ca.Function("a", [x], [x * x]),
                 "b": ca.Function("b", [x], [ca.sin(x) * ca.cos(x) * x]),
                 "c": ca.Function("c", [x], [x + 1])}
    assert codegen.parts(functions) == [["a", "b", "c"]]  # small: one file
    one = build(nlp_of("motor", solver="impactc_sqp"), tmp_path / "one", "motor.yaml")
    monkeypatch.setattr(codegen, "SPLIT_ABOVE", 0)
    halves = codegen.parts(functions)
    assert sorted(sum(halves, [])) == ["a", "b", "c"] and halves[0] == ["b"]  # largest alone
    two = build(nlp_of("motor", solver="impactc_sqp"), tmp_path / "two", "motor.yaml")
    folder = two.directory
    assert codegen.generated_stems("motor", folder) == ["motor_casadi", "motor_casadi_1"]
    texts = [(folder / f"{stem}.c").read_text() for stem in ("motor_casadi", "motor_casadi_1")]
    for role in ("eval_0", "jac_0", "hess_0", "bounds_0", "simulate"):
        defined = [f"int motor_cg_{role}(const" in text for text in texts]
        assert defined.count(True) == 1, role
    assert "GENERATED_OBJECTS = motor_casadi.o motor_casadi_1.o" in \
        (folder / "Makefile").read_text()
    assert '#include "motor_casadi_1.h"' in (folder / "motor.c").read_text()
    assert "motor_casadi_1.c" in (folder / "CMakeLists.txt").read_text()
    assert "motor_casadi_1.o" in (folder / "manifest.json").read_text()
    # the same numbers (the times differ)
    assert _without_times(two.hello_world["c"]) == _without_times(one.hello_world["c"])
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: the two files were built with make only")
    sh(["cmake", "-S", ".", "-B", "cmake-build"], folder)
    sh(["cmake", "--build", "cmake-build", "-j2"], folder)
    assert "step  9: status 0" in sh(["./cmake-build/hello_world_motor"], folder)


def _without_times(text: str) -> str:
    return re.sub(r"\s+\d+\.\d+ us", "", text)
