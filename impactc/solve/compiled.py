"""impactc_sqp in Python: the exported C itself, compiled once into a cache and called through
its Python bindings, so that a quick solve shows the deployed iterates.

The cache is $IMPACTC_CACHE, else $XDG_CACHE_HOME/impactc, else ~/.cache/impactc: a folder per
key. The key hashes what changes the exported C (the stage functions, names and sizes, the
Hessian, impactc's version and runtime, the compiler and its flags) and nothing the C takes at
run time: parameter values, the start and the run-time options go through the C API, so that
`--set` and `--option print_level=1` reuse an entry. An entry is built in a temporary folder
and renamed into place under a lock (two solves at once build it once), checked against its
checksums before it is loaded (a damaged one is rebuilt), and the least recently used entries
go when the cache grows beyond $IMPACTC_CACHE_MB megabytes (default 512).
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib.util
import json
import os
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from impactc import __version__
from impactc.errors import EnvironmentProblem
from impactc.export.build import build, file_lock
from impactc.export.fingerprint import code_hash, compiler_identity
from impactc.export.render import class_name
from impactc.export.user_cache import cache_root
from impactc.transcription.nlp import Nlp

# the C API's status codes (see the exported header) as the solver's own status
C_STATUS = {0: "solved", 1: "Maximum_Iterations_Exceeded", 2: "not_finite",
            3: "solver_error", 4: "infeasible", 5: "line_search_failed",
            6: "Maximum_CpuTime_Exceeded", 7: "rti_step", 8: "not_converged"}

# the options that change the generated C; every other option is set at run time
STRUCTURAL_OPTIONS = ("hessian",)
DEFAULT_LIMIT_MB = 512


def cache_key(nlp: Nlp) -> str:
    digest = hashlib.sha256()

    def add(part: Any) -> None:
        digest.update(str(part).encode())
        digest.update(b"\0")

    ocp, problem = nlp.stages, nlp.problem
    for c in ocp.classes:
        for f in (c.dynamics, c.cost, c.constraints, c.bounds):
            add(f.serialize() if f is not None else "-")
    add(list(ocp.class_of))
    add(nlp.simulator.serialize())
    model = problem.model
    for variables in (model.states, model.controls, model.algebraic):
        add([(v.name, v.scale) for v in variables])
    add([(p.name, p.shape, p.grid) for p in problem.parameters])
    add((problem.name, problem.x_current, problem.horizon.kind, repr(nlp.method),
         problem.precision))
    options = problem.solver.options
    add([(k, options.get(k)) for k in STRUCTURAL_OPTIONS])
    for part in (__version__, code_hash(), compiler_identity()):
        add(part)
    return digest.hexdigest()[:24]


def run_time_options(nlp: Nlp) -> dict[str, float]:
    """Every solver option the C API sets at run time (booleans as 0 and 1), defaults
    included: a cached entry's built-in values are those of whichever solve built it."""
    from impactc.export.backends.impactc_sqp import options_of
    return {k: float(v) for k, v in options_of(nlp).items() if k not in STRUCTURAL_OPTIONS}


def _checksums(folder: Path, name: str) -> dict[str, str]:
    """The files a solve loads, hashed: a truncated library must never be loaded (SIGBUS)."""
    return {f: hashlib.sha256((folder / f).read_bytes()).hexdigest()
            for f in (f"lib{name}.so", f"{name}.py")}


def _intact(folder: Path, record: Path, name: str) -> bool:
    try:
        return json.loads(record.read_text()).get("checksums") == _checksums(folder, name)
    except (OSError, ValueError, AttributeError):
        return False


def compiled_folder(nlp: Nlp) -> Path:
    """The problem's exported folder in the cache, built (the shared library and its bindings)
    if it is not there or is damaged."""
    root = cache_root()
    name = nlp.problem.name
    entry = f"{name}-{cache_key(nlp)}"
    folder, record = root / entry, root / f"{entry}.json"
    try:
        root.mkdir(parents=True, exist_ok=True)
        with file_lock(root / f"{entry}.lock"):
            if not _intact(folder, record, name):
                _build_entry(nlp, root, folder, record)
            os.utime(record)  # the last use, for the eviction
        _evict(root, keep=entry)
    except OSError as err:
        raise EnvironmentProblem(f"the compiled cache {root} cannot be written: "
                                 f"{err.strerror or err} (set IMPACTC_CACHE to another "
                                 "folder)") from None
    return folder


def _build_entry(nlp: Nlp, root: Path, folder: Path, record: Path) -> None:
    exported = replace(nlp, problem=replace(nlp.problem, export=("c", "python")))
    scratch = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=root))
    try:
        build(exported, scratch / "entry", Path(nlp.problem.file).name, library_only=True)
        record.unlink(missing_ok=True)
        shutil.rmtree(folder, ignore_errors=True)
        os.rename(scratch / "entry", folder)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    record.write_text(json.dumps({"checksums": _checksums(folder, nlp.problem.name)}))


def _evict(root: Path, keep: str) -> None:
    """The least recently used entries out until the cache fits its limit; an entry another
    process holds locked stays."""
    try:
        limit = float(os.environ.get("IMPACTC_CACHE_MB", DEFAULT_LIMIT_MB)) * 1e6
    except ValueError:
        limit = DEFAULT_LIMIT_MB * 1e6
    entries = sorted((r.stat().st_mtime, r.with_suffix("")) for r in root.glob("*.json"))
    sizes = {folder: sum(f.stat().st_size for f in folder.glob("*") if f.is_file())
             for _, folder in entries if folder.is_dir()}
    total = sum(sizes.values())
    for _, folder in entries:
        if total <= limit:
            break
        if folder.name == keep or folder not in sizes:
            continue
        with open(root / f"{folder.name}.lock", "a") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            (root / f"{folder.name}.json").unlink(missing_ok=True)
            shutil.rmtree(folder, ignore_errors=True)
            total -= sizes[folder]
            fcntl.flock(handle, fcntl.LOCK_UN)


def load_bindings(folder: Path, name: str) -> Any:
    """The bindings module of an exported folder, once per folder per process; it writes no
    __pycache__ into the folder."""
    tag = hashlib.sha256(str(folder.resolve()).encode()).hexdigest()[:16]
    module_name = f"impactc_compiled_{name}_{tag}"
    module = sys.modules.get(module_name)
    if module is None:
        spec = importlib.util.spec_from_file_location(module_name, folder / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        writes, sys.dont_write_bytecode = sys.dont_write_bytecode, True
        try:
            spec.loader.exec_module(module)
        finally:
            sys.dont_write_bytecode = writes
        sys.modules[module_name] = module
    return module


def load_controller(folder: Path, name: str, verbose: bool = False) -> Any:
    """A controller of the exported folder, through its bindings module."""
    return getattr(load_bindings(folder, name), class_name(name))(verbose=verbose)


class CompiledBackend:
    """One exported controller, built or loaded at its first solve; its own memory carries a
    hot start from solve to solve."""

    def __init__(self, nlp: Nlp):
        self.nlp = nlp
        self._m: Any = None

    @property
    def m(self) -> Any:
        if self._m is None:
            options = run_time_options(self.nlp)
            self._m = load_controller(compiled_folder(self.nlp), self.nlp.problem.name,
                                      bool(options.get("print_level", 0)))
            for key, value in options.items():
                self._m.set_option(key, value)
        return self._m

    def solve(self, w0: np.ndarray | None, p: np.ndarray, hot: bool) -> tuple[Any, ...]:
        """(w, the solver's status, iterations, lam_w, lam_g): a hot start from the
        controller's own last solution, else from w0 (the problem's guess if None)."""
        m = self.m
        m.set("p", p)
        if hot:
            m.hotstart()
        else:
            m.set_stages(self.stage_vector(self.nlp.w0 if w0 is None else w0))
        status = m.solve()
        w = m.stages()[self.nlp.w_from_stages]
        lam_w, lam_g = self.nlp.multipliers_from_stages(m.multipliers())
        return (w, C_STATUS.get(status, f"status {status}"), int(m.stats["iterations"]), lam_w,
                lam_g)

    def stage_vector(self, w: np.ndarray) -> np.ndarray:
        """The solver's stage vectors [x_0 u_0 ... x_N u_N] of a point w: its entries where w
        holds them, a free T in every stage's copy of it."""
        ocp, nlp = self.nlp.stages, self.nlp
        vector = np.concatenate([np.concatenate([x, u]) for x, u in ocp.guess])
        vector[nlp.w_from_stages] = w
        if nlp.T_index >= 0:
            position = 0
            for k in range(ocp.N + 1):
                c = ocp.stage(k)
                block = c.block("T")
                if block is not None:
                    vector[position + block.offset] = w[nlp.T_index]
                position += c.nx + c.nu
        return vector
