"""Which stage evaluates which term and constraint: a grid point's own, and those of grid
point N that need the last interval's control or algebraic state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from impactc.frontend.problem import Constraint, Problem


def grid_points(c: Constraint, N: int) -> list[int]:
    if c.at == "t0":
        return [0]
    if c.at == "tf":
        return [N]
    return [k for k in range(N + 1) if (k > 0 or c.include_first) and (k < N or c.include_last)]


@dataclass(frozen=True)
class Placement:
    """What one stage evaluates: its own grid point's terms and constraints, and (the last
    interval) grid point N's terms and constraints that need a control or algebraic state."""

    first: bool
    last: bool
    interval_end: bool  # the last interval: it also holds z_N and evaluates grid point N
    here: tuple[int, ...]  # constraint indices at this grid point
    next: tuple[int, ...]  # constraint indices at grid point N, evaluated here
    inner: tuple[int, ...] = ()  # constraint indices at this interval's inner points


class Placer:
    """Decides, for every grid point, which stage evaluates which term and constraint."""

    def __init__(self, problem: Problem, N: int):
        self.problem, self.N = problem, N
        m = problem.model
        self.uses_u = [self._depends(c.expr, m.u) for c in problem.constraints]
        self.uses_z = [self._depends(c.expr, m.z) for c in problem.constraints]
        self.only_u = [self._only_controls(i) for i in range(len(problem.constraints))]
        # a soft constraint's slacks are local variables: at k = N, where the last stage has
        # none, it is evaluated in stage N - 1 like one with a control
        self.in_interval = [u or z or c.soft is not None for u, z, c in
                            zip(self.uses_u, self.uses_z, problem.constraints, strict=True)]
        self.terminal_needs_interval = any(
            t.kind == "terminal" and (self._depends(t.expr, m.u) or self._depends(t.expr, m.z))
            for t in problem.objective)

    @staticmethod
    def _depends(expr: Any, symbol: Any) -> bool:
        return symbol.numel() > 0 and bool(ca.depends_on(expr, symbol))

    def _only_controls(self, i: int) -> bool:
        """A constraint of the controls alone (and parameters with one value per interval):
        at k = N it repeats the one at k = N - 1 and is left out there."""
        p, m = self.problem, self.problem.model
        c = p.constraints[i]
        if not self.uses_u[i]:
            return False
        others = [m.x, m.z, p.t] + [q.symbol for q in p.parameters if q.grid == "control+"]
        if p.horizon.kind == "free":
            others.append(p.T)
        return not any(self._depends(c.expr, s) for s in others)

    def placement(self, k: int) -> Placement:
        N, cons = self.N, self.problem.constraints
        here, nxt = [], []
        for i, c in enumerate(cons):
            points = grid_points(c, N)
            if k in points and k < N:
                here.append(i)
            if k == N and N in points and not self.in_interval[i]:
                here.append(i)
            if k == N - 1 and N in points and self.in_interval[i]:
                if not (self.only_u[i] and N - 1 in points):
                    nxt.append(i)
        interval_end = k == N - 1 and bool(nxt or self.problem.model.nz or
                                           self.terminal_needs_interval)
        # a `grid: integrator` constraint at the points inside interval k (all_but_last: not
        # inside the last one, as do-mpc has it)
        inner = tuple(i for i, c in enumerate(cons) if c.grid == "integrator" and k < N and
                      not (c.intervals == "all_but_last" and k == N - 1))
        return Placement(k == 0, k == N, interval_end, tuple(here), tuple(nxt), inner)

    def name(self, placement: Placement) -> str:
        parts = ["first" if placement.first else ""] + \
            ["last" if placement.last else ""] + \
            ["last_interval" if placement.interval_end else ""]
        return "+".join(p for p in parts if p) or "middle"
