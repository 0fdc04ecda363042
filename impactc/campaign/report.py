"""What a campaign writes into its output folder: summary.json (the inputs, every sample, the
aggregate), samples.csv (one row per sample) and the plots (the envelope of the trajectories
with the bounds, the histograms of cost and step time, violation against each varied value)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from impactc.campaign.execute import Outcome
from impactc.campaign.planning import Campaign
from impactc.campaign.sample import SampleResult

# a path constraint violated by less than this held (the plant is integrated, not exact)
VIOLATION_TOLERANCE = 1e-6


def summary(campaign: Campaign, outcome: Outcome) -> dict[str, Any]:
    results = outcome.results
    samples = [{"index": r.index, "values": {k: list(v) for k, v in r.values.items()},
                "cost": r.cost, "violations": r.violations, "failed_solves": r.failed_steps,
                "step_time_median": r.step_time_median, "step_time_max": r.step_time_max,
                "worker": r.worker} for r in results]
    return {"campaign": campaign.describe(), "completed": len(results),
            "interrupted": outcome.interrupted, "workers": outcome.workers,
            "aggregate": aggregate(results), "samples": samples}


def _violated(r: SampleResult) -> float:
    return max(r.violations.values(), default=0.0)


def aggregate(results: list[SampleResult]) -> dict[str, Any]:
    if not results:
        return {}
    costs = np.array([r.cost for r in results])
    violated = [r for r in results if _violated(r) > VIOLATION_TOLERANCE]
    worst_cost = max(results, key=lambda r: r.cost)
    worst_violation = max(results, key=_violated)
    per_constraint = {name: max(r.violations[name] for r in results)
                      for name in results[0].violations}
    return {
        "violation_rate": len(violated) / len(results),
        "largest_violation": {"value": _violated(worst_violation),
                              "sample": worst_violation.index,
                              "values": {k: list(v) for k, v in worst_violation.values.items()}},
        "largest_violation_per_constraint": per_constraint,
        "cost_percentiles": {f"p{q}": float(np.percentile(costs, q)) for q in (5, 50, 95)},
        "worst_cost": {"value": worst_cost.cost, "sample": worst_cost.index,
                       "values": {k: list(v) for k, v in worst_cost.values.items()}},
        "failed_solves": int(sum(r.failed_steps for r in results)),
        "samples_with_failed_solves": sum(1 for r in results if r.failed_steps),
        "step_time_max": max(r.step_time_max for r in results),
        "step_time_median": float(np.median([r.step_time_median for r in results])),
    }


def write(folder: Path, campaign: Campaign, outcome: Outcome, problem: Any,
          plots: bool = True) -> dict[str, Any]:
    folder.mkdir(parents=True, exist_ok=True)
    data = summary(campaign, outcome)
    (folder / "summary.json").write_text(json.dumps(data, indent=2) + "\n")
    _write_csv(folder / "samples.csv", outcome.results)
    if plots and outcome.results:
        _plots(folder, campaign, outcome.results, problem)
    return data


def _write_csv(path: Path, results: list[SampleResult]) -> None:
    if not results:
        path.write_text("")
        return
    varied = [f"{k}[{i}]" if len(v) > 1 else k for k, v in results[0].values.items()
              for i in range(len(v))]
    constraints = list(results[0].violations)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["sample", *varied, "cost", *[f"violation: {c}" for c in constraints],
                         "failed_solves", "step_time_median", "step_time_max", "worker"])
        for r in results:
            drawn = [x for v in r.values.values() for x in v]
            writer.writerow([r.index, *(repr(x) for x in drawn), repr(r.cost),
                             *(repr(r.violations[c]) for c in constraints), r.failed_steps,
                             repr(r.step_time_median), repr(r.step_time_max), r.worker])


def _plots(folder: Path, campaign: Campaign, results: list[SampleResult], problem: Any) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dt = problem.sample_time
    model = problem.model
    names = [v.name for v in model.states] + [v.name for v in model.controls]
    rows = len(names)
    bounds = _simple_bounds(problem)
    fig, axes = plt.subplots(rows, 1, figsize=(7, 1.8 * rows), sharex=True, squeeze=False)
    for i, name in enumerate(names):
        ax = axes[i, 0]
        state = i < model.nx
        series = np.array([r.X[i] if state else r.U[i - model.nx] for r in results])
        t = np.arange(series.shape[1]) * dt
        step = None if state else "post"
        ax.fill_between(t, series.min(axis=0), series.max(axis=0), alpha=0.3, step=step,
                        label="all samples")
        if state:
            ax.plot(t, np.median(series, axis=0), lw=1, label="median")
        else:
            ax.step(t, np.median(series, axis=0), where="post", lw=1, label="median")
        for bound in bounds.get(name, ()):
            ax.axhline(bound, color="red", ls="--", lw=0.8)
        ax.set_ylabel(name)
    axes[0, 0].legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"{problem.name}: {len(results)} closed loops")
    fig.tight_layout()
    fig.savefig(folder / "envelope.png", dpi=100)
    plt.close(fig)
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3))
    a.hist([r.cost for r in results], bins=min(30, max(5, len(results) // 3)))
    a.set_xlabel("closed-loop cost")
    b.hist([r.step_time_max * 1e3 for r in results], bins=min(30, max(5, len(results) // 3)))
    b.set_xlabel("worst step time [ms]")
    fig.tight_layout()
    fig.savefig(folder / "histograms.png", dpi=100)
    plt.close(fig)
    for v in campaign.vary:
        fig, ax = plt.subplots(figsize=(5, 3))
        ax.scatter([r.values[v.name][0] for r in results], [_violated(r) for r in results], s=8)
        ax.set_xlabel(v.name + ("[0]" if v.size > 1 else ""))
        ax.set_ylabel("largest violation")
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() else "_" for ch in v.name)
        fig.savefig(folder / f"violation_vs_{safe}.png", dpi=100)
        plt.close(fig)


def _simple_bounds(problem: Any) -> dict[str, list[float]]:
    """The finite constant bounds of path constraints on one variable: lines on its plot."""
    import casadi as ca
    found: dict[str, list[float]] = {}
    for c in problem.constraints:
        if c.at != "path" or c.expr.shape != (1, 1) or not c.expr.is_symbolic():
            continue
        for side in (c.lower, c.upper):
            if isinstance(side, ca.DM) or side.is_constant():
                value = float(ca.evalf(side))
                if np.isfinite(value):
                    found.setdefault(c.expr.name(), []).append(value)
    return found
