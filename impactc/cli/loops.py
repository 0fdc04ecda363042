"""The closed loops: simulate, and campaigns of many."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from impactc.cli.base import (
    EXIT_ENVIRONMENT,
    EXIT_SOLVER,
    _compile,
    _guarded,
    _load,
    _plot_output,
    _problem_options,
    _writable_output,
    main,
)
from impactc.errors import UsageError


def _disturbance(text: str | None, nu: int) -> Any:
    if text is None:
        return None
    import math

    import numpy as np
    values, sep, at = text.partition("@")
    try:
        vector = np.array([float(v) for v in values.split(",")])
        start = float(at) if sep else 0.0
    except ValueError:
        raise click.UsageError(f"--disturbance takes VALUE[,VALUE...][@TIME], got '{text}'") \
            from None
    if not (np.all(np.isfinite(vector)) and math.isfinite(start)):
        raise click.UsageError(f"--disturbance: the values and the time must be finite, got "
                               f"'{text}'")
    if vector.size not in (1, nu):
        raise click.UsageError(f"--disturbance needs 1 or {nu} values, got {vector.size}")
    return np.resize(vector, nu), start


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--duration", type=click.FloatRange(min=0, min_open=True),
              help="Simulated time in seconds.")
@click.option("--steps", type=click.IntRange(min=1), help="Number of sample steps.")
@click.option("--plant", type=click.Path(dir_okay=False),
              help="Another model file as plant (default: the problem's model).")
@click.option("--schedule", type=click.Path(dir_okay=False),
              help="Parameter values over time: schedule: [{t: 1, set: {x_s: [-3, 0]}}].")
@click.option("--disturbance", metavar="VALUE[,VALUE...][@TIME]",
              help="Added to the plant's input from TIME on (default 0).")
@click.option("--compiled", type=click.Path(file_okay=False, exists=True),
              help="Run the controller through an exported folder's Python bindings.")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False), help="Write a CSV.")
@click.option("--plant-integrator", type=click.Choice(["rk4", "cvodes", "idas"]),
              help="How the plant is integrated over a sample: fixed-step RK4 (collocation "
                   "for a DAE), or SUNDIALS' cvodes (ODE) / idas (DAE), adaptive and "
                   "implicit, for stiff models. Default: a plant file's simulation key, else "
                   "rk4.")
@click.option("--plant-steps", type=click.IntRange(min=1),
              help="The fixed-step plant's steps per sample. Default: a plant file's "
                   "simulation key, else 20.")
@_problem_options
@click.option("--plot", type=click.Path(dir_okay=False), help="Plot the loop to a PNG.")
@_guarded
def simulate(file: str, duration: float | None, steps: int | None, plant: str | None,
             schedule: str | None, disturbance: str | None, compiled: str | None,
             csv_path: str | None, plant_integrator: str | None, plant_steps: int | None,
             plot: str | None,
             **problem: Any) -> int:
    """Run the problem's MPC in closed loop against a plant."""

    from impactc import pipeline
    from impactc.simulate import closed_loop as sim
    given = [f for f in (file, plant, schedule) if f]
    _writable_output(csv_path, "--csv", given)
    _plot_output(plot, given)
    nlp = _compile(file, **problem)
    given += list(nlp.problem.inputs)
    _writable_output(csv_path, "--csv", given)
    _plot_output(plot, given)
    if not nlp.problem.x_current:
        raise click.UsageError("the problem has no x_current parameter (an 'at: t0' "
                               "constraint x == parameter): it cannot take a measured state")
    dt = nlp.problem.sample_time
    count = steps or (int(round(duration / dt)) if duration else nlp.N)
    dist = _disturbance(disturbance, nlp.problem.model.nu)
    if sys.stderr.isatty() and count > 50:
        with click.progressbar(length=count, label="simulating", file=sys.stderr) as bar:
            result = pipeline.simulate(nlp, count, plant, schedule, dist, compiled, bar.update,
                                       plant_integrator, plant_steps)
    else:
        result = pipeline.simulate(nlp, count, plant, schedule, dist, compiled, None,
                                   plant_integrator, plant_steps)
    if csv_path:
        sim.write_csv(nlp, result, csv_path)
    if plot:
        sim.plot_simulation(nlp, result, plot)
    click.echo(result.summary())
    final = ", ".join(f"{v.name} = {result.X[i, -1]:.6g}"
                      for i, v in enumerate(nlp.problem.model.states))
    click.echo(f"final state: {final}")
    return EXIT_SOLVER if result.failed_steps else 0


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--samples", type=int, default=20, show_default=True,
              help="How many closed loops.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="The same seed gives the same samples, wherever they run.")
@click.option("--steps", type=click.IntRange(min=1), help="Steps per loop (default: N).")
@click.option("--vary", multiple=True, metavar="NAME=DIST",
              help="Draw x0, x0[i], a model constant of the plant (the controller keeps the "
                   "nominal one) or a parameter: normal(mean, std), uniform(lo, hi), "
                   "choice(a, b, ...).")
@click.option("--noise", multiple=True, metavar="STATE=DIST",
              help="Measurement noise on a state (x: on every state), drawn at each step.")
@click.option("--scheduler", metavar="ADDRESS",
              help="A Dask scheduler (tcp://HOST:PORT) whose workers run the samples "
                   "(default: a local cluster of processes).")
@click.option("--workers", type=click.IntRange(min=1),
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--compiled", type=click.Path(file_okay=False, exists=True),
              help="Run the controller through an exported folder's Python bindings.")
@click.option("-o", "--output", required=True, type=click.Path(file_okay=False),
              help="The folder for summary.json, samples.csv and the plots.")
@click.option("--no-plots", is_flag=True, help="Write no PNG.")
@_problem_options
@_guarded
def campaign(file: str, samples: int, seed: int, steps: int | None, vary: tuple[str, ...],
             noise: tuple[str, ...], scheduler: str | None, workers: int | None,
             compiled: str | None, output: str, no_plots: bool, **problem: Any) -> int:
    """Run many closed loops against drawn plants, starts and noise (Monte Carlo)."""
    from impactc import campaign as campaigns
    checked = _load(file, **problem)
    _campaign_output(output, [file, *checked.inputs])
    plan = campaigns.plan(file, checked, samples, seed, steps or checked.method.N, vary, noise,
                          compiled, campaigns.overrides_of(problem))
    if sys.stderr.isatty():
        with click.progressbar(length=samples, label="campaign", file=sys.stderr) as bar:
            outcome = campaigns.run(plan, scheduler, workers, bar.update)
    else:
        outcome = campaigns.run(plan, scheduler, workers)
    data = campaigns.write(Path(output), plan, outcome, checked, plots=not no_plots)
    click.echo(campaigns.text(data, output))
    if outcome.interrupted:
        click.echo(f"impactc: interrupted: {data['completed']} of {samples} samples kept in "
                   f"{output}", err=True)
        return EXIT_ENVIRONMENT
    return 0


def _campaign_output(output: str, inputs: list[str]) -> None:
    """The output folder: new, or a campaign's earlier one (never a folder of the user's)."""
    folder = Path(output)
    _writable_output(str(folder / "summary.json"), "-o", inputs)
    if folder.exists() and (not folder.is_dir() or (any(folder.iterdir()) and not
                                                     (folder / "summary.json").is_file())):
        raise UsageError(f"-o {output}: the folder holds files that are not a campaign's "
                         "(no summary.json): choose a new folder")
