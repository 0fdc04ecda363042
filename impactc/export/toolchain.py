"""Running the C toolchain on an exported folder.

A tool that is not on the machine is an EnvironmentProblem (exit 2); a tool that runs and fails
on what impactc generated is a BuildError with the command's output (a bug: exit 70)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from impactc.errors import BuildError, EnvironmentProblem, SolverFailure
from impactc.export.fmu import archive_name

# a hello world's exit codes: its first solve did not succeed; a later step of its closed loop
# did not (the library works; the MPC's loop is another matter); 1: the API refused a call
HELLO_NOT_SOLVED, HELLO_LOOP_FAILED = 2, 3


def run(command: list[str], cwd: Path, timeout: float = 1200,
        env: dict[str, str] | None = None) -> str:
    try:
        result = subprocess.run(command, cwd=cwd, capture_output=True, text=True,
                                timeout=timeout, env={**os.environ, **(env or {})})
    except FileNotFoundError:
        raise EnvironmentProblem(f"'{command[0]}' is not installed (or not on the PATH); "
                                 "impactc build needs it") from None
    except subprocess.TimeoutExpired:
        raise BuildError(command, -1, f"timed out after {timeout} s") from None
    if result.returncode != 0:
        raise BuildError(command, result.returncode, result.stdout + result.stderr)
    return result.stdout


def c_compiler() -> str:
    """The C compiler make will use ($CC or cc), checked to be there."""
    compiler = os.environ.get("CC") or "cc"
    if shutil.which(compiler.split()[0]) is None:
        raise EnvironmentProblem(f"no C compiler: '{compiler}' is not installed (or not on the "
                                 "PATH); set CC or install one (gcc, clang), or pass --no-compile")
    return compiler


def make(directory: Path, targets: list[str] | None = None, jobs: int = 2,
         arguments: list[str] | None = None) -> str:
    """make in the folder: for this machine ($CC), or with arguments (TARGET=..., checked by
    the caller) for another."""
    if not arguments:
        c_compiler()
    return run(["make", f"-j{jobs}", *(arguments or []), *(targets or [])], directory)


def run_hello_world_c(directory: Path, name: str, prefix: list[str] | None = None) -> str:
    """The C hello world, here or (prefix: QEMU's command) on another machine's emulator."""
    return _smoke([*(prefix or []), str(directory / f"hello_world_{name}")], directory)


def _smoke(command: list[str], directory: Path) -> str:
    """A hello world's run: its exit code 2 says the solver did not solve (not a bug)."""
    try:
        return run(command, directory)
    except BuildError as err:
        if err.returncode == HELLO_NOT_SOLVED:
            raise SolverFailure(err.output) from None
        if err.returncode == HELLO_LOOP_FAILED:
            return err.output  # reported with its statuses, step by step
        raise


def run_hello_world_python(directory: Path, name: str) -> str:
    # -B: no __pycache__ in the folder, which holds only what the build lists
    return _smoke([sys.executable, "-B", f"hello_world_{name}.py"], directory)


def make_products(name: str, directory: Path, sources: list[str]) -> list[str]:
    """The files `make` builds in an exported folder: an object per C source of the library
    (``sources``: the manifest's), the two libraries and the hello world."""
    versions = [v for v in (3, 2) if (directory / f"{name}_fmi{v}.c").exists()]
    fmus = [f"{name}_fmi{v}{suffix}" for v in versions for suffix in (".o", ".so")] + \
        [archive_name(name, v) for v in versions]
    return sorted([f"{Path(s).stem}.o" for s in sources] + [f"lib{name}.a", f"lib{name}.so",
                                                       f"hello_world_{name}"] + fmus)


@dataclass(frozen=True)
class HelloStep:
    """One line a hello world prints: step k, its status, iterations, time and objective."""
    step: int
    status: int
    iterations: int
    microseconds: float
    objective: float


_STEP = re.compile(r"step\s+(\d+): status (-?\d+), (\d+) iterations,\s+([0-9.]+) us, "
                   r"objective (\S+),")


def hello_steps(output: str) -> list[HelloStep]:
    """The steps of a hello world's output (C or Python: they print the same lines)."""
    return [HelloStep(int(m[1]), int(m[2]), int(m[3]), float(m[4]), float(m[5]))
            for m in map(_STEP.search, output.splitlines()) if m]
