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
MAX_POINTS = 200_000            # points of the horizon where the model is evaluated

LIFT = "set IMPACTC_NO_LIMITS=1 to lift impactc's limits"


def lifted() -> bool:
    return os.environ.get("IMPACTC_NO_LIMITS", "") not in ("", "0")


def over(value: int, limit: int) -> bool:
    return value > limit and not lifted()


# evaluations of the model per integration step, by integrator (direct collocation: degree)
EVALUATIONS = {"rk4": 4, "euler": 1, "discrete": 1}


def integration_points(method: dict) -> int:
    """Where a method evaluates the model over the horizon: N steps of its integrator, each
    of its stages (RK4's four, a collocation's degree), the measure of a transcription's size
    (its time and memory grow with it)."""
    collocation = method.get("type") == "direct_collocation" or \
        method.get("integrator") == "collocation"
    per_step = method.get("degree", 3) if collocation else \
        EVALUATIONS.get(method.get("integrator", "rk4"), 4)
    return int(method.get("N", 1)) * int(method.get("steps", 1)) * int(per_step)
