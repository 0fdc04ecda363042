"""The pipeline, stage by stage: each arrow is one call."""

from __future__ import annotations

from pathlib import Path

from impactc.problem import Problem
from impactc.semantics import build_problem
from impactc.source import load_source
from impactc.validation import ValidatedInput, validate


def check_file(path: str | Path) -> tuple[ValidatedInput, Problem]:
    """source -> validation -> problem (IR 1); raises ProblemError with every diagnostic."""
    source = load_source(path)
    validated = validate(source)
    problem = build_problem(validated)
    return validated, problem


def load_problem(path: str | Path) -> Problem:
    return check_file(path)[1]
