"""The stage-form IR: the optimal control problem as N + 1 stages, what a structure-exploiting
solver gets (and what the flat Nlp is assembled from).

Stage k = 0..N has a state vector x_k and a vector u_k of local variables (the controls, the
algebraic states of its grid point, a collocation interval's states, ...). Every stage belongs
to a class; the functions of a class are evaluated at each of its stages:

    dynamics     (x_k, u_k, ps_k) -> x_{k+1}             (every stage but the last)
    cost         (x_k, u_k, ps_k) -> l_k                  the objective is the sum of l_k
    constraints  (x_k, u_k, ps_k) -> c_k                  lg_k <= c_k <= ug_k
    bounds       (ps_k) -> (lbx, ubx, lbu, ubu, lg, ug)   bounds of x_k, u_k and c_k

ps_k, the stage parameters, stacks the values of every parameter at the grid points the
class reads (its own, and for the last interval also grid point N), then k/N.

At k = N a control keeps the value of the last interval, so whatever the problem evaluates at
k = N with a control or an algebraic state is evaluated in stage N - 1, on the state that its
dynamics predict (it equals x_N at a solution); z_N is one of stage N - 1's local variables.
A free end time T is a state with zero dynamics, free at k = 0.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from impactc.frontend.problem import Method, Problem


@dataclass(frozen=True)
class Block:
    """A named part of a stage vector: ``kind`` (x, up, T, u, z, z_next, xc, zc, xe, s) at
    ``offset``."""

    kind: str
    offset: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.shape else 1

    def indices(self) -> np.ndarray:
        return self.offset + np.arange(self.size).reshape(self.shape, order="F")


@dataclass(frozen=True)
class Composition:
    """A class's dynamics, cost and constraints with its integrator's steps' outputs as
    variables: cut (x, u, ps, Y) -> (x_next, l, g), Y = (y_1, ..., y_count) stacked, where
    y_j = step(a_j) and inputs (x, u, ps, Y) -> (a_1, ..., a_count), each the step's inputs
    stacked (a_j in y_{j-1} alone). The class's own functions are cut's at the steps'
    outputs; a derivative can follow the steps one by one (impactc_sqp's exact Hessian)."""

    step: ca.Function
    inputs: ca.Function
    cut: ca.Function


@dataclass(frozen=True)
class StageClass:
    name: str
    x_blocks: tuple[Block, ...]
    u_blocks: tuple[Block, ...]
    nx: int
    nu: int
    nx_next: int  # 0 for the last stage
    ng: int
    equality: tuple[bool, ...]  # which rows of the constraints are equalities
    points: tuple[int, ...]  # the grid points whose parameters ps_k stacks: k + each offset
    dynamics: ca.Function | None
    cost: ca.Function
    constraints: ca.Function
    bounds: ca.Function
    row_labels: tuple[str, ...] = ()  # what each constraint row is, for the dump
    # the soft constraints' slacks, the u block "s": (constraint, entry, side, at k = N) each
    slacks: tuple[tuple[int, int, str, bool], ...] = ()
    # the scale of every entry of x and u: the solver's variable is the physical one divided
    # by it (1 where the problem gives none)
    x_scale: tuple[float, ...] = ()
    u_scale: tuple[float, ...] = ()
    # what builds (x, u, ps) -> the cost's Gauss-Newton Hessian in (x, u) where it differs
    # from the cost's own Hessian: an integral term by an explicit integrator, whose states'
    # curvature in (x_k, u_k) it drops (J' H J at the quadrature's nodes); None elsewhere.
    # Built on demand (impactc_sqp alone takes it; it doubles the chain's transcription)
    gauss_newton: Callable[[], ca.Function] | None = None
    # the class's functions through its explicit integrator's steps, or None
    composition: Composition | None = None

    def block(self, kind: str) -> Block | None:
        for b in self.x_blocks + self.u_blocks:
            if b.kind == kind:
                return b
        return None


@dataclass(frozen=True)
class StageOcp:
    problem: Problem
    method: Method
    classes: tuple[StageClass, ...]
    class_of: tuple[int, ...]  # the class of stage k = 0..N
    p_index: dict[str, np.ndarray]  # parameter -> (copies, size) indices into p
    p_default: np.ndarray
    stage_index: np.ndarray  # (nps0, N+1): the p index of each parameter value at grid point k
    guess: tuple[tuple[np.ndarray, np.ndarray], ...]  # (x_k, u_k) of the problem file's guess
    guess_X: np.ndarray  # the guess on the grid: (nx, N+1), (nu, N), (nz, N+1)
    guess_U: np.ndarray
    guess_Z: np.ndarray
    simulator: ca.Function  # the model over one interval, (x0, u, z0, ps, t0, T) -> (xf, qf, zf)

    @property
    def N(self) -> int:
        return self.method.N

    @property
    def nps0(self) -> int:
        return int(self.stage_index.shape[0])

    def stage(self, k: int) -> StageClass:
        return self.classes[self.class_of[k]]

    def stage_parameter_index(self, k: int) -> np.ndarray:
        """The p indices that ps_k stacks (before k/N)."""
        points = [min(k + offset, self.N) for offset in self.stage(k).points]
        return np.concatenate([self.stage_index[:, j] for j in points]) if points else \
            np.zeros(0, dtype=int)

    def stage_parameters(self, k: int, p: Any) -> Any:
        """ps_k, as an expression of (or a value from) p."""
        index = self.stage_parameter_index(k).tolist()
        values = p[index] if index else (ca.DM(0, 1) if isinstance(p, np.ndarray) else
                                         type(p)(0, 1))
        return ca.vertcat(values, k / self.N)

    def dump(self) -> str:
        """What a structure-exploiting solver gets, stage class by stage class."""
        lines = [f"stage form of {self.problem.name}: N = {self.N}, "
                 f"{len(self.classes)} stage classes"]
        for c_index, c in enumerate(self.classes):
            stages = [k for k in range(self.N + 1) if self.class_of[k] == c_index]
            lines.append(f"  class {c.name}: stages {_ranges(stages)}")
            lines.append(f"    x ({c.nx}): " + ", ".join(f"{b.kind}{list(b.shape)}"
                                                         for b in c.x_blocks))
            lines.append(f"    u ({c.nu}): " + ", ".join(f"{b.kind}{list(b.shape)}"
                                                         for b in c.u_blocks))
            if c.dynamics is not None:
                lines.append(f"    dynamics -> x_next ({c.nx_next})")
            lines.append(f"    constraints ({c.ng}): " + ", ".join(c.row_labels))
            lines.append(f"    stage parameters: grid points k + {list(c.points)}, then k/N")
            lbx, ubx, lbu, ubu, lg, ug = (np.array(v, dtype=float).ravel() for v in c.bounds(
                self.stage_parameters(stages[0], self.p_default)))
            lines.append(f"    at stage {stages[0]} with the default parameters: "
                         f"x in {_interval(lbx, ubx)}, u in {_interval(lbu, ubu)}, "
                         f"constraints in {_interval(lg, ug)}")
        return "\n".join(lines)


def _interval(lower: np.ndarray, upper: np.ndarray) -> str:
    return "[" + ", ".join(f"{lo:g}..{hi:g}" if lo != hi else f"={lo:g}"
                           for lo, hi in zip(lower, upper, strict=True)) + "]"


def _ranges(stages: list[int]) -> str:
    if not stages:
        return "none"
    if stages == list(range(stages[0], stages[-1] + 1)) and len(stages) > 2:
        return f"{stages[0]}..{stages[-1]}"
    return ", ".join(map(str, stages))
