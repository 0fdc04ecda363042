"""The command line: the only place that prints and chooses exit codes.

Exit codes: 0 ok, 1 a problem in the user's input, 2 usage, 3 solver failure, 70 internal error.
"""

from __future__ import annotations

import functools
import json
import sys
import traceback
from collections.abc import Callable
from typing import Any

import click

from impactc import __version__
from impactc.diagnostics import ProblemError, SolverError

EXIT_INPUT, EXIT_SOLVER, EXIT_INTERNAL = 1, 3, 70


def _guarded(command: Callable[..., int | None]) -> Callable[..., None]:
    """Turn impactc's errors into diagnostics and exit codes; never show a traceback."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        try:
            code = command(*args, **kwargs) or 0
        except ProblemError as err:
            for diagnostic in err.diagnostics:
                click.echo(str(diagnostic), err=True)
            code = EXIT_INPUT
        except SolverError as err:
            click.echo(f"impactc: solver failed: {err}", err=True)
            code = EXIT_SOLVER
        except (click.exceptions.Exit, click.ClickException, KeyboardInterrupt):
            raise
        except Exception as err:  # an impactc bug: short line, details only on request
            click.echo(f"impactc: internal error: {type(err).__name__}: {err}", err=True)
            if _debug():
                traceback.print_exc()
            else:
                click.echo("impactc: set IMPACTC_DEBUG=1 for the traceback; please report it",
                           err=True)
            code = EXIT_INTERNAL
        sys.exit(code)

    return wrapper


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
    from impactc.schema import schema_text
    click.echo(schema_text(), nl=False)


@main.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON (for CI).")
@click.option("--dump", is_flag=True, help="Print the checked problem (IR 1).")
@_guarded
def check(files: tuple[str, ...], as_json: bool, dump: bool) -> int:
    """Check problem files: one summary line per valid file, every error of an invalid one."""
    from impactc.checking import check_files
    results = check_files(files)
    if as_json:
        click.echo(json.dumps([r.to_json() for r in results], indent=2))
    else:
        for result in results:
            for diagnostic in result.diagnostics:
                click.echo(str(diagnostic), err=True)
            if result.problem is not None:
                click.echo(result.summary_line())
                if dump:
                    click.echo(result.problem.dump())
    return 0 if all(r.ok for r in results) else EXIT_INPUT


def _problem_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """--set and the method/solver overrides, shared by solve, build and simulate."""
    options = [
        click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
                     help="Override a parameter; VALUE is JSON (--set x_s=[-3,0])."),
        click.option("--solver", help="Override the solver (sqpmethod, ipopt, clarabel, ...)."),
        click.option("--qpsol", help="Override the QP solver of sqpmethod."),
        click.option("--method", type=click.Choice(["multiple_shooting", "single_shooting",
                                                    "direct_collocation"])),
        click.option("--N", "N", type=click.IntRange(min=1),
                     help="Override the number of intervals."),
        click.option("--integrator", type=click.Choice(["rk4", "euler", "collocation"])),
    ]
    for option in reversed(options):
        command = option(command)
    return command


def _compile(file: str, sets: tuple[str, ...], solver: str | None, qpsol: str | None,
             method: str | None, N: int | None, integrator: str | None) -> Any:
    from impactc.overrides import OverrideError, Overrides
    from impactc.pipeline import compile_nlp
    try:
        overrides = Overrides(Overrides.parse_sets(sets), solver, qpsol, method, N, integrator)
        return compile_nlp(file, overrides)
    except OverrideError as err:
        raise click.UsageError(str(err)) from None


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@_problem_options
@click.option("--plot", type=click.Path(dir_okay=False), help="Plot the solution to a PNG.")
@_guarded
def solve(file: str, as_json: bool, plot: str | None, **problem: Any) -> int:
    """Solve the problem once in Python and report the solution."""
    from impactc.solve import Solver
    nlp = _compile(file, **problem)
    result = Solver(nlp).solve()
    if as_json:
        click.echo(json.dumps(result.to_json(nlp)))
    else:
        from impactc.report import text_report
        click.echo(text_report(nlp, result))
    if plot:
        from impactc.plot import plot_solution
        plot_solution(nlp, result, plot)
        if not as_json:
            click.echo(f"plot written to {plot}")
    if not result.success:
        click.echo(f"impactc: solver failed: {result.status}", err=True)
        return EXIT_SOLVER
    return 0


@main.command()
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(file_okay=False),
              help="The folder to write (default: build/<name>).")
@click.option("--no-compile", is_flag=True, help="Write the sources only.")
@_problem_options
@_guarded
def build(file: str, output: str | None, no_compile: bool, **problem: Any) -> int:
    """Export the problem as a self-contained C library folder, compiled and smoke-run."""
    from pathlib import Path

    from impactc.build import build as build_folder
    from impactc.toolchain import BuildError
    nlp = _compile(file, **problem)
    target = Path(output) if output else Path("build") / nlp.problem.name
    try:
        report = build_folder(nlp, target, Path(file).name, compile_and_run=not no_compile)
    except BuildError as err:
        click.echo(f"impactc: build failed: {err}", err=True)
        return EXIT_INTERNAL
    click.echo(report.summary())
    for language, text in report.hello_world.items():
        click.echo(f"hello world ({language}):")
        click.echo("  " + "\n  ".join(text.strip().splitlines()[-3:]))
    return 0
