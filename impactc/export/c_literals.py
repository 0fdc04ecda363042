"""C literals for the templates: numbers, integers and strings written once, the same way in
every exported file (a float as Python's shortest round-trip repr, infinity as HUGE_VAL)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def c_double(value: float) -> str:
    """One number as a C double literal that reads back to the same value."""
    v = float(value)
    if np.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    if np.isnan(v):  # the front end refuses NaN; a literal that compiles says where it came from
        raise ValueError("NaN has no C literal")
    return repr(v)


def c_numbers(values: Any) -> str:
    """The numbers of an array, flattened in C order, as an initializer list (never empty)."""
    flat = np.asarray(values, dtype=float).ravel()
    return ", ".join(c_double(v) for v in flat) if flat.size else "0"


def c_ints(values: Any) -> str:
    flat = np.asarray(values, dtype=int).ravel()
    return ", ".join(str(int(v)) for v in flat) if flat.size else "0"


def c_strings(names: list[str]) -> str:
    """C string literals (JSON's escapes are C's for the names the front end allows)."""
    return ", ".join(json.dumps(n) for n in names) if names else '""'


def c_option(value: Any) -> Any:
    """An option's value as the templates print it: a float as a literal, a bool as 0/1."""
    if isinstance(value, bool):
        return int(value)
    return c_double(value) if isinstance(value, float) else value
