"""The distributions of --vary and --noise: `normal(mean, std)`, `uniform(lo, hi)` and
`choice(a, b, ...)`, each argument a number or a JSON list of numbers (one per entry of a
vector). Parsed here, never evaluated: the text is data."""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np

from impactc.errors import UsageError

KINDS = {"normal": 2, "uniform": 2}  # choice: any number of values, at least one
_CALL = re.compile(r"^\s*([a-z]+)\s*\((.*)\)\s*$", re.S)


@dataclass(frozen=True)
class Distribution:
    kind: str  # normal | uniform | choice
    arguments: tuple[tuple[float, ...], ...]  # each argument as a vector (length 1: a scalar)
    text: str

    @property
    def size(self) -> int:
        """The entries it draws: the longest argument (scalars repeat)."""
        return max(len(a) for a in self.arguments)

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` values (the variable's entries), each argument broadcast to them."""
        if self.kind == "choice":
            picked = int(rng.integers(len(self.arguments)))
            return np.broadcast_to(np.array(self.arguments[picked]), (size,)).astype(float)
        a, b = (np.broadcast_to(np.array(v), (size,)) for v in self.arguments)
        if self.kind == "normal":
            return a + b * rng.standard_normal(size)
        return a + (b - a) * rng.random(size)


def parse(text: str, what: str) -> Distribution:
    """A distribution from its text; what (`--vary K=...`) names it in the message."""
    match = _CALL.match(text)
    known = "normal(mean, std), uniform(lo, hi) or choice(a, b, ...)"
    if not match or match[1] not in (*KINDS, "choice"):
        raise UsageError(f"{what}: '{text}' is not a distribution: use {known}")
    kind, inside = match[1], match[2]
    arguments = tuple(_argument(part, what) for part in _split(inside, what))
    if kind in KINDS and len(arguments) != KINDS[kind] or not arguments:
        raise UsageError(f"{what}: {kind} takes {KINDS.get(kind, 'one or more')} arguments, "
                         f"got {len(arguments)} in '{text}'")
    sizes = {len(a) for a in arguments} - {1}
    if len(sizes) > 1:
        raise UsageError(f"{what}: the vectors of '{text}' differ in length")
    if kind == "normal" and any(v < 0 for v in arguments[1]):
        raise UsageError(f"{what}: a standard deviation cannot be negative ('{text}')")
    if kind == "uniform" and any(lo > hi for lo, hi in
                                 zip(*np.broadcast_arrays(*arguments), strict=True)):
        raise UsageError(f"{what}: uniform(lo, hi) needs lo <= hi ('{text}')")
    return Distribution(kind, arguments, text.strip())


def _split(inside: str, what: str) -> list[str]:
    """The arguments: commas outside brackets separate them."""
    parts, depth, current = [], 0, ""
    for ch in inside:
        depth += {"[": 1, "]": -1}.get(ch, 0)
        if depth < 0:
            raise UsageError(f"{what}: unbalanced ']' in '{inside}'")
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return [p for p in (s.strip() for s in parts) if p] if inside.strip() else []


def _argument(text: str, what: str) -> tuple[float, ...]:
    try:
        value = json.loads(text)
    except ValueError:
        raise UsageError(f"{what}: '{text}' is not a number or a list of numbers") from None
    values = value if isinstance(value, list) else [value]
    if not values or not all(isinstance(v, int | float) and not isinstance(v, bool) and
                             math.isfinite(v) for v in values):
        raise UsageError(f"{what}: '{text}' is not a number or a list of finite numbers")
    return tuple(float(v) for v in values)
