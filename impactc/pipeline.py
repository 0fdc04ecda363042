"""The pipeline, stage by stage: each arrow is one call."""

from __future__ import annotations

from pathlib import Path

from impactc.nlp import Nlp
from impactc.overrides import Overrides, apply_parameters, apply_to_source
from impactc.problem import Problem
from impactc.semantics import build_problem
from impactc.source import load_source
from impactc.transcription import transcribe
from impactc.validation import validate


def load_problem(path: str | Path, overrides: Overrides | None = None) -> Problem:
    """source -> validation -> problem (IR 1); raises ProblemError with every diagnostic."""
    overrides = overrides or Overrides()
    source = apply_to_source(load_source(path), overrides)
    validated = apply_parameters(validate(source), overrides.parameters)
    return build_problem(validated)


def compile_nlp(path: str | Path, overrides: Overrides | None = None) -> Nlp:
    """source -> validation -> problem -> transcription (IR 2)."""
    return transcribe(load_problem(path, overrides))
