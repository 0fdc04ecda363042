"""The initial guess: per state, control or algebraic state, a number, an expression, one value
per grid point or a line {from, to}; or a whole trajectory from a `solve --json` file.

Everything is resolved here to numbers on the grid, so that every method and the exported
guess pools start from the same point."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector
from impactc.frontend.expressions import ExprError, parse_expression
from impactc.frontend.problem import Guess, Horizon, Model, Parameter, nominal_horizon
from impactc.frontend.source import Source, read_bounded

GUESS_FILE_LIMIT = 4 * 1024 * 1024
JSON_KEYS = (("x_opt", "states"), ("u_opt", "controls"), ("z_opt", "algebraic"))


class _Grid:
    """Evaluates a guess expression at the grid's times t_k = k T / N."""

    def __init__(self, model: Model, parameters: tuple[Parameter, ...], time: dict[str, Any],
                 horizon: Horizon, N: int) -> None:
        self.N = N
        self.time = time
        self.params = parameters
        self.scope = {**time, **model.constants, **{p.name: p.symbol for p in parameters}}
        self.T = nominal_horizon(horizon, parameters)

    def evaluate(self, text: str, points: int) -> np.ndarray:
        """``text`` at k = 0..points-1; raises ExprError."""
        expr = parse_expression(text, self.scope)
        if expr.numel() != 1:
            raise ExprError(0, f"a guess is a scalar, not {expr.size1()}x{expr.size2()}")
        symbols = [self.time["t"], self.time["T"]] + [p.symbol for p in self.params]
        function = ca.Function("guess", symbols, [expr])
        out = np.empty(points)
        for k in range(points):
            args = [k * self.T / self.N, self.T] + [_value_at(p, k) for p in self.params]
            out[k] = float(function(*args))
        return out


def _value_at(parameter: Parameter, k: int) -> np.ndarray:
    rows = parameter.values.reshape(-1, parameter.size)
    return rows[min(k, rows.shape[0] - 1)].reshape(parameter.shape, order="F")


def initial_guesses(src: Source, data: dict, model: Model, parameters: tuple[Parameter, ...],
                    time: dict[str, Any], horizon: Horizon, N: int,
                    errors: Collector) -> tuple[tuple[Guess, ...], float | None]:
    """The guesses on the grid, and the end time a guess file holds (for a free T)."""
    spec = data.get("initial_guess") or {}
    points = {v.name: N + 1 for v in model.states + model.algebraic}
    points.update({v.name: N for v in model.controls})
    guesses: dict[str, Guess] = {}
    T_guess = None
    if isinstance(spec.get("file"), str):
        from_file, T_guess = _from_file(src, spec["file"], model, points, errors)
        guesses.update(from_file)
    grid = _Grid(model, parameters, time, horizon, N)
    for name, entry in spec.items():
        if name == "file" and isinstance(entry, str):
            continue
        path = ("initial_guess", name)
        if name not in points:
            errors.error(src.key_pos(path), f"'{name}' is not a state, control or algebraic "
                         f"state{did_you_mean(name, list(points))}")
            continue
        values = _entry(src, path, entry, points[name], grid, errors)
        if values is not None:
            guesses[name] = Guess(name, tuple(values.tolist()))
    return tuple(guesses.values()), T_guess


def _entry(src: Source, path: tuple, entry: Any, points: int, grid: _Grid,
           errors: Collector) -> np.ndarray | None:
    try:
        if isinstance(entry, dict):
            start = _scalar(src, path + ("from",), entry["from"], grid, errors)
            end = _scalar(src, path + ("to",), entry["to"], grid, errors)
            if start is None or end is None:
                return None
            return start + (end - start) * np.arange(points) / grid.N
        if isinstance(entry, list):
            if len(entry) != points:
                errors.error(src.pos(path), f"a guess list has one value per grid point: "
                             f"{points} here (N = {grid.N}), not {len(entry)}")
                return None
            values = [_scalar(src, path + (i,), v, grid, errors) for i, v in enumerate(entry)]
            return None if any(v is None for v in values) else np.array(values, dtype=float)
        if isinstance(entry, str):
            return _finite(src, path, grid.evaluate(entry, points), errors)
        return np.full(points, float(entry))
    except ExprError as err:
        errors.error(src.char_pos(path, err.offset), err.message)
        return None


def _scalar(src: Source, path: tuple, value: Any, grid: _Grid,
            errors: Collector) -> float | None:
    """A number, or an expression that does not depend on t."""
    if not isinstance(value, str):
        return float(value)
    try:
        values = grid.evaluate(value, grid.N + 1)
    except ExprError as err:
        errors.error(src.char_pos(path, err.offset), err.message)
        return None
    if np.ptp(values) != 0:
        errors.error(src.pos(path), "here a guess is one number: an expression without t")
        return None
    return None if _finite(src, path, values, errors) is None else float(values[0])


def _finite(src: Source, path: tuple, values: np.ndarray,
            errors: Collector) -> np.ndarray | None:
    if not np.all(np.isfinite(values)):
        errors.error(src.pos(path), "the guess is not finite on the whole grid")
        return None
    return values


def _from_file(src: Source, name: str, model: Model, points: dict[str, int],
               errors: Collector) -> tuple[dict[str, Guess], float | None]:
    """The trajectories of a `solve --json` file, resampled to this grid where its N differs."""
    position = src.pos(("initial_guess", "file"))
    path = src.directory / name
    data = _read_json(path, name, position, errors)
    if data is None:
        return {}, None
    guesses = {}
    for key, kind in JSON_KEYS:
        trajectories = data.get(key)
        if not isinstance(trajectories, dict):
            errors.error(position, f"'{name}' has no '{key}': a guess file is what `impactc "
                         "solve --json` writes")
            return {}, None
        for variable in getattr(model, kind):
            values = trajectories.get(variable.name)
            if values is None:
                continue
            array = _numbers(values)
            if array is None:
                errors.error(position, f"in '{name}', {key}.{variable.name} is not a list of "
                             "finite numbers")
                continue
            guesses[variable.name] = Guess(variable.name, tuple(
                _resample(array, points[variable.name]).tolist()))
    T = data.get("T")
    return guesses, float(T) if isinstance(T, (int, float)) and math.isfinite(T) else None


def _read_json(path: Path, name: str, position: Any, errors: Collector) -> dict | None:
    if not path.exists():
        errors.error(position, f"the guess file '{name}' does not exist (relative to the "
                     "problem file)")
        return None
    try:  # a regular file, read no further than the limit (/proc files say they are empty)
        text = read_bounded(path, GUESS_FILE_LIMIT)
    except ValueError as err:
        errors.error(position, f"the guess file '{name}': {err}")
        return None
    try:
        data = json.loads(text)
    except (UnicodeDecodeError, ValueError, RecursionError):
        errors.error(position, f"the guess file '{name}' is not JSON (or nests too deeply)")
        return None
    if not isinstance(data, dict):
        errors.error(position, f"the guess file '{name}' is not what `impactc solve --json` "
                     "writes")
        return None
    return data


def _numbers(values: Any) -> np.ndarray | None:
    if not isinstance(values, list) or not values or \
            not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return None
    try:  # an integer of 400 digits is no double
        array = np.array(values, dtype=float)
    except OverflowError:
        return None
    return array if np.all(np.isfinite(array)) else None


def _resample(values: np.ndarray, points: int) -> np.ndarray:
    """Linear in normalized time, so that a solution on another grid seeds this one."""
    if len(values) == points:
        return values
    if len(values) == 1:
        return np.full(points, values[0])
    return np.interp(np.linspace(0, 1, points), np.linspace(0, 1, len(values)), values)
