"""impactc_sqp in Python: the exported C itself, compiled once per problem into a cache and
called through its Python bindings, so that a quick solve shows the deployed iterates.

The cache is $IMPACTC_CACHE, or ~/.cache/impactc; a folder per problem, keyed by the problem's
hash, its method, impactc's version and the C compiler.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from impactc import __version__
from impactc.export.build import build
from impactc.export.fingerprint import code_hash
from impactc.export.render import class_name
from impactc.transcription.nlp import Nlp

# the C API's status codes (see the exported header) as the solver's own status
C_STATUS = {0: "solved", 1: "Maximum_Iterations_Exceeded", 2: "not_finite",
            3: "solver_error", 4: "qp_infeasible", 5: "line_search_failed",
            6: "Maximum_CpuTime_Exceeded", 7: "rti_step", 8: "not_converged"}


def cache_root() -> Path:
    configured = os.environ.get("IMPACTC_CACHE")
    return Path(configured) if configured else Path.home() / ".cache" / "impactc"


def cache_key(nlp: Nlp) -> str:
    digest = hashlib.sha256()
    problem = nlp.problem
    for part in (problem.source_hash, repr(nlp.method), repr(problem.solver.options),
                 __version__, code_hash(), os.environ.get("CC", "cc"),
                 os.environ.get("CFLAGS", "")):
        digest.update(part.encode())
    return digest.hexdigest()[:20]


def compiled_folder(nlp: Nlp) -> Path:
    """The problem's exported folder in the cache, built (C and Python only) if it is not."""
    folder = cache_root() / f"{nlp.problem.name}-{cache_key(nlp)}"
    library = folder / f"lib{nlp.problem.name}.so"
    if not (library.is_file() and (folder / "manifest.json").is_file()):
        exported = replace(nlp, problem=replace(nlp.problem, export=("c", "python")))
        build(exported, folder, Path(nlp.problem.file).name, compile_and_run=True,
              smoke=False)
    return folder


def load_controller(folder: Path, name: str, verbose: bool = False) -> Any:
    """A controller of the exported folder, through its bindings module."""
    spec = importlib.util.spec_from_file_location(f"impactc_compiled_{folder.name}",
                                                  folder / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = sys.modules.get(spec.name)
    if module is None:
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    return getattr(module, class_name(name))(verbose=verbose)


class CompiledBackend:
    """One exported controller; its own memory carries a hot start from solve to solve."""

    def __init__(self, nlp: Nlp):
        self.nlp = nlp
        self.folder = compiled_folder(nlp)
        verbose = bool(nlp.problem.solver.options.get("print_level", 0))
        self.m = load_controller(self.folder, nlp.problem.name, verbose)

    def solve(self, w0: np.ndarray | None, p: np.ndarray, hot: bool) -> tuple[Any, ...]:
        """(w, the solver's status, iterations): a hot start from the controller's own last
        solution, else from w0's trajectories (the problem's guess if None)."""
        self.m.set("p", p)
        if hot:
            self.m.hotstart()
        elif w0 is None:
            self.m.freshstart()
        else:
            self._set_guess(w0, p)
        status = self.m.solve()
        w = self.m.stages()[self.nlp.w_from_stages]
        return w, C_STATUS.get(status, f"status {status}"), int(self.m.stats["iterations"])

    def _set_guess(self, w0: np.ndarray, p: np.ndarray) -> None:
        functions = self.nlp.functions()
        X, U, Z, T = (np.array(v) for v in functions["trajectories"](w0, p))
        self.m.set("x_initial_guess", X.reshape(self.nlp.problem.model.nx, -1, order="F"))
        if U.size:
            self.m.set("u_initial_guess", U.reshape(self.nlp.problem.model.nu, -1, order="F"))
        if Z.size:
            self.m.set("z_initial_guess", Z.reshape(self.nlp.problem.model.nz, -1, order="F"))
        if self.nlp.problem.horizon.kind == "free":
            self.m.set("T", float(np.ravel(T)[0]))
        self.m.coldstart()
