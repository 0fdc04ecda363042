"""The problem file's guess on the grid, and as each stage's vectors."""

from __future__ import annotations

import numpy as np

from impactc.frontend.problem import Problem
from impactc.transcription.stage_ocp import StageClass


def guess_trajectories(problem: Problem, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The problem file's guess on the grid: X (nx, N+1), U (nu, N), Z (nz, N+1)."""
    model = problem.model
    guesses = {g.name: g for g in problem.initial_guess}

    def trajectory(variables: tuple, stages: int) -> np.ndarray:
        out = np.zeros((len(variables), stages))
        for i, v in enumerate(variables):
            g = guesses.get(v.name)
            if g is not None:
                out[i] = g.values
        return out

    return (trajectory(model.states, N + 1), trajectory(model.controls, N),
            trajectory(model.algebraic, N + 1))


def stage_guess(problem: Problem, c: StageClass, k: int, X: np.ndarray, U: np.ndarray,
                 Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    N = X.shape[1] - 1
    x, u = np.zeros(c.nx), np.zeros(c.nu)
    mid = (X[:, k] + X[:, min(k + 1, N)]) / 2  # collocation points start mid-interval
    values = {"x": X[:, k], "T": np.array([problem.horizon.guess]), "up": U[:, max(k - 1, 0)],
              "u": U[:, min(k, N - 1)], "z": Z[:, k], "z_next": Z[:, N]}
    for b in c.x_blocks + c.u_blocks:
        if b.kind in values:
            value = values[b.kind]
        elif b.kind == "s":  # slacks start at zero: the constraint as if it held
            value = np.zeros(b.size)
        elif b.kind == "zc":
            value = np.repeat(Z[:, k:k + 1], b.shape[1], axis=1)
        else:  # xc, xe
            value = np.repeat(mid[:, None], b.shape[1], axis=1)
        target = x if b in c.x_blocks else u
        target[b.offset: b.offset + b.size] = np.asarray(value, dtype=float).ravel(order="F")
    return x / np.array(c.x_scale), u / np.array(c.u_scale)
