"""What every transcription shares: the point functions and the parameter layout.

A point function evaluates IR 1 expressions at one grid point. Its inputs are always
(x, u, z, ps, t, T): ps stacks every parameter's value at that grid point, so that one
Function serves all grid points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from impactc.frontend.problem import Problem


@dataclass(frozen=True)
class Stage:
    problem: Problem
    symbolic: Any  # ca.SX or ca.MX: the type of the IR's symbols
    ps: Any  # the stage parameter vector, stacked from the IR's parameter symbols
    rhs: ca.Function  # (x, u, z, ps, t, T) -> (ode, alg, quad)

    @property
    def nx(self) -> int:
        return self.problem.model.nx

    @property
    def nz(self) -> int:
        return self.problem.model.nz

    @property
    def nu(self) -> int:
        return self.problem.model.nu

    def inputs(self) -> list[Any]:
        m = self.problem.model
        return [m.x, m.u, m.z, self.ps, self.problem.t, self.problem.T]

    def fresh_inputs(self, symbolic: Any = None) -> list[Any]:
        """New symbols shaped like the stage inputs (for building integrators)."""
        sym = symbolic or self.symbolic
        return [sym.sym(n, s.shape[0]) for n, s in zip(("x", "u", "z", "ps", "t", "T"),
                                                       self.inputs(), strict=True)]

    @property
    def previous(self) -> Any:
        """The symbol of previous(u), or an empty one when the problem has none."""
        p = self.problem
        return p.previous if p.previous is not None else self.symbolic.sym("previous_u", 0)

    def function(self, name: str, outputs: list[Any]) -> ca.Function:
        """IR 1 expressions at one point: (x, u, z, ps, t, T, u_previous) -> outputs."""
        return ca.Function(name, self.inputs() + [self.previous], outputs,
                           ["x", "u", "z", "ps", "t", "T", "up"],
                           [f"o{i}" for i in range(len(outputs))])


def make_stage(problem: Problem) -> Stage:
    model = problem.model
    symbolic = model.symbolic
    ps = ca.vertcat(*[ca.vec(p.symbol) for p in problem.parameters]) if problem.parameters \
        else symbolic(0, 1)
    integral = sum((t.expr for t in problem.objective if t.kind == "integral"), ca.DM(0))
    inputs = [model.x, model.u, model.z, ps, problem.t, problem.T]
    rhs = ca.Function("rhs", inputs, [model.ode, model.alg, integral],
                      ["x", "u", "z", "ps", "t", "T"], ["ode", "alg", "quad"])
    return Stage(problem, symbolic, ps, rhs)


@dataclass(frozen=True)
class ParameterLayout:
    """Where each parameter sits in the NLP parameter vector p, per grid copy."""

    index: dict[str, np.ndarray]  # name -> (copies, size)
    default: np.ndarray
    stage_index: np.ndarray  # (nps, N+1): p index of each stage parameter at each grid point


def parameter_layout(problem: Problem, N: int) -> ParameterLayout:
    index: dict[str, np.ndarray] = {}
    default: list[np.ndarray] = []
    offset = 0
    columns = []
    for p in problem.parameters:
        copies = p.copies(N)
        block = offset + np.arange(copies * p.size).reshape(copies, p.size)
        index[p.name] = block
        values = p.values if p.values.shape[0] == copies else np.tile(p.values[:1], (copies, 1))
        default.append(values.reshape(-1))
        offset += copies * p.size
        # the copy that holds at grid point k: a per-interval value stays on at k = N
        columns.append(np.array([block[min(k, copies - 1)] for k in range(N + 1)]).T)
    stage_index = np.vstack(columns) if columns else np.zeros((0, N + 1), dtype=int)
    flat = np.concatenate(default) if default else np.zeros(0)
    return ParameterLayout(index, flat, stage_index)


def over_grid(function: ca.Function, n: int, symbolic: Any) -> Any:
    """``function`` evaluated n times side by side: one loop in generated code (CasADi's map).

    The functions of an FMU are called n times right in the caller's graph instead: CasADi 3.8
    gets the derivatives of FMU calls wrong once they sit inside a mapped or wrapping Function
    (a gap constraint's Jacobian came out 0.71 where finite differences give 1)."""
    if n == 1:
        return function
    if symbolic is ca.SX:
        return function.map(n)

    def calls(*args: Any) -> list[Any]:
        results = [function.call([a[:, k] for a in args]) for k in range(n)]
        return [ca.horzcat(*[r[i] for r in results]) for i in range(function.n_out())]
    return calls
