"""Shared fixtures: the example problems, the CLI (in-process), the session's exported folders,
IMPACT's reference files in ../shared, and what each test may run.

Markers (pyproject.toml) say what a test needs: `c` (compiles or runs C), `slow` (more than a
few seconds without C), `octave`, `sanitize`, `qemu`; `make test-fast` runs the tests that need
none of them. A test that starts a compiler, make, Octave or QEMU without its marker fails, so
that the markers stay true.

The session's compiled cache ($IMPACTC_CACHE) and its exported folders live in temporary
folders that every xdist worker shares (made by the controlling process), never in $HOME.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import pytest

from impactc.export.build import file_lock

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
SHARED = ROOT.parent / "shared"
IMPACT_MODELS = SHARED / "reference" / "impact-models"

# the variables of a user's environment that would change what impactc prints or allows
USER_SETTINGS = ("IMPACTC_DEBUG", "IMPACTC_NO_LIMITS")
SESSION_FOLDERS = ("IMPACTC_CACHE", "IMPACTC_TEST_BUILDS")


# -- the session -------------------------------------------------------------------------------

def pytest_configure(config: pytest.Config) -> None:
    """In the controlling process (not in an xdist worker, which inherits them): the session's
    cache and build folders, and no user setting."""
    if hasattr(config, "workerinput"):
        return
    for name in USER_SETTINGS:
        os.environ.pop(name, None)
    # no __pycache__ in the exported folders that the tests' Python programs import from
    os.environ["PYTHONDONTWRITEBYTECODE"] = "1"
    # the exported folders compile at -O1, in half the time of their Makefiles' -O2 (the same
    # strict warnings; test_export builds one at the default flags)
    os.environ["CFLAGS"] = "-O1"
    # and CasADi's generated functions at -O0: a quarter of -O1's compile time (46 s against
    # 11 s for the DAE cart pendulum's sqpmethod export), the same numbers (no contraction in
    # ISO C mode, at any level)
    os.environ["GENERATED_OPT"] = "-O0"
    made = []
    for name in SESSION_FOLDERS:
        folder = tempfile.mkdtemp(prefix=f"{name.lower()}-")
        os.environ[name] = folder
        made.append(folder)
    config._impactc_session_folders = made  # type: ignore[attr-defined]


def pytest_unconfigure(config: pytest.Config) -> None:
    for folder in getattr(config, "_impactc_session_folders", ()):
        shutil.rmtree(folder, ignore_errors=True)


# fixtures that build C: a test that uses one needs a compiler
BUILD_FIXTURES = {"exported", "folders", "builds", "fmu_folder", "sqp_folders"}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if BUILD_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.c)


# -- what a test may run ----------------------------------------------------------------------

C_TOOLS = {"cc", "gcc", "c++", "g++", "clang", "clang++", "make", "cmake", "ar", "nm", "ldd"}


def tool_marker(argv: object) -> str | None:
    """The marker a command needs, or None."""
    words = [str(w) for w in argv] if isinstance(argv, list | tuple) else shlex.split(str(argv))
    if not words:
        return None
    name = Path(words[0]).name
    if name.startswith("qemu-"):
        return "qemu"
    if name in ("octave", "octave-cli", "mkoctfile"):
        return "octave"
    if any(w.startswith("-fsanitize") for w in words):
        return "sanitize"
    if name in C_TOOLS or name.endswith(("-gcc", "-g++", "-nm", "-size", "-objdump")):
        return "c"
    return None


_POPEN = subprocess.Popen


@pytest.fixture(autouse=True)
def _markers_stay_true(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    marked = {m.name for m in request.node.iter_markers()}

    class Guarded(_POPEN):  # type: ignore[misc, valid-type]
        def __init__(self, args, *rest, **options):
            needed = tool_marker(args)
            if needed is not None and needed not in marked:
                raise AssertionError(f"this test runs {args!r}: mark it '{needed}'")
            super().__init__(args, *rest, **options)

    monkeypatch.setattr(subprocess, "Popen", Guarded)


def require_tool(name: str) -> str:
    """The tool's path; skip (saying so) where it is absent, fail in CI where it must run."""
    path = shutil.which(name)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed: .ci/run must install it")
        pytest.skip(f"{name} is not installed")
    return path


# -- the command line --------------------------------------------------------------------------

@dataclass(frozen=True)
class CliResult:
    returncode: int
    stdout: str
    stderr: str


def run_cli(*args: str, cwd: Path | None = None) -> CliResult:
    """`impactc ARGS` in this process (click's runner), in cwd (default: the project)."""
    from click.testing import CliRunner

    from impactc.cli import main
    previous = os.getcwd()
    os.chdir(cwd or ROOT)
    try:
        result = CliRunner().invoke(main, list(args), prog_name="impactc",
                                    catch_exceptions=False)
    finally:
        os.chdir(previous)
    return CliResult(result.exit_code, result.stdout, result.stderr)


def run_process(*args: str, cwd: Path | None = None, timeout: float = 600,
                env: Mapping[str, str] | None = None) -> subprocess.CompletedProcess:
    """`python -m impactc ARGS` as its own process: for exit codes, signals, time limits and
    the environment, which only a real process shows."""
    environment = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    return subprocess.run([sys.executable, "-m", "impactc", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=environment, timeout=timeout)


# -- the examples ------------------------------------------------------------------------------

@pytest.fixture(params=PROBLEMS, ids=[p.stem for p in PROBLEMS])
def problem_file(request: pytest.FixtureRequest) -> Path:
    return request.param


def impact_models() -> Path:
    if not IMPACT_MODELS.is_dir():
        pytest.skip(f"IMPACT's reference model files are not here ({IMPACT_MODELS} is absent)")
    return IMPACT_MODELS


# every example, with sqpmethod + qrqp where the file names a solver that cannot be generated
GENERABLE = {"motor": {}, "pendulum": {}, "cart_pendulum": {},
             "tracking": {"solver": "sqpmethod"}, "min_time": {"solver": "sqpmethod"},
             "cart_pendulum_dae": {"solver": "sqpmethod"}}


def examples(names) -> list:
    """pytest parameters of example names, those whose file names impactc_sqp marked c (its
    solve compiles the export)."""
    from impactc.pipeline import load_problem
    return [pytest.param(n, marks=pytest.mark.c) if load_problem(
        ROOT / "problems" / f"{n}.yaml").solver.name == "impactc_sqp" else n for n in names]


def solvers(*names: str) -> list:
    """pytest parameters of solver names, impactc_sqp marked c (its solve compiles C)."""
    return [pytest.param(n, marks=pytest.mark.c) if n == "impactc_sqp" else n for n in names]


def nlp_of(name: str, **overrides):
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import compile_nlp
    return compile_nlp(ROOT / "problems" / f"{name}.yaml",
                       Overrides(**{**GENERABLE.get(name, {}), **overrides}))


# -- exported folders, built once per session ---------------------------------------------------

class Builds:
    """Exported folders by label, each built once per session whichever worker asks first.
    A test must not change a folder it gets (copy it first): others share it."""

    def __init__(self, root: Path):
        self.root = root

    def folder(self, label: str, make: Callable[[Path], object]) -> Path:
        """The folder of label, built by make(folder) if it is not yet."""
        folder, done = self.root / label, self.root / f"{label}.done"
        with file_lock(self.root / f"{label}.lock"):
            if not done.exists():
                shutil.rmtree(folder, ignore_errors=True)
                make(folder)
                done.touch()
        return folder

    def of(self, name: str, label: str | None = None, source: Path | None = None,
           **overrides) -> Path:
        """problems/NAME.yaml (or source) exported with overrides (Overrides' fields)."""
        from impactc.export.build import build
        from impactc.frontend.overrides import Overrides
        from impactc.pipeline import compile_nlp
        path = source or ROOT / "problems" / f"{name}.yaml"
        return self.folder(label or name, lambda folder: build(
            compile_nlp(path, Overrides(**overrides)), folder, path.name))


@pytest.fixture(scope="session")
def builds() -> Builds:
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    return Builds(Path(os.environ["IMPACTC_TEST_BUILDS"]))


class Exported(Mapping):
    """Every generable example exported (sqpmethod where the file names another solver),
    each built when a test first asks for it."""

    def __init__(self, builds: Builds):
        self.builds = builds

    def __getitem__(self, name: str) -> Path:
        if name not in GENERABLE:
            raise KeyError(name)
        return self.builds.of(name, f"exported-{name}", **GENERABLE[name])

    def __iter__(self):
        return iter(GENERABLE)

    def __len__(self) -> int:
        return len(GENERABLE)


@pytest.fixture(scope="session")
def exported(builds: Builds) -> Exported:
    return Exported(builds)


class SqpFolders(dict):
    """Examples exported with impactc_sqp, the default backend (its C compiles in seconds),
    each built when a test first asks for it; the label test_export_impactc_sqp uses too."""

    def __init__(self, builds: Builds):
        super().__init__()
        self.builds = builds

    def __missing__(self, name: str) -> Path:
        folder = self.builds.of(name, f"impactc_sqp-{name}", solver="impactc_sqp")
        self[name] = folder
        return folder


@pytest.fixture(scope="session")
def sqp_folders(builds: Builds) -> SqpFolders:
    return SqpFolders(builds)


def compile_once(output: Path, command: list[str], cwd: Path) -> Path:
    """output, compiled by command (which writes output) unless it is there: safe when two
    workers ask at once, since a shared folder is shared by both."""
    with file_lock(output.with_name(output.name + ".lock")):
        if not output.exists():
            result = subprocess.run(command, cwd=cwd, capture_output=True, text=True,
                                    timeout=600)
            assert result.returncode == 0, result.stdout + result.stderr
    return output
