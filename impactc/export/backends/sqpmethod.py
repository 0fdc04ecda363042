"""The sqpmethod + qrqp backend: one CasADi sqpmethod iteration over the flat Nlp, generated.

The exported C loops this generated step, and the Python solve loops the very same graph, so
that both give the same iterates. A generated residual function then checks the point the
loop stopped at: success only when impactc's tolerances are met.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from impactc.export.backends import Backend
from impactc.export.codegen import GeneratedCode, expanded, renamed
from impactc.registries import QPSOLS, solver_options
from impactc.transcription.nlp import Nlp
from impactc.transcription.optimality import TOLERANCES, residual_function

# Expanding the NLP into one SX graph makes the generated solver faster but unrolls the
# horizon: worth it while the expanded problem is small.
EXPAND_LIMIT = 10_000


# what each status of the exported solve means (the header and the README list them)
STATUSES = (
    ("IMPACT_SUCCESS", 0, "solved: a step changed nothing, and the KKT residuals are within "
     "the tolerances"),
    ("IMPACT_MAX_ITER", 1, "stopped after max_iter iterations without converging"),
    ("IMPACT_NOT_FINITE", 2, "a parameter, the start or an iterate became NaN or infinite"),
    ("IMPACT_SOLVER_ERROR", 3, "a generated function failed"),
    ("IMPACT_NOT_CONVERGED", 8, "a step changed nothing at a point that fails the residual "
     "check (its QP failed)"),
)

def expand_for_export(nlp: Nlp, options: dict[str, Any]) -> bool:
    """The solver option 'expand' if given; else expand a small SX problem, keep a large one
    mapped (each stage function generated once, called in a loop)."""
    if nlp.problem.model.symbolic is not ca.SX:
        return False
    if "expand" in options:
        return bool(options["expand"])
    try:
        size = ca.Function("nlp", [nlp.w, nlp.p], [nlp.f, nlp.g]).expand().n_instructions()
    except RuntimeError:  # a rootfinder (implicit integrator) does not expand
        return False
    return size <= EXPAND_LIMIT


def step_function(nlp: Nlp, options: dict[str, Any], expand: bool,
                  name: str = "sqp_step") -> ca.Function:
    """One sqpmethod iteration (it stops at once when the start point has converged)."""
    problem = {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}
    step_options = {**options, "max_iter": 1, "calc_lam_p": False, "expand": expand}
    return ca.nlpsol(name, "sqpmethod", problem, step_options)



def fits(nlp: Nlp) -> list[str]:
    qpsol = nlp.problem.solver.qpsol or "qrqp"
    if nlp.problem.solver.name == "sqpmethod" and not QPSOLS[qpsol].codegen:
        return [f"the QP solver '{qpsol}' cannot be exported as self-contained C"]
    return []


def functions(nlp: Nlp) -> dict[str, ca.Function]:
    prefix = nlp.problem.name
    expand = nlp.problem.model.symbolic is ca.SX
    config = nlp.problem.solver
    if config.name != "sqpmethod":  # exported in place of a solver that cannot be
        from dataclasses import replace
        config = replace(config, name="sqpmethod", qpsol="qrqp", options={},
                         qpsol_options={})
    options = solver_options(config, nlp)
    flat = nlp.functions()
    objective = ca.Function("objective", [nlp.w, nlp.p], [nlp.f], ["w", "p"], ["f"])
    residuals = residual_function(nlp)
    large = not expand_for_export(nlp, options)

    def maybe_expanded(f: ca.Function) -> ca.Function:
        return f if not expand or large else expanded(f)
    return {
        "step": step_function(nlp, options, expand_for_export(nlp, options),
                              name=f"{prefix}_cg_step"),
        "bounds": renamed(expanded(flat["bounds"]) if expand else flat["bounds"],
                          f"{prefix}_cg_bounds"),
        "trajectories": renamed(flat["trajectories"], f"{prefix}_cg_trajectories"),
        "simulate": renamed(nlp.simulator, f"{prefix}_cg_simulate"),
        "objective": renamed(expanded(objective) if expand else objective,
                             f"{prefix}_cg_objective"),
        "residuals": renamed(maybe_expanded(residuals), f"{prefix}_cg_residuals"),
    }


def _numbers(values: Any) -> str:
    flat = np.asarray(values, dtype=float).ravel()
    if flat.size == 0:
        return "0"
    return ", ".join("HUGE_VAL" if np.isinf(v) and v > 0 else "-HUGE_VAL" if np.isinf(v)
                     else repr(float(v)) for v in flat)


def _ints(values: Any) -> str:
    flat = np.asarray(values, dtype=int).ravel()
    return ", ".join(str(int(v)) for v in flat) if flat.size else "0"


def view(nlp: Nlp, code: GeneratedCode) -> dict[str, Any]:
    problem = nlp.problem
    config = problem.solver
    options = solver_options(config, nlp) if config.name == "sqpmethod" else {}
    xc = nlp.xc_index  # (N, nx, points) -> flattened (k, j, i), i fastest
    xc_flat = xc.transpose(0, 2, 1).reshape(-1) if xc.size else np.zeros(0, dtype=int)
    xc_stage = np.repeat(np.arange(xc.shape[0]), xc.shape[1] * xc.shape[2]) if xc.size \
        else np.zeros(0, dtype=int)
    qpsol = config.qpsol if config.name == "sqpmethod" else "qrqp"
    return {
        "nw": nlp.nw, "ng": nlp.ng, "max_iter": int(options.get("max_iter", 50)),
        "statuses": STATUSES,
        "solver_doc": f"sqpmethod with {qpsol}, generated by CasADi (self-contained C, libm "
                      "only)",
        "w_nominal": _numbers(nlp.w0), "x_index": _ints(nlp.x_index),
        "u_index": _ints(nlp.u_index), "z_index": _ints(nlp.z_index),
        "xc_index": _ints(xc_flat), "xc_stage": _ints(xc_stage), "xc_count": int(xc_flat.size),
        "T_index": nlp.T_index,
        "tolerances": {"primal": repr(TOLERANCES.primal), "dual": repr(TOLERANCES.dual),
                       "complementarity": repr(TOLERANCES.complementarity)},
        "c_sources": [code.source], "runtime_files": [],
        "solver_manifest": {"name": "sqpmethod", "qpsol": qpsol,
                            "max_iter": int(options.get("max_iter", 50))},
    }


BACKEND = Backend(name="sqpmethod", fits=fits, functions=functions, view=view, runtime=(),
                  template="sqpmethod")
