"""A closed loop in Python: the MPC solved by CasADi, the model over one sample time as plant.

It follows the exported C API step for step: the first solve starts fresh (the problem's
guess), every later one hot-starts from the previous solution and its multipliers, and the
measured state goes in through the x_current parameter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from impactc.nlp import Nlp
from impactc.solve import Solver, SolveResult
from impactc.transcription.assembly import guess_trajectories


@dataclass
class LoopResult:
    X: np.ndarray  # nx x (steps + 1): the plant's states
    U: np.ndarray  # nu x steps: the applied controls
    results: list[SolveResult]


class Controller:
    """The MPC with the C API's start semantics, in CasADi."""

    def __init__(self, nlp: Nlp, p: np.ndarray | None = None):
        if not nlp.problem.x_current:
            raise ValueError(f"problem '{nlp.problem.name}' has no x_current parameter")
        self.nlp = nlp
        self.solver = Solver(nlp)
        self.p = nlp.p_default.copy() if p is None else np.array(p, dtype=float)
        self.last: SolveResult | None = None

    def set_x_current(self, x: np.ndarray) -> None:
        index = self.nlp.p_index[self.nlp.problem.x_current]
        self.p[index.ravel()] = np.asarray(x, dtype=float)

    def solve(self) -> SolveResult:
        if self.last is None:
            result = self.solver.solve(self.p)
        else:
            lam = (self.last.lam_w, self.last.lam_g) if self.last.lam_w is not None else None
            result = self.solver.solve(self.p, w0=self.last.w, lam=lam)
        self.last = result
        return result


def plant_step(nlp: Nlp, x: np.ndarray, u: np.ndarray, p: np.ndarray,
               T: float | None = None) -> np.ndarray:
    """The model over one sample time T/N, as the C API's simulate does it."""
    ps0 = p[nlp.stage_index[:, 0]] if nlp.stage_index.size else np.zeros(0)
    _, _, Z0 = guess_trajectories(nlp.problem, nlp.N)
    horizon = nlp.problem.horizon
    if T is None:
        T = horizon.value if horizon.kind == "fixed" else \
            float(p[nlp.p_index[horizon.parameter][0, 0]]) if horizon.kind == "parameter" \
            else horizon.guess
    xf, _, _ = nlp.simulator(x, u, Z0[:, 0], ps0, 0.0, T)
    return np.array(xf).ravel()


def closed_loop(nlp: Nlp, x0: Any, steps: int, p: np.ndarray | None = None) -> LoopResult:
    controller = Controller(nlp, p)
    x = np.asarray(x0, dtype=float)
    X, U, results = [x], [], []
    for _ in range(steps):
        controller.set_x_current(x)
        result = controller.solve()
        results.append(result)
        u = result.U[:, 0]
        T = result.T if nlp.problem.horizon.kind == "free" else None
        x = plant_step(nlp, x, u, controller.p, T)
        X.append(x)
        U.append(u)
    return LoopResult(np.array(X).T, np.array(U).T, results)
