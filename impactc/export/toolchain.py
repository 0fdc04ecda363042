"""Running the C toolchain on an exported folder: every failure is a BuildError with stderr."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from impactc.errors import BuildError


def run(command: list[str], cwd: Path, timeout: float = 1200,
        env: dict[str, str] | None = None) -> str:
    try:
        result = subprocess.run(command, cwd=cwd, capture_output=True, text=True,
                                timeout=timeout, env={**os.environ, **(env or {})})
    except FileNotFoundError as err:
        raise BuildError(command, 127, str(err)) from None
    except subprocess.TimeoutExpired:
        raise BuildError(command, -1, f"timed out after {timeout} s") from None
    if result.returncode != 0:
        raise BuildError(command, result.returncode, result.stdout + result.stderr)
    return result.stdout


def make(directory: Path, jobs: int = 2) -> str:
    return run(["make", f"-j{jobs}"], directory)


def run_hello_world_c(directory: Path, name: str) -> str:
    return run([str(directory / f"hello_world_{name}")], directory)


def run_hello_world_python(directory: Path, name: str) -> str:
    return run([sys.executable, f"hello_world_{name}.py"], directory)


def sizeof_struct(directory: Path, name: str) -> int:
    """The bytes of one controller (its whole memory), measured by the compiler itself."""
    with tempfile.TemporaryDirectory() as scratch:
        probe = Path(scratch) / "probe.c"
        probe.write_text(f'#include <stdio.h>\n#include "{name}.h"\n'
                         f'int main(void) {{ printf("%lu", (unsigned long)sizeof({name}_struct));'
                         ' return 0; }\n')
        run(["cc", "-std=c99", f"-I{directory}", "-o", str(Path(scratch) / "probe"),
             str(probe)], directory)
        return int(run([str(Path(scratch) / "probe")], directory))
