"""The bounds on what impactc reads, so that no input file runs it out of time or memory.

Each is far above what a controller needs; IMPACTC_NO_LIMITS=1 lifts them for a user who means
it (the error says so)."""

from __future__ import annotations

import os

MAX_FILE_BYTES = 4_000_000      # a problem or model file
MAX_INTERVALS = 10_000          # N
MAX_STEPS = 1_000               # integration steps per interval
MAX_PARAMETER_ENTRIES = 100_000  # the numbers of one parameter
MAX_VARIABLES = 2_000           # states, controls or algebraic states of a model

LIFT = "set IMPACTC_NO_LIMITS=1 to lift impactc's limits"


def lifted() -> bool:
    return os.environ.get("IMPACTC_NO_LIMITS", "") not in ("", "0")


def over(value: int, limit: int) -> bool:
    return value > limit and not lifted()
