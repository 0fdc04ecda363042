"""One sample of a campaign, as a worker runs it: the closed loop of `impactc simulate`, with
the plant's model drawn, the initial state drawn and the measurements noisy.

A worker builds the problem and its controller once (the compiled one loads the exported
folder's library once) and starts it fresh for every sample; the plant is the problem's model
with the sample's constants, integrated as `impactc simulate` integrates it.
"""

from __future__ import annotations

import os
import socket
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from impactc.campaign.planning import Campaign, Sample, noise_generator
from impactc.transcription.nlp import Nlp

# per worker process: (file, its hash, overrides, compiled) -> (nlp, controller)
_WORKER_CACHE: dict[tuple, tuple[Nlp, Any]] = {}


@dataclass(frozen=True)
class SampleResult:
    index: int
    values: dict[str, tuple[float, ...]]
    cost: float  # the closed loop's cost: the objective's running terms along it, + terminal
    violations: dict[str, float]  # per path constraint (its text): the largest violation
    failed_steps: int
    step_time_median: float
    step_time_max: float
    worker: str
    X: np.ndarray  # nx x (steps + 1)
    U: np.ndarray  # nu x steps


def _nominal(campaign: Campaign) -> tuple[Nlp, Any]:
    key = (campaign.file, campaign.file_sha256, repr(campaign.overrides), campaign.compiled)
    if key not in _WORKER_CACHE:
        from pathlib import Path

        from impactc.frontend.overrides import Overrides
        from impactc.pipeline import compile_nlp
        from impactc.simulate.closed_loop import CasadiController, CompiledController
        nlp = compile_nlp(campaign.file, Overrides(**dict(campaign.overrides)))
        p = nlp.p_default.copy()
        controller = CompiledController(Path(campaign.compiled), nlp, p) \
            if campaign.compiled else CasadiController(nlp, p)
        _WORKER_CACHE[key] = (nlp, controller)
    return _WORKER_CACHE[key]


def _plant_problem(campaign: Campaign, sample: Sample) -> Any:
    """The problem with the sample's model constants and model parameters: the plant's."""
    changed = {v.name: _value(sample.values[v.name], v.size) for v in campaign.vary
               if v.kind in ("constant", "model_parameter")}
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import load_problem
    options = dict(campaign.overrides)
    options["parameters"] = {**options.get("parameters", {}), **changed}
    return load_problem(campaign.file, Overrides(**options))


def _value(values: tuple[float, ...], size: int) -> Any:
    return values[0] if size == 1 else list(values)


def run_sample(campaign: Campaign, sample: Sample) -> SampleResult:
    from impactc.simulate.closed_loop import simulate
    from impactc.simulate.plants import model_plant
    nlp, controller = _nominal(campaign)
    problem = nlp.problem
    p = nlp.p_default.copy()
    for v in campaign.vary:
        if v.kind == "parameter":
            nlp.set_parameter(p, v.name, np.reshape(sample.values[v.name],
                                                    problem.parameter(v.name).shape, order="F"))
    controller.reset(p)
    x0 = np.asarray(problem.parameter(problem.x_current).values[0], dtype=float).ravel().copy()
    for v in campaign.vary:
        if v.kind == "x0":
            if v.entry is not None:
                x0[v.entry] = sample.values[v.name][0]
            else:
                x0[:] = sample.values[v.name]
    plant_nlp = replace(nlp, problem=_plant_problem(campaign, sample)) \
        if any(v.kind in ("constant", "model_parameter") for v in campaign.vary) else nlp
    plant = model_plant(plant_nlp, problem.sample_time)
    rng = noise_generator(campaign, sample.index)

    def measure(x: np.ndarray) -> np.ndarray:
        noisy = x.copy()
        for n in campaign.noise:
            noisy[list(n.states)] += n.distribution.draw(rng, len(n.states))
        return noisy

    result = simulate(nlp, campaign.steps, controller, plant, p, x0=x0,
                      measure=measure if campaign.noise else None)
    cost, violations = evaluate_loop(nlp, p, result.X, result.U)
    times = np.array(result.solve_times)
    return SampleResult(sample.index, sample.values, cost, violations,
                        len(result.failed_steps), float(np.median(times)), float(times.max()),
                        worker_name(), result.X, result.U)


def worker_name() -> str:
    """The Dask worker's address, or this process where there is none."""
    try:
        from distributed import get_worker
        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def evaluate_loop(nlp: Nlp, p: np.ndarray, X: np.ndarray, U: np.ndarray
                  ) -> tuple[float, dict[str, float]]:
    """The closed loop's cost (the running terms at each sample, an integral times the sample
    time, and the terminal term at the end) and, per path constraint, its largest violation
    at the sample instants (0: it held)."""
    from impactc.transcription.point_functions import make_stage
    problem = nlp.problem
    stage = make_stage(problem)
    ps = p[nlp.stage_index[:, 0]] if nlp.stage_index.size else np.zeros(0)
    dt, T = problem.sample_time, problem.nominal_T
    z = np.zeros(problem.model.nz)
    steps = U.shape[1]

    def up(k: int) -> np.ndarray:  # previous(u) at step k: the control applied before
        return U[:, k - 1] if k > 0 and stage.previous.shape[0] else \
            np.zeros(stage.previous.shape[0])
    cost = 0.0
    for term in problem.objective:
        f = stage.function(f"campaign_{term.kind}", [term.expr])
        if term.kind == "terminal":
            cost += float(f(X[:, steps], U[:, steps - 1], z, ps, steps * dt, T, up(steps)))
            continue
        weight = dt if term.kind == "integral" else 1.0
        if term.kind in ("integral", "sum"):
            cost += weight * sum(float(f(X[:, k], U[:, k], z, ps, k * dt, T, up(k)))
                                 for k in range(steps))
    violations = {}
    for c in problem.constraints:
        if c.at != "path":
            continue
        g = stage.function("campaign_constraint", [c.expr, c.lower, c.upper])
        worst = 0.0
        for k in range(steps):
            expr, lower, upper = (np.array(v).ravel() for v in
                                  g(X[:, k], U[:, k], z, ps, k * dt, T, up(k)))
            worst = max(worst, float(np.max(np.maximum(lower - expr, expr - upper),
                                            initial=0.0)))
        violations[c.text] = worst
    return cost, violations

