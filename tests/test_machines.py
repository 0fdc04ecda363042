"""Stage: where controllers run. Single precision through the runtime, the API and CasADi's
code; the clock; cross builds for ARM Linux and two Cortex-M boards, run under QEMU and
checked against the native build; what the single-precision Cortex-M4F library links to."""

from __future__ import annotations

import ctypes
import importlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from impactc.export.machines import instructions, worst_stack
from impactc.registries import MACHINES

from conftest import ROOT, run_cli

STEP = re.compile(r"step\s+(\d+): status (-?\d+), (\d+) iterations,\s+[0-9.]+ us, (.*)$")


def steps(output: str) -> list[tuple[str, ...]]:
    """A hello world's steps without their times: (step, status, iterations, the rest)."""
    return [m.groups() for m in map(STEP.search, output.splitlines()) if m]


def hello_world(folder: Path, name: str, machine: str = "native") -> str:
    program = [str(folder / f"hello_world_{name}")]
    info = MACHINES[machine]
    if machine != "native":
        prefix = [*info.qemu, *(("-nographic", "-semihosting", "-icount", "shift=0", "-kernel")
                                if info.bare_metal else ())]
        program = prefix + program
    result = subprocess.run(program, cwd=folder, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def needs(*tools: str) -> None:
    from conftest import require_tool
    for tool in tools:
        require_tool(tool)


# -- without a compiler ------------------------------------------------------------------------

def test_the_worst_stack_follows_the_call_graph_through_the_function_pointers(
        tmp_path: Path) -> None:
    (tmp_path / "a.ci").write_text("\n".join([
        'graph: { title: "a.c"',
        'node: { title: "a_solve" label: "a_solve\\na.c:1:1\\n100 bytes (static)" }',
        'node: { title: "a.c:ic_qp" label: "ic_qp\\na.c:2:1\\n40 bytes (static)" }',
        'node: { title: "a.c:ic_sqp" label: "ic_sqp\\na.c:3:1\\n30 bytes (static)" }',
        'node: { title: "a.c:glue_hessian" label: "glue_hessian\\na.c:4:1\\n20 bytes (static)" }',
        'node: { title: "a.c:glue_eval" label: "glue_eval\\na.c:5:1\\n10 bytes (static)" }',
        'edge: { sourcename: "a_solve" targetname: "a.c:ic_sqp" }',
        'edge: { sourcename: "a.c:ic_sqp" targetname: "a.c:ic_qp" }',
        'edge: { sourcename: "a.c:ic_sqp" targetname: "__indirect_call" }',
        'edge: { sourcename: "a.c:glue_hessian" targetname: "a_cg_hess_0" }',
        'edge: { sourcename: "a.c:ic_qp" targetname: "memcpy" }', "}"]))
    (tmp_path / "a_casadi.ci").write_text(
        'node: { title: "a_cg_hess_0" label: "a_cg_hess_0\\na_casadi.c:1:1\\n500 bytes '
        '(static)" }\n')
    # through the pointer to the deepest glue function, into CasADi's file: 100+30+20+500
    assert worst_stack(tmp_path, "a_solve") == (650, ["a_solve", "ic_sqp", "glue_hessian",
                                                      "a_cg_hess_0"])
    assert worst_stack(tmp_path, "b_solve") == (0, [])


def test_instructions_are_read_from_a_run_under_icount() -> None:
    out = ("step  0: status 0, 4 iterations,   2315.8 us, objective 1, u = 2\n"
           "step  1: status 0, 1 iterations,    692.8 us, objective 1, u = 2\n"
           "step  2: status 0, 1 iterations,    388.4 us, objective 1, u = 2\n")
    assert instructions(out) == (2_315_800, 540_600)


def test_single_precision_is_refused_where_it_cannot_hold(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "motor.yaml").read_text()
    text = re.sub(r"^export:.*$", "export: {targets: [c, python, simulink], precision: single}",
                  text, flags=re.M)
    (tmp_path / "models").symlink_to(ROOT / "problems" / "models")
    path = tmp_path / "motor.yaml"
    path.write_text(text)
    result = run_cli("check", str(path))
    assert result.returncode == 1
    line = text.splitlines().index(next(s for s in text.splitlines() if "precision" in s)) + 1
    assert f"motor.yaml:{line}:" in (result.stdout + result.stderr)
    assert "single precision is impactc_sqp's" in (result.stdout + result.stderr)
    path.write_text(re.sub(r"^solver:.*?(?=^\S)", "solver: {name: impactc_sqp}\n", text,
                           flags=re.M | re.S))
    result = run_cli("check", str(path))
    assert result.returncode == 0, (result.stdout + result.stderr)
    assert "simulink left out (they pass doubles)" in (result.stdout + result.stderr)


def test_a_missing_cross_compiler_is_exit_2_naming_the_package(tmp_path: Path,
                                                               monkeypatch) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # nothing is installed here
    result = run_cli("build", str(ROOT / "problems" / "motor.yaml"), "--solver",
                     "impactc_sqp", "--target", "cortex-m4f", "-o", str(tmp_path / "out"))
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi" in output


# -- on this machine ---------------------------------------------------------------------------

def _controller(folder: Path, name: str, class_name: str):
    sys.path.insert(0, str(folder))
    try:
        sys.modules.pop(name, None)
        return getattr(importlib.import_module(name), class_name)()
    finally:
        sys.path.remove(str(folder))
        sys.modules.pop(name, None)


@pytest.mark.c
@pytest.mark.parametrize("name, class_name, x0, steps_", [
    ("motor", "Motor", None, 20), ("cart_pendulum", "CartPendulum", [0.0, 0.3, 0.0, 0.0], 20)])
def test_single_precision_closed_loops_match_the_double_ones(builds, name: str,
                                                             class_name: str, x0, steps_: int
                                                             ) -> None:
    """The hard case: every step of the closed loop solved in float, its control within 1e-3
    of the double build's (the same plant: the double build's simulate)."""
    double = _controller(builds.of(name, f"impactc_sqp-{name}", solver="impactc_sqp"), name,
                         class_name)
    single = _controller(builds.of(name, f"single-{name}", solver="impactc_sqp",
                                   precision="single"), name, class_name)
    x = np.array(x0) if x0 is not None else double.get("x_current")
    worst = 0.0
    for _ in range(steps_):
        controls = []
        for controller in (double, single):
            controller.set("x_current", x)
            assert controller.solve() == 0, controller.stats
            controls.append(controller.get("u_opt", stage=0))
        worst = max(worst, float(np.max(np.abs(controls[0] - controls[1]))))
        x = double.simulate(x, controls[0])
    assert 0 < worst <= 1e-3  # floats differ, and only so much


@pytest.mark.c
def test_a_build_without_a_clock_refuses_max_time(builds, tmp_path: Path) -> None:
    folder = tmp_path / "motor"
    shutil.copytree(builds.of("motor", "impactc_sqp-motor", solver="impactc_sqp"), folder)
    subprocess.run(["make", "clean"], cwd=folder, check=True, capture_output=True)
    subprocess.run(["make", "libmotor.so", "CFLAGS=-O1 -DIMPACTC_NO_CLOCK"], cwd=folder,
                   check=True, capture_output=True)
    controller = _controller(folder, "motor", "Motor")
    with pytest.raises(ValueError, match="set_option max_time failed"):
        controller.set_option("max_time", 0.5)
    controller.set_option("max_time", 0)  # none asked: fine
    assert controller.solve() == 0 and controller.stats["solve_time"] == 0.0
    # a max_time built in cannot be honoured: initialize says so, and returns nothing
    built_in = tmp_path / "timed"
    run = run_cli("build", str(ROOT / "problems" / "motor.yaml"), "--solver", "impactc_sqp",
                  "--option", "max_time=0.5", "--no-compile", "-o", str(built_in))
    assert run.returncode == 0, (run.stdout + run.stderr)
    subprocess.run(["make", "libmotor.so", "CFLAGS=-O1 -DIMPACTC_NO_CLOCK"], cwd=built_in,
                   check=True, capture_output=True)
    lib = ctypes.CDLL(str(built_in / "libmotor.so"))
    lib.motor_initialize.restype = ctypes.c_void_p
    lib.motor_initialize.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    assert lib.motor_initialize(None, None) is None


@pytest.mark.c
def test_fast_math_is_refused_with_a_reason(builds, tmp_path: Path) -> None:
    folder = builds.of("motor", "impactc_sqp-motor", solver="impactc_sqp")
    result = subprocess.run(["cc", "-ffast-math", "-fsyntax-only", f"-I{folder}",
                             str(folder / "motor.c")], capture_output=True, text=True)
    assert result.returncode != 0 and "-ffast-math removes its NaN" in result.stderr


# -- cross builds, run under QEMU --------------------------------------------------------------

@pytest.mark.c
@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.parametrize("name", ["motor", "cart_pendulum"])
def test_armhf_runs_under_qemu_as_it_runs_here(builds, name: str) -> None:
    needs("arm-linux-gnueabihf-gcc", "qemu-arm")
    native = builds.of(name, f"impactc_sqp-{name}", solver="impactc_sqp")
    arm = builds.of(name, f"armhf-{name}", solver="impactc_sqp", machine="armhf")
    assert "ARM" in subprocess.run(["file", str(arm / f"hello_world_{name}")],
                                   capture_output=True, text=True).stdout
    expected, got = steps(hello_world(native, name)), steps(hello_world(arm, name, "armhf"))
    assert len(expected) == 10 and got == expected  # to the last printed digit


@pytest.mark.c
@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.parametrize("machine, precision", [("cortex-m4f", "single"),
                                                ("cortex-m7", "double")])
def test_the_motor_solves_every_step_on_a_cortex_m_board(builds, machine: str,
                                                         precision: str) -> None:
    needs("arm-none-eabi-gcc", "qemu-system-arm")
    folder = builds.of("motor", f"{machine}-motor", solver="impactc_sqp", machine=machine,
                       precision=precision)
    native = steps(hello_world(builds.of("motor", "impactc_sqp-motor", solver="impactc_sqp"),
                               "motor"))
    output = hello_world(folder, "motor", machine)
    board = steps(output)
    assert len(board) == 10 and all(status == "0" for _, status, _, _ in board)
    for (_, _, _, here), (_, _, _, there) in zip(native, board, strict=True):
        u_here, u_there = (float(s.split("u = ")[1]) for s in (here, there))
        assert abs(u_here - u_there) <= (1e-3 if precision == "single" else 1e-9)
    first, later = instructions(output)
    assert 0 < later <= first  # a warm start costs less than the cold one


@pytest.mark.c
@pytest.mark.qemu
@pytest.mark.slow
def test_the_single_precision_m4f_library_needs_no_double_heap_or_os_clock(builds) -> None:
    needs("arm-none-eabi-nm")
    folder = builds.of("motor", "cortex-m4f-motor", solver="impactc_sqp", machine="cortex-m4f",
                       precision="single")
    out = subprocess.run(["arm-none-eabi-nm", "-u", str(folder / "libmotor.a")],
                         capture_output=True, text=True, check=True).stdout
    undefined = {line.split()[-1] for line in out.splitlines() if line.strip().startswith("U")}
    assert "sinf" in undefined or "sqrtf" in undefined  # the float functions, found
    assert not {u for u in undefined if u.startswith("__aeabi_d")}, undefined
    assert not undefined & {"malloc", "calloc", "realloc", "free", "_sbrk", "sbrk"}
    assert not undefined & {"clock", "clock_gettime", "time", "gettimeofday", "_times"}
    assert not {u for u in undefined if u in ("sin", "cos", "sqrt", "pow", "fabs", "exp")}


@pytest.mark.c
def test_the_folders_makefile_takes_the_target(builds, tmp_path: Path) -> None:
    needs("arm-none-eabi-gcc")
    folder = tmp_path / "motor"
    shutil.copytree(builds.of("motor", "impactc_sqp-motor", solver="impactc_sqp"), folder)
    subprocess.run(["make", "clean"], cwd=folder, check=True, capture_output=True)
    made = subprocess.run(["make", "TARGET=cortex-m4f", "libmotor.a"], cwd=folder,
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stdout + made.stderr
    assert "-mcpu=cortex-m4" in made.stdout and "-Werror" in made.stdout
    # no board given: a firmware's library, with no clock of the hello world's board
    out = subprocess.run(["arm-none-eabi-nm", "-u", "libmotor.a"], cwd=folder,
                         capture_output=True, text=True, check=True).stdout
    assert "impactc_mps2_ticks" not in out and "clock_gettime" not in out
    wrong = subprocess.run(["make", "TARGET=z80"], cwd=folder, capture_output=True, text=True)
    assert wrong.returncode != 0 and "TARGET is native, armhf" in wrong.stderr


@pytest.mark.c
@pytest.mark.parametrize("option, value", [("max_iter", 0), ("max_iter", 1), ("max_time", 1e-9)])
def test_an_early_stop_is_never_success_in_single_precision(builds, option: str,
                                                           value: float) -> None:
    """The float build's tolerances and constants are its own; an early stop is still a
    failure (the cart pendulum from x = [0, 0.3, 0, 0] needs several iterations)."""
    single = _controller(builds.of("cart_pendulum", "single-cart_pendulum",
                                   solver="impactc_sqp", precision="single"),
                         "cart_pendulum", "CartPendulum")
    single.set("x_current", [0.0, 0.3, 0.0, 0.0])
    assert single.solve() == 0 and single.stats["iterations"] > 1  # solved when not stopped
    single.freshstart()
    single.set_option(option, value)
    assert single.solve() not in (0, 7)
