"""The horizon of a problem file: T fixed (a number, or an expression of the model's
constants), free (a decision variable with its guess and bounds), or a run-time parameter."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector
from impactc.frontend.expressions import ExprError, parse_expression, report_expression_error
from impactc.frontend.problem import Horizon, Parameter
from impactc.frontend.source import Source


def build_horizon(src: Source, data: dict, parameters: tuple[Parameter, ...],
             errors: Collector, constants: Any = None) -> Horizon:
    spec = (data.get("horizon") or {"T": 1.0})["T"]
    if isinstance(spec, str) and spec.strip() in {p.name for p in parameters}:
        spec = {"parameter": spec.strip()}  # `T: Tp` is the parameter horizon {parameter: Tp}
    elif isinstance(spec, str):
        spec = _constant_horizon(src, spec, parameters, constants or {}, errors)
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


def _constant_horizon(src: Source, text: str, parameters: tuple[Parameter, ...],
                      constants: Any, errors: Collector) -> float | None:
    """T as an expression of the model's constants (and pi): its value, or None after an
    error. An expression of parameters is refused, naming {parameter: name}."""
    where = ("horizon", "T")
    names = {p.name for p in parameters}
    try:
        expr = parse_expression(text, {**dict(constants), **{n: ca.SX.sym(n) for n in names}})
    except ExprError as err:
        report_expression_error(src, where, err, errors)
        return None
    used = sorted(s.name() for s in ca.symvar(expr) if s.name() in names) \
        if isinstance(expr, ca.SX) else []
    if used or not (isinstance(expr, ca.DM) or expr.is_constant()):
        errors.error(src.pos(where), "T as an expression takes constants and numbers only; for "
                     f"a horizon that is a run-time parameter{' (' + used[0] + ')' if used else ''}"
                     ", use T: {parameter: NAME}")
        return None
    return float(ca.evalf(expr))
