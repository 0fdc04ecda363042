"""The solvers an exported controller can carry: one object each says which functions CasADi
generates for it, which runtime files are copied, and which solve code the C API wraps.

    sqpmethod     CasADi's sqpmethod with qrqp, generated as one graph over the flat Nlp
    impactc_sqp   impactc's own structure-exploiting SQP (export/runtime/), generated
                  per stage class

A further backend (an ADMM, an explicit MPC) is one more module and one more entry here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.export.codegen import GeneratedCode
from impactc.transcription.nlp import Nlp


@dataclass(frozen=True)
class Backend:
    name: str
    fits: Callable[[Nlp], list[str]]  # why the problem does not fit it (empty: it fits)
    functions: Callable[[Nlp], dict[str, ca.Function]]  # role -> <prefix>_cg_<role>
    view: Callable[[Nlp, GeneratedCode], dict[str, Any]]  # the backend's template values
    runtime: tuple[str, ...]  # files copied from export/runtime/ as they are
    template: str  # c/backends/<template>.h.j2 (its memory) and .c.j2 (its solve)


def _backends() -> dict[str, Backend]:
    from impactc.export.backends import impactc_sqp, sqpmethod
    return {"impactc_sqp": impactc_sqp.BACKEND, "sqpmethod": sqpmethod.BACKEND}


def backend_for(nlp: Nlp) -> tuple[Backend, str]:
    """The backend an export uses, and a note when it is not the solver the file names:
    the problem's solver when it is exportable; for any other solver impactc_sqp where the
    problem fits it, sqpmethod + qrqp otherwise (saying why)."""
    backends = _backends()
    config = nlp.problem.solver
    position = config.position or Position(nlp.problem.file, 1, 1)
    if not nlp.problem.model.self_contained:
        raise ProblemError([Diagnostic(position, "the model is an FMU: its binary is needed "
                                       "at run time, so its C code can never stand alone; "
                                       "solve it in Python with any solver")])
    if config.name == "impactc_sqp":
        reasons = backends["impactc_sqp"].fits(nlp)
        if reasons:
            raise ProblemError([Diagnostic(position, f"impactc_sqp cannot export this "
                                           f"problem: {r}") for r in reasons])
        return backends["impactc_sqp"], ""
    if config.name == "sqpmethod":
        reasons = backends["sqpmethod"].fits(nlp)
        if reasons:
            raise ProblemError([Diagnostic(position, f"{r}; export with impactc_sqp, or with "
                                           "sqpmethod and qpsol qrqp") for r in reasons])
        return backends["sqpmethod"], ""
    reasons = backends["impactc_sqp"].fits(nlp)
    if not reasons:
        return backends["impactc_sqp"], (f"the solver '{config.name}' cannot be exported as "
                                         "self-contained C: exporting impactc_sqp")
    return backends["sqpmethod"], (f"the solver '{config.name}' cannot be exported and "
                                   f"impactc_sqp does not fit ({'; '.join(reasons)}): "
                                   "exporting sqpmethod with qrqp")
