"""The command line: the only place that prints and chooses exit codes.

Exit codes: 0 ok, 1 a problem in the user's input, 2 usage or environment, 3 solver failure,
70 internal error (a bug).
"""

from __future__ import annotations

import errno
import functools
import json
import sys
import traceback
from collections.abc import Callable
from typing import Any

import click

from impactc import __version__
from impactc.errors import BuildError, EnvironmentProblem, ProblemError, SolverFailure, UsageError
from impactc.registries import INTEGRATORS, MACHINES, METHODS, PRECISIONS, TARGETS

EXIT_INPUT, EXIT_ENVIRONMENT, EXIT_SOLVER, EXIT_INTERNAL = 1, 2, 3, 70


def _guarded(command: Callable[..., int | None]) -> Callable[..., None]:
    """Turn impactc's errors into diagnostics and exit codes; never show a traceback."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        from impactc.frontend.native import POLICY
        policy = POLICY.set(POLICY.get())  # what a command asks for lasts as long as it
        try:
            code = command(*args, **kwargs) or 0
        except ProblemError as err:
            for diagnostic in err.diagnostics:
                click.echo(str(diagnostic), err=True)
            code = EXIT_INPUT
        except UsageError as err:
            raise click.UsageError(str(err)) from None
        except EnvironmentProblem as err:
            click.echo(f"impactc: error: {err}", err=True)
            code = EXIT_ENVIRONMENT
        except SolverFailure as err:
            click.echo(f"impactc: not solved: {err}", err=True)
            code = EXIT_SOLVER
        except BuildError as err:  # generated code that does not build: a bug
            click.echo(f"impactc: build failed: {err}", err=True)
            click.echo("impactc: this is a bug in impactc: please report it", err=True)
            code = EXIT_INTERNAL
        except (click.exceptions.Exit, click.ClickException, KeyboardInterrupt):
            raise
        except OSError as err:  # the environment: a full disk, a permission, a device
            where = f" ({err.filename})" if err.filename else ""
            full = err.errno in (errno.ENOSPC, errno.EDQUOT)
            click.echo(f"impactc: error: {'the disk is full' if full else err.strerror or err}"
                       f"{where}", err=True)
            code = EXIT_ENVIRONMENT
        except Exception as err:  # an impactc bug: short line, details only on request
            click.echo(f"impactc: internal error: {type(err).__name__}: {err}", err=True)
            if _debug():
                traceback.print_exc()
            else:
                click.echo("impactc: set IMPACTC_DEBUG=1 for the traceback; please report it",
                           err=True)
            code = EXIT_INTERNAL
        finally:
            POLICY.reset(policy)
        sys.exit(code)

    return wrapper


def _writable_output(path: str | None, option: str, inputs: Any = ()) -> None:
    """An output may never be one of the inputs (a problem, model, guess, plant or schedule
    file): writing it would destroy the user's file."""
    if not path:
        return
    import os
    target = os.path.realpath(path)
    for name in inputs:
        if os.path.realpath(name) == target:
            raise UsageError(f"{option} {path} is one of the inputs ({name}): impactc never "
                             "overwrites an input; choose another file")


PLOT_FORMATS = ("png", "pdf", "svg", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp")


def _plot_output(path: str | None, inputs: Any = ()) -> None:
    """A plot's file: its suffix one of the formats matplotlib writes, and not an input."""
    if not path:
        return
    suffix = path.rsplit(".", 1)[-1].lower() if "." in path.rsplit("/", 1)[-1] else ""
    if suffix not in PLOT_FORMATS:
        raise UsageError(f"--plot {path}: the file's suffix names its format; one of "
                         f"{', '.join(PLOT_FORMATS)}")
    _writable_output(path, "--plot", inputs)


def _debug() -> bool:
    import os
    return os.environ.get("IMPACTC_DEBUG", "") not in ("", "0")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="impactc")
def main() -> None:
    """impactc: a nonlinear MPC problem in one YAML file, checked, solved and compiled to C."""


@main.command()
def schema() -> None:
    """Print the JSON Schema of the problem format."""
    from impactc.frontend.schema import schema_text
    click.echo(schema_text(), nl=False)


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (--format json).")
@click.option("--format", "output_format", type=click.Choice(["text", "json", "github", "sarif"]),
              default="text", help="text (FILE:LINE:COL lines), json, github (workflow "
              "annotations) or sarif (SARIF 2.1.0, for code scanning).")
@click.option("--depfile", type=click.Path(dir_okay=False),
              help="Write a make dependency file: this file on every input file read.")
@click.option("--dump", is_flag=True, help="Print the checked problem (IR 1).")
@click.option("--dump-stages", is_flag=True,
              help="Print the problem in stage form: what a structure-exploiting solver gets.")
@_guarded
def check(files: tuple[str, ...], as_json: bool, output_format: str, depfile: str | None,
          dump: bool, dump_stages: bool) -> int:
    """Check problem files: one summary line per valid file, every error of an invalid one."""
    from impactc.pipeline import check_files
    results = check_files(files)
    if depfile:
        from impactc.export.fingerprint import depfile_text
        inputs = [i for r in results for i in (r.problem.inputs if r.problem else (r.file,))]
        _writable_output(depfile, "--depfile", [*files, *inputs])
        names = tuple(dict.fromkeys(inputs))
        _write_depfile(depfile, depfile_text(depfile, names), names)
    if as_json:
        output_format = "json"
    if output_format in ("json", "github", "sarif"):
        from impactc.frontend import annotations
        click.echo(annotations.render(results, output_format))
    else:
        for result in results:
            for diagnostic in result.diagnostics:
                click.echo(str(diagnostic), err=True)
            if result.problem is not None:
                click.echo(result.summary_line())
                if dump:
                    click.echo(result.problem.dump())
                if dump_stages:
                    from impactc.pipeline import stages_of
                    click.echo(stages_of(result.problem).dump())
        if len(results) > 1:
            bad = [r for r in results if not r.ok]
            errors = sum(d.severity == "error" for r in bad for d in r.diagnostics)
            summary = f"{len(results)} files: {len(results) - len(bad)} ok"
            if bad:
                summary += f", {len(bad)} with {errors} error{'s' if errors != 1 else ''}"
            click.echo(summary)
    return 0 if all(r.ok for r in results) else EXIT_INPUT


def _problem_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """--set and the method/solver overrides, shared by solve, build and simulate."""
    options = [
        click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
                     help="Override a parameter; VALUE is JSON (--set x_s=[-3,0])."),
        click.option("--solver", help="Override the solver (sqpmethod, ipopt, clarabel, ...)."),
        click.option("--qpsol", help="Override the QP solver of sqpmethod."),
        click.option("--option", "solver_options", multiple=True, metavar="KEY=VALUE",
                     help="Set a solver option; VALUE is JSON or a word (--option "
                          "hessian=gauss_newton --option max_iter=20)."),
        click.option("--method", type=click.Choice(list(METHODS))),
        click.option("--N", "N", type=click.IntRange(min=1),
                     help="Override the number of intervals."),
        click.option("--integrator", type=click.Choice(list(INTEGRATORS))),
        click.option("--native", is_flag=True,
                     help="Run the model's native code (an FMU's binary, an External in a "
                          "serialized Function), as 'native: true' in its file would."),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def _load(file: str, sets: tuple[str, ...], solver: str | None, qpsol: str | None,
          solver_options: tuple[str, ...], method: str | None, N: int | None,
          integrator: str | None, native: bool = False, precision: str | None = None,
          machine: str | None = None) -> Any:
    """The checked problem (IR 1), its warnings printed first (on stderr, before any result)."""
    from impactc.frontend.native import POLICY, YES
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import load_problem
    if native:  # for this command (_guarded restores the policy after it)
        POLICY.set(YES)
    overrides = Overrides(Overrides.parse_sets(sets), solver, qpsol, method, N, integrator,
                          Overrides.parse_options(solver_options), precision, machine)
    problem = load_problem(file, overrides)
    for warning in problem.warnings:
        click.echo(str(warning), err=True)
    return problem


def _compile(file: str, **problem: Any) -> Any:
    """The problem's Nlp (IR 2), its warnings printed first."""
    from impactc.transcription import transcribe
    return transcribe(_load(file, **problem))


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_problem_options
@click.option("--plot", type=click.Path(dir_okay=False), help="Plot the solution to a PNG.")
@_guarded
def solve(file: str, as_json: bool, plot: str | None, **problem: Any) -> int:
    """Solve the problem once in Python and report the solution."""
    from impactc.pipeline import solve as solve_once
    _plot_output(plot, [file])
    nlp = _compile(file, **problem)
    _plot_output(plot, nlp.problem.inputs)
    result = solve_once(nlp)
    if as_json:
        click.echo(json.dumps(result.to_json(nlp), allow_nan=False))
    else:
        from impactc.solve.report import text_report
        click.echo(text_report(nlp, result))
    if plot:
        from impactc.solve.plot import plot_solution
        plot_solution(nlp, result, plot)
        if not as_json:
            click.echo(f"plot written to {plot}")
    if not result.success:
        click.echo(f"impactc: not solved: {result.status} ({result.solver} said "
                   f"{result.solver_status}; residuals: {result.residuals})", err=True)
        return EXIT_SOLVER
    return 0


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(file_okay=False),
              help="The folder to write (default: build/<name>); with several files, the folder "
                   "that gets one folder per problem.")
@click.option("--no-compile", is_flag=True, help="Write the sources only.")
@click.option("--allow-existing", is_flag=True,
              help="Write into a non-empty folder impactc did not create (no file of yours is "
                   "changed).")
@click.option("--force", is_flag=True, help="Rebuild even when the folder is up to date.")
@click.option("--depfile", type=click.Path(dir_okay=False),
              help="Write a make dependency file: <folder>/manifest.json on every input file.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=1,
              help="With several files: how many to build at once.")
@click.option("--export", "exports", multiple=True, type=click.Choice(list(TARGETS)),
              help="Also make this target, beyond the problem file's export list (fmu: an "
                   "FMI 3.0 co-simulation FMU, fmu2: an FMI 2.0 one).")
@click.option("--precision", type=click.Choice(list(PRECISIONS)),
              help="The controller's numbers, as 'precision' in the file's export section "
                   "(single: float, with impactc_sqp).")
@click.option("--target", "machine", type=click.Choice(list(MACHINES)),
              help="The machine to compile for, as 'target' in the file's export section: "
                   "the library and hello world cross-compiled, their sizes reported, the "
                   "hello world run under QEMU where it is installed.")
@_problem_options
@_guarded
def build(files: tuple[str, ...], output: str | None, no_compile: bool, allow_existing: bool,
          force: bool, depfile: str | None, jobs: int, exports: tuple[str, ...],
          **problem: Any) -> int:
    """Export problems as self-contained C library folders, compiled and smoke-run."""
    if len(files) > 1:
        if depfile:
            raise click.UsageError("--depfile takes one problem file (one folder per rule)")
        from impactc.batch import build_many
        flags = _flags(no_compile, allow_existing, force, problem)
        for target in exports:
            flags += ["--export", target]
        return build_many(files, output, jobs, flags)
    return _build_one(files[0], output, no_compile, allow_existing, force, depfile, problem,
                      exports)


def _flags(no_compile: bool, allow_existing: bool, force: bool,
           options: dict[str, Any]) -> list[str]:
    """The command line that builds one of several problems as this one asked for all."""
    flags = [name for name, on in (("--no-compile", no_compile),
                                   ("--allow-existing", allow_existing),
                                   ("--force", force)) if on]
    for value in options["sets"]:
        flags += ["--set", value]
    for value in options["solver_options"]:
        flags += ["--option", value]
    for key in ("solver", "qpsol", "method", "N", "integrator", "precision"):
        if options.get(key) is not None:
            flags += [f"--{key}", str(options[key])]
    if options.get("machine") is not None:
        flags += ["--target", options["machine"]]
    if options.get("native"):
        flags.append("--native")
    return flags


def _build_one(file: str, output: str | None, no_compile: bool, allow_existing: bool,
               force: bool, depfile: str | None, options: dict[str, Any],
               exports: tuple[str, ...] = ()) -> int:
    from dataclasses import replace
    from pathlib import Path

    from impactc.export.build import MANIFEST, up_to_date
    from impactc.export.fingerprint import depfile_text
    from impactc.pipeline import export
    from impactc.transcription import transcribe
    checked = _load(file, **options)
    if exports:
        checked = replace(checked, export=tuple(dict.fromkeys(checked.export + exports)))
    target = Path(output) if output else Path("build") / checked.name
    if depfile:
        _writable_output(depfile, "--depfile", [file, *checked.inputs])
        _write_depfile(depfile, depfile_text(str(target / MANIFEST), checked.inputs),
                       (str(target / MANIFEST), *checked.inputs))
    if not force and up_to_date(checked, target, not no_compile):
        click.echo(f"{target} is up to date (built from the same inputs); --force rebuilds")
        return 0
    report = export(transcribe(checked), target, Path(file).name, not no_compile,
                    allow_existing)
    if report.note:
        click.echo(f"impactc: note: {report.note}", err=True)
    if report.loop_note:
        click.echo(f"impactc: note: {report.loop_note}", err=True)
    click.echo(report.summary())
    for language, text in report.hello_world.items():
        click.echo(f"hello world ({language}):")
        click.echo("  " + "\n  ".join(text.strip().splitlines()[-3:]))
    return 0


def _write_depfile(path: str, text: str, names: tuple[str, ...] = ()) -> None:
    from pathlib import Path

    from impactc.export.fingerprint import unmakeable
    refused = unmakeable((path, *names))
    if refused:
        raise UsageError(f"--depfile: make cannot name the file {refused[0]!r} (a newline, tab, "
                         "';', '=' or backslash in its name); rename it or drop --depfile")
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text)
    except OSError as err:
        raise EnvironmentProblem(f"cannot write the dependency file {path}: "
                                 f"{err.strerror or err}") from None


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
@_problem_options
@click.option("--plot", type=click.Path(dir_okay=False), help="Plot the loop to a PNG.")
@_guarded
def simulate(file: str, duration: float | None, steps: int | None, plant: str | None,
             schedule: str | None, disturbance: str | None, compiled: str | None,
             csv_path: str | None, plot: str | None, **problem: Any) -> int:
    """Run the problem's MPC in closed loop against a plant."""
    import sys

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
            result = pipeline.simulate(nlp, count, plant, schedule, dist, compiled, bar.update)
    else:
        result = pipeline.simulate(nlp, count, plant, schedule, dist, compiled)
    if csv_path:
        sim.write_csv(nlp, result, csv_path)
    if plot:
        sim.plot_simulation(nlp, result, plot)
    click.echo(result.summary())
    final = ", ".join(f"{v.name} = {result.X[i, -1]:.6g}"
                      for i, v in enumerate(nlp.problem.model.states))
    click.echo(f"final state: {final}")
    return EXIT_SOLVER if result.failed_steps else 0
