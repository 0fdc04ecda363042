"""The command line's common parts: the group, the guard that turns errors into exit codes,
the options every problem command takes, and the checks of output files.

Exit codes: 0 ok, 1 a problem in the user's input, 2 usage or environment, 3 solver failure,
70 internal error (a bug).
"""

from __future__ import annotations

import errno
import functools
import sys
import traceback
from collections.abc import Callable
from typing import Any

import click

from impactc import __version__
from impactc.errors import BuildError, EnvironmentProblem, ProblemError, SolverFailure, UsageError
from impactc.registries import INTEGRATORS, METHODS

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
