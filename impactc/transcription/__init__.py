"""Transcription: Problem (IR 1) -> Nlp (IR 2), by the method the problem names."""

from __future__ import annotations

from collections.abc import Callable

from impactc.frontend.problem import Method, Problem
from impactc.registries import METHODS
from impactc.transcription.collocation import direct_collocation
from impactc.transcription.nlp import Nlp
from impactc.transcription.shooting import multiple_shooting, single_shooting

# the implementation of every method in the registry
TRANSCRIBERS: dict[str, Callable[[Problem, Method], Nlp]] = {
    "multiple_shooting": multiple_shooting,
    "single_shooting": single_shooting,
    "direct_collocation": direct_collocation,
}
assert set(TRANSCRIBERS) == set(METHODS), "every registered method needs a transcriber"


def transcribe(problem: Problem, method: Method | None = None) -> Nlp:
    """The NLP of ``problem`` by its own method, or by ``method`` when given (--method, --N)."""
    chosen = method or problem.method
    return TRANSCRIBERS[chosen.type](problem, chosen)
