"""schema, check, solve and build."""

from __future__ import annotations

import json
from typing import Any

import click

from impactc.cli.base import (
    EXIT_INPUT,
    EXIT_SOLVER,
    _compile,
    _guarded,
    _load,
    _plot_output,
    _problem_options,
    _writable_output,
    main,
)
from impactc.errors import EnvironmentProblem, UsageError
from impactc.registries import MACHINES, PRECISIONS, TARGETS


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
