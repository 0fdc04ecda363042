"""The solvers an exported controller can carry: one `Backend` each, declared in its own module
of this package and found there (a module with a `BACKEND`), so that a further backend (an ADMM,
an explicit MPC) is one more module and its templates, touching nothing else.

    sqpmethod     CasADi's sqpmethod with qrqp, generated as one graph over the flat Nlp
    impactc_sqp   impactc's own structure-exploiting SQP (export/runtime/), generated
                  per stage class

The C contract. A backend's templates live in `c/backends/` of its template folder:

    <name>_defines.h.j2   its #defines in <problem>.h (its sizes, its statuses' meanings)
    <name>_fields.h.j2    its fields of <problem>_struct (its memory: static, no heap)
    <name>.c.j2           in <problem>.c, after the pools: three functions that
                          c/backends/contract.c.j2 declares (the compiler checks them):
        static int backend_initialize(<problem>_struct* m);  0, or the struct is refused
        static int backend_solve(<problem>_struct* m);       an IMPACT_* status; success only
                                                             when the residuals were checked
        static int backend_objective(<problem>_struct* m, const double* x_traj,
                                     const double* u_traj, double* f);  0 or nonzero
    <name>_api.h.j2       (slot "api.h") its extra C API in <problem>.h; each function of it
                          is one `CFunction` of `c_api`, which the Python bindings wrap
    python/backends/<name>.py.j2  (slot "bindings") the bindings' methods over that API
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.export.codegen import GeneratedCode
from impactc.transcription.nlp import Nlp

TEMPLATES = Path(__file__).resolve().parent.parent / "templates"
RUNTIME = Path(__file__).resolve().parent.parent / "runtime"


@dataclass(frozen=True)
class CFunction:
    """One function of a backend's extra C API, as the ctypes bindings declare it: <problem>_
    <name>, its result and its arguments in the bindings' names (_P the struct, _S a string,
    _D a double array, _I an int array, or a ctypes type)."""
    name: str
    result: str
    arguments: tuple[str, ...]


@dataclass(frozen=True)
class Backend:
    name: str
    # the file's solvers that this backend exports as themselves
    solvers: tuple[str, ...]
    # whether it can stand in for a solver that cannot be exported; the first that fits wins
    stands_in: int  # preference (lower first); 0: never
    fits: Callable[[Nlp], list[str]]  # why the problem does not fit it (empty: it fits)
    functions: Callable[[Nlp], dict[str, ca.Function]]  # role -> <prefix>_cg_<role>
    view: Callable[[Nlp, GeneratedCode], dict[str, Any]]  # the backend's template values
    runtime: tuple[str, ...] = ()  # files copied as they are from `runtime_folder`
    # its own C translation units beside the API's, compiled side by side with it:
    # (template, output file; {name})
    units: tuple[tuple[str, str], ...] = ()
    slots: frozenset[str] = frozenset()  # optional templates: "api.h", "bindings"
    c_api: tuple[CFunction, ...] = ()
    templates: Path = TEMPLATES  # the folder holding its c/backends/ (and python/backends/)
    runtime_folder: Path = RUNTIME
    # what a note or an error says when the file's solver is refused by `fits`
    refusal: str = "{backend} cannot export this problem: {reason}"
    label: str = ""  # how a note names it, when not by its name


    def template_values(self) -> dict[str, Any]:
        """What every template knows of the backend."""
        return {"backend": self.name, "backend_slots": sorted(self.slots),
                "backend_api": [(f.name, f.result, f.arguments) for f in self.c_api]}


def backends() -> dict[str, Backend]:
    """Every backend of this package's modules (a module without BACKEND is a helper)."""
    found = {}
    for module in pkgutil.iter_modules(__path__):
        backend = getattr(importlib.import_module(f"{__name__}.{module.name}"), "BACKEND", None)
        if isinstance(backend, Backend):
            found[backend.name] = backend
    return dict(sorted(found.items()))


def exporting(solver: str) -> Backend | None:
    """The backend that exports this solver as itself, if any."""
    return next((b for b in backends().values() if solver in b.solvers), None)


def backend_for(nlp: Nlp) -> tuple[Backend, str]:
    """The backend an export uses, and a note when it is not the solver the file names: the
    backend of the problem's solver when there is one (refusing, saying why, where the problem
    does not fit it); for any other solver the first stand-in that fits, saying why."""
    config = nlp.problem.solver
    position = config.position or Position(nlp.problem.file, 1, 1)
    if not nlp.problem.model.self_contained:
        raise ProblemError([Diagnostic(position, "the model is an FMU: its binary is needed "
                                       "at run time, so its C code can never stand alone; "
                                       "solve it in Python with any solver")])
    own = exporting(config.name)
    if own is not None:
        reasons = own.fits(nlp)
        if reasons:
            raise ProblemError([Diagnostic(position, own.refusal.format(
                backend=own.name, reason=r)) for r in reasons])
        return own, ""
    refused = []
    for candidate in sorted((b for b in backends().values() if b.stands_in),
                            key=lambda b: b.stands_in):
        reasons = candidate.fits(nlp)
        if not reasons:
            why = f" ({'; '.join(refused)})" if refused else ""
            return candidate, (f"the solver '{config.name}' cannot be exported as "
                               f"self-contained C{why}: exporting "
                               f"{candidate.label or candidate.name}")
        refused.append(f"{candidate.name} does not fit: {'; '.join(reasons)}")
    raise ProblemError([Diagnostic(position, f"the solver '{config.name}' cannot be exported, "
                                   f"and no backend fits: {'; '.join(refused)}")])
