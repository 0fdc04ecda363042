"""The short text report of `impactc solve`."""

from __future__ import annotations

import numpy as np

from impactc.solve.solver import SolveResult
from impactc.transcription.nlp import Nlp


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def text_report(nlp: Nlp, result: SolveResult, rows: int = 11) -> str:
    problem, model = nlp.problem, nlp.problem.model
    lines = [
        f"problem    {problem.name} ({problem.file})",
        f"method     {nlp.method.type}, N={nlp.N}"
        + ("" if nlp.method.type == "direct_collocation" else
           f", {nlp.method.integrator} x{nlp.method.steps}"),
        f"solver     {result.solver}",
        f"status     {result.status} ({'success' if result.success else 'FAILED'}; "
        f"{result.solver} said {result.solver_status})",
        f"residuals  {result.residuals} (impactc's check)",
        f"objective  {result.objective:.10g}",
        f"iterations {'not reported' if result.iterations is None else result.iterations}",
        f"wall time  {result.t_wall * 1e3:.3f} ms",
        f"T          {result.T:.6g}" + (" (free)" if problem.horizon.kind == "free" else ""),
    ]
    first = ", ".join(f"{v.name} = {result.U[i, 0]:.6g}" for i, v in enumerate(model.controls))
    lines.append(f"u(0)       {first}")
    lines.append("")
    lines += _table(nlp, result, rows)
    return "\n".join(lines)


def _table(nlp: Nlp, result: SolveResult, rows: int) -> list[str]:
    model, N = nlp.problem.model, nlp.N
    columns = [("t [s]", np.linspace(0, result.T, N + 1))]
    columns += [(_label(v.name, v.unit), result.X[i]) for i, v in enumerate(model.states)]
    columns += [(_label(v.name, v.unit), np.append(result.U[i], np.nan))
                for i, v in enumerate(model.controls)]
    columns += [(_label(v.name, v.unit), result.Z[i]) for i, v in enumerate(model.algebraic)]
    picks = sorted(set(np.linspace(0, N, min(rows, N + 1)).round().astype(int)))
    width = max(12, *(len(name) + 1 for name, _ in columns))
    out = ["k".rjust(4) + "".join(name.rjust(width) for name, _ in columns)]
    for k in picks:
        cells = ["" if np.isnan(values[k]) else f"{values[k]:.5g}" for _, values in columns]
        out.append(str(k).rjust(4) + "".join(c.rjust(width) for c in cells))
    return out
