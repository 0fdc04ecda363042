"""One diagnostics type for every stage: a position in a file and a message.

The errors that carry them, and the Collector that gathers them, are in impactc.errors."""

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


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """A ' (did you mean X?)' suffix, or '' when nothing is close."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
