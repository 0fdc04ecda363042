"""The tests' own C programs: the flags they are held to, and how they are built and run.

Programs built against a shared exported folder are written beside it (never into it: the
folder holds only what its build wrote), each once per session.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from conftest import ROOT, compile_once

C_TESTS = ROOT / "tests" / "c"
RUNTIME = ROOT / "impactc" / "export" / "runtime"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]
SANITIZE = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer",
            "-fno-sanitize-recover=all"]


def library_sources(folder: Path) -> list[str]:
    """The C files of an exported folder's library, as its manifest lists them: the API's,
    the solver's own units, CasADi's."""
    return json.loads((folder / "manifest.json").read_text())["sources"]


def is_generated(source: str) -> bool:
    """CasADi's: compiled to the standard only (their unused arguments are not ours to fix)."""
    return "_casadi" in source


def compile_library(folder: Path, out: Path, flags: list[str]) -> list[str]:
    """Each of the folder's library sources compiled into ``out`` with ``flags`` (ours
    strictly, CasADi's to the standard): the objects."""
    objects = []
    for source in library_sources(folder):
        objects.append(str(out / f"{Path(source).stem}.o"))
        sh(["cc", *(["-std=c99"] if is_generated(source) else STRICT), *flags, "-c", "-o",
            objects[-1], str(folder / source)], folder)
    return objects


def sh(command: list[str], cwd: Path, timeout: float = 600) -> str:
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def beside(folder: Path, program: str) -> Path:
    return folder.parent / f"{folder.name}.{program}"


def program_for(folder: Path, name: str, source: str, *flags: str) -> Path:
    """tests/c/SOURCE linked with the folder's static library (strict flags, -O2), once."""
    exe = beside(folder, Path(source).stem + "".join(f.replace("-", "_") for f in flags))
    return compile_once(exe, ["cc", *STRICT, "-O2", *flags, f"-DPREFIX={name}",
                              f'-DHEADER="{name}.h"', f"-I{folder}", "-o", str(exe),
                              str(C_TESTS / source), str(folder / f"lib{name}.a"), "-lm"],
                        folder)


def loop_program(folder: Path, name: str) -> Path:
    return program_for(folder, name, "run_loop.c")


def run_loop(folder: Path, name: str, steps: int) -> dict[str, list]:
    return parse_loop(sh([str(loop_program(folder, name)), str(steps)], folder))


def parse_loop(text: str) -> dict[str, list]:
    parsed: dict[str, list] = {"status": [], "iterations": [], "objective": [], "u": [], "x": []}
    for line in text.splitlines():
        words = line.split()
        if words[0] == "step":
            parsed["status"].append(int(words[3]))
            parsed["iterations"].append(int(words[5]))
            parsed["objective"].append(float(words[7]))
            parsed["u"].append([float(v) for v in words[9:]])
        elif words[0] == "x":
            parsed["x"].append([float(v) for v in words[1:]])
        elif words[0] == "x_opt":
            parsed["x_opt"] = [float(v) for v in words[1:]]
        elif words[0] == "T":
            parsed["T"] = [float(words[1])]
    return parsed


def compile_runtime_program(source: Path, out: Path, sanitize: bool = True,
                            defines: tuple[str, ...] = ()) -> Path:
    """A unit test of the runtime (tests/c/runtime/), strict, under the sanitizers by default;
    defines (NAME=VALUE) as the generated solver sets them before it includes the runtime."""
    flags = SANITIZE if sanitize else ["-O2"]
    return compile_once(out, ["cc", *STRICT, *flags, *(f"-D{d}" for d in defines),
                              f"-I{RUNTIME}", "-o", str(out), str(source), "-lm"], out.parent)
