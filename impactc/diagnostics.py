"""One diagnostics type for every stage: a position in a file and a message."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True, order=True)
class Position:
    """A 1-based line and column in a file."""

    file: str
    line: int
    col: int

    def shifted(self, chars: int) -> Position:
        return Position(self.file, self.line, self.col + chars)


@dataclass(frozen=True)
class Diagnostic:
    position: Position
    message: str
    severity: str = "error"  # "error" | "warning"

    def __str__(self) -> str:
        p = self.position
        return f"{p.file}:{p.line}:{p.col}: {self.severity}: {self.message}"

    def to_json(self) -> dict:
        p = self.position
        return {"file": p.file, "line": p.line, "col": p.col,
                "severity": self.severity, "message": self.message}


class ImpactcError(Exception):
    """Root of impactc's errors."""


class ProblemError(ImpactcError):
    """The user's input has one or more problems; carries all of them."""

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics = sorted(diagnostics, key=lambda d: d.position)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


class SolverError(ImpactcError):
    """A solver ran but did not succeed."""


class Collector:
    """Gathers diagnostics so that independent errors are reported together."""

    def __init__(self) -> None:
        self.items: list[Diagnostic] = []

    def error(self, position: Position, message: str) -> None:
        self.items.append(Diagnostic(position, message))

    def warning(self, position: Position, message: str) -> None:
        self.items.append(Diagnostic(position, message, "warning"))

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.items.extend(diagnostics)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "warning"]

    def raise_if_errors(self) -> None:
        if self.errors:
            raise ProblemError(self.errors)


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """A ' (did you mean X?)' suffix, or '' when nothing is close."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
