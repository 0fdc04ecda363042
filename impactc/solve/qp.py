"""Is the transcribed problem a QP? Checked on IR 1, so that a refusal names the culprit.

A problem is a QP when its dynamics are linear, its objective terms quadratic and its
constraints linear in the states, controls and algebraic states, and T is not free. With
linear dynamics, every method's discretization keeps that structure.
"""

from __future__ import annotations

import casadi as ca

from impactc.diagnostics import Diagnostic, Position
from impactc.frontend.problem import Problem


def nonlinear_terms(problem: Problem) -> list[Diagnostic]:
    """Why the problem is not a QP: one diagnostic per nonlinear part, with its position."""
    model = problem.model
    here = Position(problem.file, 1, 1)
    if model.symbolic is not ca.SX:
        return [Diagnostic(here, f"the model's equations come from an external "
                                 f"{model.external} and are not known to be linear")]
    v = ca.vertcat(model.x, model.u, model.z,
                   *([problem.previous] if problem.previous is not None else []))
    found = []
    if problem.horizon.kind == "free":
        found.append(Diagnostic(here, "a free end time T makes the problem nonlinear"))
    for i, state in enumerate(model.states):
        if not ca.is_linear(model.ode[i], v):
            found.append(Diagnostic(_at(model.ode_positions, i, here),
                                    f"the {'next state' if model.discrete else 'ODE'} of "
                                    f"'{state.name}' is nonlinear: {model.ode[i]}"))
    for i in range(model.nz):
        if not ca.is_linear(model.alg[i], v):
            found.append(Diagnostic(_at(model.alg_positions, i, here),
                                    f"algebraic equation {i} is nonlinear: {model.alg[i]}"))
    for term in problem.objective:
        if not ca.is_quadratic(term.expr, v):
            found.append(Diagnostic(term.position, f"the {term.kind} objective term "
                                    f"'{term.text}' is not quadratic"))
    for c in problem.constraints:
        if not ca.is_linear(c.expr, v):
            found.append(Diagnostic(c.position, f"the constraint '{c.text}' is nonlinear"))
    return found


def _at(positions: tuple[Position, ...], i: int, default: Position) -> Position:
    return positions[i] if i < len(positions) else default
