"""The sqpmethod + qrqp backend's solver graph: one CasADi sqpmethod iteration as a Function.

The exported C loops this generated step, and the Python solve loops the very same graph, so
that both give the same iterates.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from impactc.transcription.nlp import Nlp

# Expanding the NLP into one SX graph makes the generated solver faster but unrolls the
# horizon: worth it while the expanded problem is small.
EXPAND_LIMIT = 10_000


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

