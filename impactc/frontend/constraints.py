"""The constraint sub-language of a problem file: relations (`lo <= expr <= hi`, `a == b`)
normalized to expr within bounds free of decision variables, soft constraints and their
weights, the grid they hold on, and the contradictions found before any solver starts."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from impactc.errors import Collector
from impactc.frontend.expressions import (
    ExprError,
    Relation,
    parse_relation,
    report_expression_error,
    shape_of,
)
from impactc.frontend.problem import Constraint, Horizon, Model, Problem
from impactc.frontend.source import JsonPath, Source


def build_constraints(src: Source, data: dict, scope: dict[str, Any], with_previous: dict[str, Any],
                 model: Model, horizon: Horizon, T: Any, previous: Any,
                 errors: Collector) -> tuple[Constraint, ...]:
    decision = [model.x, model.u, model.z, previous, scope["t"]] + \
        ([T] if horizon.kind == "free" else [])
    result: list[Constraint] = []
    for i, spec in enumerate(data.get("constraints") or []):
        path = ("constraints", i, "expr")
        path_constraint = spec.get("at", "path") == "path"
        try:
            relation = parse_relation(spec["expr"], with_previous if path_constraint else scope)
        except ExprError as err:
            report_expression_error(src, path, err, errors)
            continue
        common = dict(at=spec.get("at", "path"), text=spec["expr"], position=src.pos(path),
                      include_first=spec.get("include_first", True),
                      include_last=spec.get("include_last", True),
                      soft=_soft(src, ("constraints", i, "soft"), spec.get("soft"), errors),
                      grid=_constraint_grid(src, i, spec, model, errors),
                      intervals=spec.get("intervals", "all"))
        if "intervals" in spec and common["grid"] != "integrator":
            errors.error(src.key_pos(("constraints", i, "intervals")), "'intervals' says "
                         "inside which intervals a grid: integrator constraint holds; this "
                         "one holds at the grid points only (add grid: integrator)")
        if spec.get("at", "path") != "path" and ("include_first" in spec or
                                                 "include_last" in spec):
            key = "include_first" if "include_first" in spec else "include_last"
            errors.warning(src.key_pos(("constraints", i, key)),
                           f"'{key}' only applies to path constraints; ignored at "
                           f"{spec['at']}")
        for e, lo, hi, eq in _normalize(relation, decision):
            # a soft constraint may be violated: only a hard one can be impossible
            if common["soft"] or _check_satisfiable(e, lo, hi, src.pos(path), errors):
                result.append(Constraint(expr=e, lower=lo, upper=hi, equality=eq, **common))
    _check_bounds_agree(result, errors)
    return tuple(result)


def _constraint_grid(src: Source, i: int, spec: dict, model: Model, errors: Collector) -> str:
    grid = spec.get("grid", "control")
    if grid == "integrator" and spec.get("at", "path") != "path":
        errors.error(src.pos(("constraints", i, "grid")), f"grid: integrator applies to path "
                     f"constraints; at {spec['at']} there is one point only")
    if grid == "integrator" and model.discrete:
        errors.error(src.pos(("constraints", i, "grid")), "a discrete model has no points "
                     "inside an interval: grid: integrator does not apply")
    return grid


def _soft(src: Source, path: JsonPath, spec: dict | None,
          errors: Collector) -> tuple[float, float] | None:
    if spec is None:
        return None
    weights = (float(spec.get("linear", 0.0)), float(spec.get("quadratic", 0.0)))
    if max(weights) <= 0:
        errors.error(src.key_pos(path), "a soft constraint needs a positive weight (linear or "
                     "quadratic): with none its slacks cost nothing and it would not hold at all")
    return weights


def _constant(value: Any) -> np.ndarray | None:
    """The numbers of a constant expression (no symbol in it), else None."""
    if isinstance(value, ca.DM):
        return value.full().ravel()
    if isinstance(value, (ca.SX, ca.MX)) and value.is_constant():
        return ca.DM(value).full().ravel()
    return None


def _check_satisfiable(expr: Any, lower: Any, upper: Any, position: Any,
                       errors: Collector) -> bool:
    """A constraint whose constant bounds cross, or whose constant value misses them, can never
    hold: found here, before any solver is started."""
    lo, hi = _constant(lower), _constant(upper)
    if lo is None or hi is None:
        return True
    crossed = [i for i in range(len(lo)) if lo[i] > hi[i]]
    if crossed:
        i = crossed[0]
        errors.error(position, f"this constraint can never hold: its lower bound {lo[i]:g} is "
                     f"above its upper bound {hi[i]:g}")
        return False
    value = _constant(expr)
    if value is not None and any(not lo[i] <= value[i] <= hi[i] for i in range(len(value))):
        errors.error(position, "this constraint can never hold: its expression is the constant "
                     f"{value[0]:g}, outside [{lo[0]:g}, {hi[0]:g}]" if len(value) == 1 else
                     "this constraint can never hold: a constant entry is outside its bounds")
        return False
    return True


def _check_bounds_agree(constraints: list[Constraint], errors: Collector) -> None:
    """Constant bounds on the same variable at the same place must leave room: x == 1 and
    x == 2 at t0, or u >= 3 with u <= 2, can never hold together."""
    known: dict[tuple[str, str, bool, bool], tuple[float, float, Any]] = {}
    for c in constraints:
        lo, hi = _constant(c.lower), _constant(c.upper)
        if lo is None or hi is None or not isinstance(c.expr, ca.SX) or c.soft:
            continue
        for i in range(c.expr.numel()):
            entry = c.expr[i]
            if not entry.is_symbolic():
                continue
            key = (str(entry), c.at, c.include_first, c.include_last)
            low, high, first = known.get(key, (-math.inf, math.inf, c.position))
            low, high = max(low, lo[i]), min(high, hi[i])
            if low > high:
                errors.error(c.position, f"this constraint contradicts the one at line "
                             f"{first.line}: together they bound {entry} to [{low:g}, {high:g}]"
                             ", which is empty")
                break
            known[key] = (low, high, first)


def _is_bound(value: Any, decision: list[Any]) -> bool:
    if isinstance(value, ca.DM):
        return True
    return not any(ca.depends_on(value, d) for d in decision if d.numel() > 0)


def _normalize(relation: Relation, decision: list[Any]) -> list[tuple[Any, Any, Any, bool]]:
    """Constraints as (expr, lower, upper, equality) with bounds free of decision variables."""
    ops, operands = relation.ops, relation.operands
    if len(ops) == 2:
        lo, mid, hi = operands if ops[0] == "<=" else operands[::-1]
        if _is_bound(lo, decision) and _is_bound(hi, decision):
            return [_broadcast(mid, lo, hi, False)]
        return _single("<=", lo, mid, decision) + _single("<=", mid, hi, decision)
    return _single(ops[0], operands[0], operands[1], decision)


def _single(op: str, left: Any, right: Any, decision: list[Any]) -> list[tuple]:
    inf = ca.DM(math.inf)
    if _is_bound(right, decision):
        expr, bound, flipped = left, right, False
    elif _is_bound(left, decision):
        expr, bound, flipped = right, left, True
    else:
        expr, bound, flipped = left - right, ca.DM(0), False
    if op == "==":
        return [_broadcast(expr, bound, bound, True)]
    upper_side = (op == "<=") != flipped  # expr <= bound
    return [_broadcast(expr, -inf, bound, False) if upper_side
            else _broadcast(expr, bound, inf, False)]


def _broadcast(expr: Any, lower: Any, upper: Any, equality: bool) -> tuple:
    n = max(shape_of(expr)[0] * shape_of(expr)[1], shape_of(lower)[0] * shape_of(lower)[1],
            shape_of(upper)[0] * shape_of(upper)[1])

    def spread(v: Any) -> Any:
        v = ca.vec(v)
        return ca.repmat(v, n, 1) if v.numel() == 1 and n > 1 else v

    return spread(expr), spread(lower), spread(upper), equality


# -- the state a measurement sets --

def with_x_current(problem: Problem) -> Problem:
    """Find the parameter that an initial equality pins the state to (x == x_meas)."""
    x = problem.model.x
    for c in problem.constraints:
        if c.at != "t0" or not c.equality or c.expr.shape[0] != x.shape[0]:
            continue
        for p in problem.parameters:
            if p.size != x.shape[0] or p.grid:
                continue
            if _equates(c, x, p.symbol):
                return replace(problem, x_current=p.name)
    return problem


def _equates(c: Constraint, x: Any, p: Any) -> bool:
    g = c.expr - c.lower
    if ca.depends_on(g, x) is False or not ca.jacobian(g, x).is_constant():
        return False
    if not np.allclose(np.array(ca.evalf(ca.jacobian(g, x))), np.eye(x.shape[0])):
        return False
    others = [s for s in ca.symvar(g) if not (ca.depends_on(x, s) or ca.depends_on(ca.vec(p), s))]
    if others:
        return False
    residual = ca.Function("r", [x, p], [ca.substitute(g, x, ca.vec(p))])
    rng = np.random.default_rng(0)
    value = residual(rng.standard_normal(x.shape), rng.standard_normal(p.shape))
    return bool(np.allclose(np.array(value), 0))
