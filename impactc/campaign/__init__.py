"""Robustness campaigns: many closed loops of one problem's MPC against plants that are not
its model, from drawn initial states, with noisy measurements, on this machine or a Dask
cluster.

    distributions  the --vary and --noise values: normal, uniform, choice (parsed, not eval'd)
    planning       the campaign (frozen): what is drawn, and each sample's values from the seed
    sample         one closed loop, as a worker runs it: the controller built once per worker
    execute        the samples on Dask: a LocalCluster by default, a scheduler's address else
    report         summary.json, samples.csv and the plots
"""

from __future__ import annotations

from typing import Any

from impactc.campaign.execute import Outcome, run
from impactc.campaign.planning import Campaign, plan
from impactc.campaign.report import write


def overrides_of(options: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    """The command's problem options as Overrides' fields (what every worker applies)."""
    from impactc.frontend.overrides import Overrides
    sets = Overrides.parse_sets(options.get("sets", ()))
    fields = {"parameters": sets, "solver": options.get("solver"),
              "qpsol": options.get("qpsol"), "method": options.get("method"),
              "N": options.get("N"), "integrator": options.get("integrator"),
              "solver_options": Overrides.parse_options(options.get("solver_options", ()))}
    return tuple((k, v) for k, v in fields.items() if v)


def text(data: dict[str, Any], output: str) -> str:
    """What the command prints: the aggregate, and where the rest is."""
    a = data["aggregate"]
    if not a:
        return f"no sample completed; {output}/summary.json says what was asked"
    worst = a["largest_violation"]
    lines = [f"{data['completed']} closed loops on {len(data['workers'])} worker"
             f"{'s' if len(data['workers']) != 1 else ''}",
             f"  constraints violated in {a['violation_rate']:.1%} of the samples; the largest "
             f"violation {worst['value']:.3g} (sample {worst['sample']})",
             f"  closed-loop cost: median {a['cost_percentiles']['p50']:.6g}, 5-95 % "
             f"[{a['cost_percentiles']['p5']:.6g}, {a['cost_percentiles']['p95']:.6g}], worst "
             f"{a['worst_cost']['value']:.6g} (sample {a['worst_cost']['sample']})",
             f"  failed solves: {a['failed_solves']} in {a['samples_with_failed_solves']} "
             f"samples; step time median {a['step_time_median'] * 1e3:.3f} ms, max "
             f"{a['step_time_max'] * 1e3:.3f} ms",
             f"written: {output}/summary.json, samples.csv"]
    return "\n".join(lines)


__all__ = ["Campaign", "Outcome", "overrides_of", "plan", "run", "text", "write"]
