"""The horizon of a problem file: T fixed (a number, or an expression of the model's
constants), free (a decision variable with its guess and bounds), a run-time parameter, or
an expression of scalar run-time parameters (and constants)."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector
from impactc.frontend.expressions import ExprError, parse_expression, report_expression_error
from impactc.frontend.problem import Horizon, Parameter, nominal_horizon
from impactc.frontend.source import Source


def build_horizon(src: Source, data: dict, parameters: tuple[Parameter, ...],
             errors: Collector, constants: Any = None) -> Horizon:
    spec = (data.get("horizon") or {"T": 1.0})["T"]
    if isinstance(spec, str) and spec.strip() in {p.name for p in parameters}:
        spec = {"parameter": spec.strip()}  # `T: Tp` is the parameter horizon {parameter: Tp}
    elif isinstance(spec, str):
        spec = _expression_horizon(src, spec, parameters, constants or {}, errors)
        if isinstance(spec, Horizon):
            return spec
        if spec is None:
            return Horizon("fixed", value=1.0)
    if not isinstance(spec, dict):
        if not (math.isfinite(float(spec)) and float(spec) > 0):
            errors.error(src.pos(("horizon", "T")), f"the horizon T must be a finite positive "
                         f"number, not {spec}")
            return Horizon("fixed", value=1.0)
        return Horizon("fixed", value=float(spec))
    if "parameter" in spec:
        name = spec["parameter"]
        match = [p for p in parameters if p.name == name]
        position = src.pos(("horizon", "T", "parameter"))
        if not match:
            errors.error(position, f"unknown parameter '{name}'"
                         f"{did_you_mean(name, [p.name for p in parameters])}")
        elif match[0].size != 1 or match[0].grid:
            errors.error(position, f"the horizon parameter '{name}' must be a scalar without grid")
        return Horizon("parameter", parameter=name)
    horizon = Horizon("free", guess=float(spec["guess"]), min=float(spec.get("min", 0.0)),
                      max=float(spec.get("max", math.inf)))
    for key in ("guess", "min"):
        if not math.isfinite(getattr(horizon, key)):
            errors.error(src.pos(("horizon", "T", key)), f"the horizon's {key} must be finite")
            return Horizon("free", guess=1.0, min=0.0, max=math.inf)
    if not horizon.min <= horizon.guess <= horizon.max:
        errors.error(src.pos(("horizon", "T", "guess")),
                     f"the guess {horizon.guess} is outside [min, max] = "
                     f"[{horizon.min}, {horizon.max}]")
    return horizon


def _expression_horizon(src: Source, text: str, parameters: tuple[Parameter, ...],
                        constants: Any, errors: Collector) -> float | Horizon | None:
    """T as an expression: its value where it takes constants only, the horizon of kind
    "expression" where it takes scalar parameters without grid, None after an error."""
    where = ("horizon", "T")
    symbols = {p.name: ca.SX.sym(p.name, *p.shape) for p in parameters}
    try:
        expr = parse_expression(text, {**dict(constants), **symbols})
    except ExprError as err:
        report_expression_error(src, where, err, errors)
        return None
    if isinstance(expr, (int, float)):
        expr = ca.DM(expr)
    if expr.shape != (1, 1):
        errors.error(src.pos(where), f"the horizon T must be a scalar, not {expr.shape[0]}x"
                     f"{expr.shape[1]}")
        return None
    if isinstance(expr, ca.DM) or expr.is_constant():
        value = float(ca.evalf(expr))
        if not (math.isfinite(value) and value > 0):
            errors.error(src.pos(where), f"the horizon T must be a finite positive number, "
                         f"not {text} = {value}")
            return None
        return value
    used = {p.name for p in parameters if ca.depends_on(expr, symbols[p.name])}
    unfit = [p.name for p in parameters if p.name in used and (p.size != 1 or p.grid)]
    if unfit:
        errors.error(src.pos(where), f"the horizon T takes scalar parameters without grid; "
                     f"'{unfit[0]}' is not one")
        return None
    names = tuple(p.name for p in parameters if p.name in used)
    horizon = Horizon("expression", parameters=names, text=text.strip(), expression=ca.Function(
        "horizon", [symbols[n] for n in names], [expr], list(names), ["T"]))
    nominal = nominal_horizon(horizon, parameters)
    if not (math.isfinite(nominal) and nominal > 0):
        errors.error(src.pos(where), f"the horizon T = {text.strip()} is {nominal} at the "
                     "parameters' values; it must be finite and positive")
    return horizon
