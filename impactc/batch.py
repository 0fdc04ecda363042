"""Many problem files at once: `impactc build A.yaml B.yaml -o DIR -j N`.

Each problem is built by its own `impactc build` process (one folder per problem under DIR),
so that one that fails does not stop the others and parallel builds share nothing; their
outputs are printed in order, then a summary, and the exit code is the worst of them."""

from __future__ import annotations

import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import click

from impactc.errors import ProblemError, UsageError
from impactc.frontend.source import load_source

OUTCOME = {0: "built", 1: "input error", 2: "usage or environment", 3: "not solved",
           70: "internal error"}


@dataclass
class Outcome:
    file: str
    folder: str
    code: int
    seconds: float
    output: str


def problem_name(file: str) -> str | None:
    """The name a file declares (its folder's name), or None if it cannot be read: its own
    build then reports why."""
    try:
        data = load_source(file).data
    except ProblemError:
        return None
    name = data.get("name") if isinstance(data, dict) else None
    return name if isinstance(name, str) else None


def build_many(files: tuple[str, ...], output: str | None, jobs: int,
               flags: list[str]) -> int:
    parent = Path(output) if output else Path("build")
    plans, seen = [], {}
    for file in files:
        name = problem_name(file) or Path(file).stem
        if name in seen:
            raise UsageError(f"{seen[name]} and {file} are both named '{name}': their folders "
                             f"under {parent} would be one; build them separately, with -o")
        seen[name] = file
        plans.append((file, str(parent / name)))

    def run(plan: tuple[str, str]) -> Outcome:
        file, folder = plan
        start = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "impactc", "build", file, "-o", folder,
                                 *flags], capture_output=True, text=True)
        return Outcome(file, folder, result.returncode, time.perf_counter() - start,
                       result.stdout + result.stderr)

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        outcomes = list(pool.map(run, plans))
    for o in outcomes:
        click.echo(f"== {o.file} -> {o.folder}")
        click.echo(o.output.rstrip())
    click.echo("\nsummary:")
    width = max(len(o.file) for o in outcomes)
    for o in outcomes:
        verdict = "up to date" if o.code == 0 and "is up to date" in o.output else \
            OUTCOME.get(o.code, f"exit {o.code}")
        click.echo(f"  {o.file:{width}s}  {verdict:20s} {o.seconds:6.1f} s  {o.folder}")
    return max(o.code for o in outcomes)
