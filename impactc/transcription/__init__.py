"""Transcription: Problem (IR 1) -> Nlp (IR 2), by the method the problem names."""

from __future__ import annotations

from collections.abc import Callable

from impactc.nlp import Nlp
from impactc.problem import Method, Problem
from impactc.transcription.collocation import direct_collocation
from impactc.transcription.shooting import multiple_shooting, single_shooting

METHODS: dict[str, Callable[[Problem, Method], Nlp]] = {
    "multiple_shooting": multiple_shooting,
    "single_shooting": single_shooting,
    "direct_collocation": direct_collocation,
}


def transcribe(problem: Problem, method: Method | None = None) -> Nlp:
    """The NLP of ``problem`` by its own method, or by ``method`` when given (--method, --N)."""
    chosen = method or problem.method
    return METHODS[chosen.type](problem, chosen)

