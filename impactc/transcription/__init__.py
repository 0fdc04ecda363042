"""Transcription: Problem (IR 1) -> StageOcp (the stage form) -> Nlp (IR 2), by the method the
problem names; a problem with `uncertainty:` then becomes its scenario tree's Nlp."""

from __future__ import annotations

from collections.abc import Callable

from impactc.frontend.problem import Method, Problem
from impactc.registries import METHODS
from impactc.transcription.flat import flatten
from impactc.transcription.intervals import INTERVALS
from impactc.transcription.nlp import Nlp
from impactc.transcription.scenario_tree import scenario_tree
from impactc.transcription.stage_ocp import StageOcp
from impactc.transcription.staging import stage_form

# the implementation of every method in the registry: its interval, and how w is laid out
TRANSCRIBERS: dict[str, Callable[[StageOcp], Nlp]] = {
    "multiple_shooting": flatten,
    "single_shooting": lambda ocp: flatten(ocp, single=True),
    "direct_collocation": flatten,
}
assert set(TRANSCRIBERS) == set(METHODS) == set(INTERVALS), \
    "every registered method needs an interval and a layout"


def transcribe(problem: Problem, method: Method | None = None) -> Nlp:
    """The NLP of ``problem`` by its own method, or by ``method`` when given (--method, --N)."""
    chosen = method or problem.method
    nlp = TRANSCRIBERS[chosen.type](stage_form(problem, chosen))
    return nlp if problem.uncertainty is None else scenario_tree(nlp)
