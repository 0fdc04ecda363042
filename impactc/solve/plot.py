"""--plot: states and controls against time, labelled with names and units."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from impactc.solve.solver import SolveResult
from impactc.transcription.nlp import Nlp


def plot_solution(nlp: Nlp, result: SolveResult, path: str | Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model, N = nlp.problem.model, nlp.N
    t = np.linspace(0, result.T, N + 1)
    panels = [(v, result.X[i], "state") for i, v in enumerate(model.states)]
    panels += [(v, result.U[i], "control") for i, v in enumerate(model.controls)]
    panels += [(v, result.Z[i], "algebraic") for i, v in enumerate(model.algebraic)]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(7, 1.8 * len(panels) + 0.6),
                             squeeze=False)
    for ax, (variable, values, kind) in zip(axes[:, 0], panels, strict=True):
        if kind == "control":
            ax.step(t, np.append(values, values[-1]), where="post", color="tab:orange")
        else:
            ax.plot(t, values, marker=".", color="tab:blue" if kind == "state" else "tab:green")
        ax.set_ylabel(axis_label(variable))
        ax.grid(True, alpha=0.3)
    save(fig, axes, f"{nlp.problem.name}: {result.status}, objective {result.objective:.6g}",
         path)


def axis_label(variable: Any) -> str:
    return f"{variable.name} [{variable.unit}]" if variable.unit else variable.name


def save(fig: Any, axes: Any, title: str, path: str | Path) -> None:
    """Time on the last axis, the title, and the PNG."""
    import matplotlib.pyplot as plt
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
