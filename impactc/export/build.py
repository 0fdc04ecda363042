"""`impactc build`: the exported folder, written in a staging folder and moved into place only
when everything (generation, compilation, the smoke runs) succeeded.

A build owns only what it wrote: manifest.json lists those files. A rebuild replaces them and
nothing else; a non-empty folder that impactc did not write is refused (unless the caller allows
it, and even then no file of the user's is changed); the folder of the problem file itself is
never written into.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca

from impactc.errors import BuildError, EnvironmentProblem, SolverFailure, UsageError
from impactc.export import codegen, fmu, machines, object_cache, toolchain
from impactc.export.backends import Backend, backend_for
from impactc.export.codegen import renamed
from impactc.export.fingerprint import fingerprint
from impactc.export.render import manifest, render_targets, view
from impactc.frontend.problem import Problem
from impactc.registries import MACHINES, TARGETS, MachineInfo
from impactc.transcription.nlp import Nlp


@dataclass
class BuildReport:
    directory: Path
    files: dict[str, int] = field(default_factory=dict)  # name -> bytes
    generate_time: float = 0.0
    compile_time: float = 0.0
    reused: list[str] = field(default_factory=list)  # objects from the cache (object_cache)
    static_memory: int = 0  # bytes of one controller's struct
    footprint: list[str] = field(default_factory=list)  # on another machine: its sizes
    machine_note: str = ""  # on another machine: what was run there, or why not
    hello_world: dict[str, str] = field(default_factory=dict)
    note: str = ""  # why the exported solver is not the one the problem file names
    not_solved: str = ""  # a smoke run's output where the exported solver did not solve
    loop_note: str = ""  # a later step of the hello world's closed loop that did not solve
    solver: str = ""

    def summary(self) -> str:
        lines = [f"built {self.directory} (solver {self.solver})"]
        for name, size in sorted(self.files.items()):
            lines.append(f"  {name:32s} {size:>10,d} bytes")
        lines.append(f"generated in {self.generate_time:.2f} s"
                     + (f", compiled in {self.compile_time:.2f} s" if self.compile_time else
                        " (not compiled: --no-compile)")
                     + (f" ({', '.join(self.reused)} as compiled before: the user's cache)"
                        if self.reused else ""))
        lines.append(f"static memory of one controller: {self.static_memory:,d} bytes")
        lines += self.footprint + ([self.machine_note] if self.machine_note else [])
        lines.append("self-contained: yes (a C compiler and libm only)")
        return "\n".join(lines)


def build(nlp: Nlp, output: Path, source_name: str, compile_and_run: bool = True,
          allow_existing: bool = False, smoke: bool = True,
          library_only: bool = False) -> BuildReport:
    """Export nlp into output. library_only: compile the shared library alone (no smoke run,
    no hello world), as the compiled cache needs it."""
    backend, note = backend_for(nlp)  # refuse before anything is written
    output = output.resolve()
    with folder_lock(output):  # two builds into one folder: one after the other
        owned = claim(output, Path(nlp.problem.file), allow_existing)
        report = _build_staged(nlp, backend, output, owned, source_name, compile_and_run,
                               smoke, library_only)
    report.note = note
    report.directory = output
    if report.not_solved:
        tail = "\n  ".join(report.not_solved.strip().splitlines()[-4:])
        raise SolverFailure(f"built {output}, but the exported solver did not solve the problem "
                            f"in the smoke run (the hello world):\n  {tail}")
    return report


MANIFEST = "manifest.json"
STAGING = ".impactc-staging-"  # a build's own folder while it works, removed after it


@contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """An exclusive lock held on the file at path (created if need be): the processes that
    take it take turns."""
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def folder_lock(output: Path) -> contextlib.AbstractContextManager[None]:
    """A lock on an output folder, held by a file in the temporary folder (never in the
    user's): processes that build into one folder at once take turns."""
    key = hashlib.sha256(str(output).encode()).hexdigest()[:20]
    return file_lock(Path(tempfile.gettempdir()) / f"impactc-build-{key}.lock")


def _build_staged(nlp: Nlp, backend: Backend, output: Path, owned: set[str], source_name: str,
                  compile_and_run: bool, smoke: bool, library_only: bool) -> BuildReport:
    """The build in a staging folder on the output's own file system (inside the output
    when it exists, so that a mount point such as a Docker volume works; beside it else),
    installed when all of it succeeded; a full disk is named as such."""
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        base = output if output.is_dir() else output.parent
        staging = Path(tempfile.mkdtemp(prefix=STAGING, dir=base))
    except OSError as err:
        raise EnvironmentProblem(f"cannot write the output folder {output}: "
                                 f"{err.strerror or err}") from None
    try:
        report = _build_into(nlp, backend, staging, source_name, compile_and_run, smoke,
                             library_only)
        install(staging, output, owned)
    except OSError as err:
        raise EnvironmentProblem(f"cannot write into {output}: {err.strerror or err}") \
            from None
    except (BuildError, RuntimeError):
        if disk_full(base):
            raise EnvironmentProblem(f"the disk holding {output} is full") from None
        raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return report


def disk_full(folder: Path) -> bool:
    """Less than a megabyte left where folder is (a compiler or CasADi that failed for
    it says so in its own words only)."""
    try:
        return shutil.disk_usage(folder).free < 1_000_000
    except OSError:
        return False


def up_to_date(problem: Problem, output: Path, compiled: bool) -> bool:
    """Was ``output`` built from exactly these inputs, and is all of it still there? Then its
    manifest is touched (make compares times) and nothing else is done."""
    manifest_path = output / MANIFEST
    try:
        data = json.loads(manifest_path.read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(data, dict) or not data.get("inputs_sha256") or \
            data["inputs_sha256"] != fingerprint(problem, compiled):
        return False
    needed = set(owned_files(output) or ())
    if not compiled:  # what make would build is not there, and need not be
        needed -= set(toolchain.make_products(problem.name, output, data.get("sources", [])))
    if not all((output / f).exists() for f in needed if not f.endswith(".o")):
        return False
    os.utime(manifest_path)
    return True


def owned_files(folder: Path) -> set[str] | None:
    """The files an earlier impactc build wrote into ``folder``, or None if it wrote none."""
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not str(data.get("generated_by", "")).startswith("impactc"):
        return None
    files = data.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return {f for f in files if "/" not in f and f not in ("", ".", "..")}


def claim(output: Path, problem_file: Path, allow_existing: bool) -> set[str]:
    """The files of ``output`` that this build may replace; refuse a folder it may not write."""
    if output == problem_file.resolve().parent:
        raise UsageError(f"the output folder {output} holds the problem file: impactc never "
                         "writes there (choose another folder with -o)")
    if output.exists() and not output.is_dir():
        raise UsageError(f"the output {output} is a file, not a folder")
    for stale in output.glob(f"{STAGING}*") if output.is_dir() else ():  # a killed build's
        shutil.rmtree(stale, ignore_errors=True)
    if not output.exists() or not any(output.iterdir()):
        return set()
    owned = owned_files(output)
    if owned is None and not allow_existing:
        raise UsageError(f"the output folder {output} is not empty and was not written by "
                         "impactc; choose another folder, or pass --allow-existing to add "
                         "impactc's files to it (no file of yours is changed)")
    return owned or set()


def install(staging: Path, output: Path, owned: set[str]) -> None:
    """Move the finished files into ``output``: the earlier build's files are replaced, a file
    that impactc did not write is never overwritten or removed."""
    new = sorted(p.name for p in staging.iterdir())
    output.mkdir(parents=True, exist_ok=True)
    present = {n for n in os.listdir(output) if not n.startswith(STAGING)}
    clashes = sorted((set(new) & present) - owned)
    if clashes:
        raise UsageError(f"{output} already holds files that impactc did not write: "
                         f"{', '.join(clashes)}; impactc does not overwrite them")
    for name in sorted(owned - set(new)):
        (output / name).unlink(missing_ok=True)
    for name in new:
        if name != MANIFEST:
            os.replace(staging / name, output / name)
    os.replace(staging / MANIFEST, output / MANIFEST)  # last: the folder is complete now


# the hello world's start-up and linker script for QEMU's MPS2 boards (the Cortex-M targets)
BOARDS = Path(__file__).resolve().parent / "boards"
BOARD_FILES = ("impactc_mps2.ld", "impactc_mps2_startup.c")


def _make_here(directory: Path, name: str, view_: dict[str, Any],
               targets: list[str] | None = None) -> list[str]:
    """make for this machine, the solver's own units taken from the user's cache where they
    were compiled before (object_cache); returns those taken."""
    units = [f"{part}.c" for part in view_["unit_parts"]]
    keys, reused = object_cache.restore(directory, name, units)
    toolchain.make(directory, targets)
    object_cache.store(directory, keys)
    return reused


def common_functions(nlp: Nlp) -> dict[str, ca.Function]:
    """What the common API calls besides the backend's functions: the plant's simulator, and
    the horizon where T is an expression of parameters."""
    name = nlp.problem.name
    functions = {"simulate": renamed(nlp.simulator, f"{name}_cg_simulate")}
    horizon = nlp.problem.horizon
    if horizon.kind == "expression":
        p = ca.SX.sym("p", nlp.p_default.size)
        functions["horizon"] = ca.Function(f"{name}_cg_horizon", [p], [horizon.of_parameters(
            lambda parameter: p[int(nlp.p_index[parameter][0, 0])])], ["p"], ["T"])
    return functions


def _build_into(nlp: Nlp, backend: Backend, directory: Path, source_name: str,
                compile_and_run: bool, smoke: bool = True,
                library_only: bool = False) -> BuildReport:
    start = time.perf_counter()
    real = "float" if nlp.problem.precision == "single" else "double"
    code = codegen.generate(nlp.problem.name, {**backend.functions(nlp), **common_functions(nlp)},
                            directory, real)
    for name in backend.runtime:  # the runtime is copied as it is
        shutil.copyfile(backend.runtime_folder / name, directory / name)
    for name in BOARD_FILES:  # so that `make TARGET=cortex-m4f BOARD=mps2` works in any folder
        shutil.copyfile(BOARDS / name, directory / name)
    view_ = view(nlp, code, source_name, backend)
    targets = [t for t in TARGETS if t == "c" or t in nlp.problem.export]
    render_targets(view_, targets, directory)
    report = BuildReport(directory, generate_time=time.perf_counter() - start,
                         solver=backend.name)
    if compile_and_run and library_only:
        start = time.perf_counter()
        report.reused = _make_here(directory, nlp.problem.name, view_,
                                   [f"lib{nlp.problem.name}.so"])
        report.compile_time = time.perf_counter() - start
    elif compile_and_run and nlp.problem.machine != "native":
        _build_for(MACHINES[nlp.problem.machine], nlp.problem.name, directory, report, smoke)
    elif compile_and_run:
        start = time.perf_counter()
        report.reused = _make_here(directory, nlp.problem.name, view_)
        for version in fmu.fmi_versions(targets):  # the archive holds the compiled binary
            fmu.package(nlp, directory, version, view_["library_sources"])
        report.compile_time = time.perf_counter() - start
        _smoke_runs(nlp.problem.name, directory, targets if smoke else [], report)
    # what the folder's Makefile makes is ours too, even when the user ran make later
    products = toolchain.make_products(nlp.problem.name, directory, view_["library_sources"])
    files = sorted({p.name for p in directory.iterdir()} | set(products) | {MANIFEST})
    # the fingerprint of a build that did all it should: a later build of the same inputs
    # is then up to date (one whose smoke run did not solve is not)
    done = not report.not_solved
    (directory / MANIFEST).write_text(json.dumps(
        {**manifest(nlp, code, view_), "files": files, "inputs": list(nlp.problem.inputs),
         "inputs_sha256": fingerprint(nlp.problem, compile_and_run) if done else ""},
        indent=2, sort_keys=True) + "\n")
    report.files = {p.name: p.stat().st_size for p in sorted(directory.iterdir())
                    if p.is_file() and p.suffix != ".o"}
    return report


def _smoke_runs(name: str, directory: Path, targets: list[str], report: BuildReport) -> None:
    """The targets' hello worlds and the probe of the controller's size, side by side: each
    waits on a program of its own, the Python hello world's start-up the longest (the cart
    pendulum's three took 0.24 s one after the other, 0.13-0.19 s so)."""
    steps = [step for target in targets for step in TARGETS[target].after_compile]
    with ThreadPoolExecutor(max_workers=len(steps) + 1) as pool:
        size = pool.submit(machines.struct_size, directory, name, MACHINES["native"])
        runs = [pool.submit(AFTER_COMPILE[step], directory, name) for step in steps]
        for run in runs:
            try:
                language, output_text = run.result()
            except SolverFailure as failure:  # the folder is fine; its solver did not solve
                report.not_solved = report.not_solved or str(failure)
                continue
            report.hello_world[language] = output_text
        report.static_memory = size.result()
    _compare_hello_worlds(report)


def _build_for(machine: MachineInfo, name: str, directory: Path, report: BuildReport,
               smoke: bool) -> None:
    """A cross build: the library and the C hello world made for the machine, what they take
    there, and the hello world run under QEMU where it is installed (the Python one needs
    the machine's Python: not run)."""
    machines.require_toolchain(machine)
    start = time.perf_counter()
    toolchain.make(directory, arguments=machines.make_arguments(machine))
    report.compile_time = time.perf_counter() - start
    footprint = machines.footprint(directory, name, machine)
    report.static_memory = footprint.controller
    report.footprint = footprint.lines(machine)
    prefix = machines.qemu_prefix(machine)
    if not smoke:
        return
    if prefix is None:
        report.machine_note = (f"the hello world was not run: {machine.qemu[0]} is not "
                               f"installed (apt-get install {machines.qemu_package(machine)})")
        return
    try:
        output = toolchain.run_hello_world_c(directory, name, prefix)
    except SolverFailure as failure:
        report.not_solved = str(failure)
        return
    report.hello_world["c"] = output
    counted = machines.instructions(output) if machine.bare_metal else None
    report.machine_note = f"the hello world ran under {' '.join(prefix[:3])}" + (
        f": {counted[0]:,d} instructions for the first solve, {counted[1]:,d} for a later "
        "one (the median; QEMU's -icount)" if counted else "")
    _compare_hello_worlds(report)


def _compare_hello_worlds(report: BuildReport) -> None:
    """The smoke run's verdict on the library: the first solve succeeded, the same in C as
    through the Python bindings. A later step of the demo's closed loop that fails is the
    MPC's matter, reported as a note."""
    runs = {language: toolchain.hello_steps(text)
            for language, text in report.hello_world.items()}
    firsts = {language: steps[0] for language, steps in runs.items() if steps}
    if len(firsts) == 2:
        (_, a), (_, b) = firsts.items()
        if abs(a.objective - b.objective) > 1e-5 * (1 + abs(a.objective)):
            raise BuildError(["hello worlds"], 1, f"the first solve differs between C and "
                             f"Python: objective {a.objective} against {b.objective}")
    for steps in runs.values():
        failed = [(s.step, s.status) for s in steps if s.status not in (0, 7)]
        if failed:
            k, status = failed[0]
            report.loop_note = (f"the hello world's closed loop did not solve step {k} "
                                f"(status {status}); its first solve did, so the library works")
            break


# the steps a target runs once the folder is compiled: (folder, name) -> (label, output)
AFTER_COMPILE = {
    "hello_world_c": lambda directory, name: ("c", toolchain.run_hello_world_c(directory, name)),
    "hello_world_python": lambda directory, name: (
        "python", toolchain.run_hello_world_python(directory, name)),
}
