"""The model stage: IMPACT's model format (inline, file, external CasADi Function, FMU) to CasADi.

Input is schema-valid model data; output is a frozen Model whose expressions are CasADi
symbols and expressions. All independent errors are collected, each with its position.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector
from impactc.frontend.expressions import ExprError, parse_expression, shape_of
from impactc.frontend.external_models import build_external, symbolic_type
from impactc.frontend.problem import Model, ModelParameter, Variable
from impactc.frontend.source import JsonPath, ModelSource


def _variables(data: dict, key: str) -> tuple[Variable, ...]:
    items = data.get(key) or []
    if isinstance(items, dict):  # outputs: {inline: {...}} declares by definition
        return tuple(Variable(name) for name in items.get("inline", {}))
    return tuple(Variable(v["name"], v.get("unit", ""), v.get("description", ""),
                          float(v.get("scale", 1.0))) for v in items)


def declared_names(data: dict) -> dict[str, tuple[str, JsonPath]]:
    """Every name the model declares: name -> (kind, path of its declaration)."""
    names: dict[str, tuple[str, JsonPath]] = {}
    for key, kind in [("differential_states", "state"), ("algebraic_states", "algebraic state"),
                      ("controls", "control"), ("parameters", "parameter")]:
        for i, item in enumerate(data.get(key) or []):
            names.setdefault(item["name"], (kind, (key, i, "name")))
    outputs = data.get("outputs")
    if isinstance(outputs, list):
        for i, item in enumerate(outputs):
            names.setdefault(item["name"], ("output", ("outputs", i, "name")))
    elif isinstance(outputs, dict):
        for name in outputs.get("inline", {}):
            names.setdefault(name, ("output", ("outputs", "inline", name)))
    inline = (data.get("equations") or {}).get("inline") or {}
    for name in inline.get("outputs") or {}:
        names.setdefault(name, ("output", ("equations", "inline", "outputs", name)))
    for name in ((data.get("constants") or {}).get("inline") or {}):
        names.setdefault(name, ("constant", ("constants", "inline", name)))
    return names


def model_parameters(data: dict, where: ModelSource) -> tuple[ModelParameter, ...]:
    return tuple(ModelParameter(p["name"], p["value"], p.get("unit", ""),
                                p.get("description", ""), where.prefix + ("parameters", i))
                 for i, p in enumerate(data.get("parameters") or []))


def evaluate(text: Any, scope: Mapping[str, Any], where: ModelSource, path: JsonPath,
             errors: Collector) -> Any:
    """One expression (or number) at ``path``; None after reporting an error."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return ca.DM(float(text))
    try:
        return parse_expression(str(text), scope)
    except ExprError as err:
        for problem in [err, *getattr(err, "others", [])]:
            errors.error(where.char_pos(path, problem.offset), problem.message)
        return None


def build_constants(data: dict, where: ModelSource, errors: Collector) -> dict[str, Any]:
    constants: dict[str, Any] = {}
    for name, text in ((data.get("constants") or {}).get("inline") or {}).items():
        value = evaluate(text, constants, where, ("constants", "inline", name), errors)
        if value is None:
            continue
        if not isinstance(value, ca.DM):
            errors.error(where.pos("constants", "inline", name),
                         f"constant '{name}' must be a number or an expression of constants")
            continue
        if not np.all(np.isfinite(np.array(value))):
            errors.error(where.pos("constants", "inline", name), f"constant '{name}' must be "
                         "finite (a number beyond 1.8e308 is infinite in double precision)")
        constants[name] = value  # known, so that its uses are not reported again
    return constants


def time_names(t: Any, T: Any, N: int) -> dict[str, Any]:
    """The built-in names of time: t, the horizon T, the number of intervals N and the
    interval length dt = T/N (an expression of the decision variable T when T is free)."""
    return {"t": t, "T": T, "N": ca.DM(N), "dt": T / N}


def build_model(data: dict, where: ModelSource, parameters: Mapping[str, Any],
                time: Mapping[str, Any], errors: Collector) -> Model | None:
    """Build the model; ``parameters`` maps parameter names to their symbols, ``time`` the names of
    `time_names`."""
    states = _variables(data, "differential_states")
    algebraic = _variables(data, "algebraic_states")
    controls, outputs = _variables(data, "controls"), _variables(data, "outputs")
    external = (data.get("equations") or {}).get("external")
    symbolic = symbolic_type(external, where.directory)
    x, z, u = (_stacked(symbolic, kind, variables) for kind, variables in
               (("x", states), ("z", algebraic), ("u", controls)))
    constants = build_constants(data, where, errors)
    for i, item in enumerate(data.get("outputs") if isinstance(data.get("outputs"), list) else []):
        if "scale" in item:
            errors.error(where.key_pos("outputs", i, "scale"), "an output is computed, not "
                         "solved for: 'scale' applies to states, controls and algebraic states")
    scope: dict[str, Any] = {"x": x, "u": u, "z": z, **time}
    scope.update({v.name: x[i] for i, v in enumerate(states)})
    scope.update({v.name: z[i] for i, v in enumerate(algebraic)})
    scope.update({v.name: u[i] for i, v in enumerate(controls)})
    scope.update(constants)
    scope.update(parameters)
    common = dict(states=states, algebraic=algebraic, controls=controls, x=x, z=z, u=u,
                  constants=constants, parameters=model_parameters(data, where), symbolic=symbolic)
    if external:
        return build_external(external, where, common, parameters, outputs, errors)
    inline = data["equations"]["inline"]
    output_exprs = _build_outputs(data, inline, scope, where, errors)
    outputs = outputs or tuple(Variable(name) for name in output_exprs)
    kind = "discrete" if "discrete" in inline else "ode"
    if "discrete" in inline and "ode" in inline:
        errors.error(where.key_pos("equations", "inline", "discrete"), "a model is continuous "
                     "(ode) or discrete (discrete: the next state), not both")
    if kind == "discrete" and algebraic:
        errors.error(where.key_pos("equations", "inline", "discrete"), "a discrete model has "
                     "no algebraic states: write them into the next-state map")
    ode = _build_ode(inline.get(kind) or {}, kind, states, scope, where, errors)
    alg = _build_alg(inline.get("alg") or [], algebraic, scope, where, errors)
    # After an error, go on with zeros so that the rest of the file is still checked.
    ode = ca.DM.zeros(len(states)) if ode is None else ode
    alg = ca.DM.zeros(len(algebraic)) if alg is None else alg
    ode_positions = tuple(where.pos("equations", "inline", kind, v.name) for v in states)
    alg_positions = tuple(where.pos("equations", "inline", "alg", i)
                          for i in range(len(algebraic)))
    return Model(outputs=outputs, ode=ode, alg=alg, output_exprs=output_exprs,
                 ode_positions=ode_positions, alg_positions=alg_positions,
                 discrete=kind == "discrete", **common)


def _stacked(symbolic: Any, kind: str, variables: tuple[Variable, ...]) -> Any:
    """SX: one named symbol per variable, so that printed expressions read like the model.
    MX: one symbol for the vector, as MX Function inputs must be pure symbols."""
    if symbolic is ca.SX and variables:
        return ca.vertcat(*[ca.SX.sym(v.name) for v in variables])
    return symbolic.sym(kind, len(variables))


def _build_outputs(data: dict, inline: dict, scope: dict[str, Any], where: ModelSource,
                   errors: Collector) -> dict[str, Any]:
    """Outputs in definition order; each may use the ones before it (and is put in scope)."""
    definitions: list[tuple[str, Any, JsonPath]] = []
    top = data.get("outputs")
    if isinstance(top, dict):
        definitions += [(n, e, ("outputs", "inline", n)) for n, e in top["inline"].items()]
    definitions += [(n, e, ("equations", "inline", "outputs", n))
                    for n, e in (inline.get("outputs") or {}).items()]
    exprs: dict[str, Any] = {}
    for name, text, path in definitions:
        value = evaluate(text, scope, where, path, errors)
        if value is not None:
            exprs[name] = value
            scope[name] = value
    if isinstance(top, list):
        for i, declared in enumerate(top):
            if declared["name"] not in exprs:
                errors.error(where.pos("outputs", i, "name"),
                             f"output '{declared['name']}' is declared but has no definition in "
                             "equations.inline.outputs")
    return exprs


def _build_ode(ode_data: dict, kind: str, states: tuple[Variable, ...], scope: dict[str, Any],
               where: ModelSource, errors: Collector) -> Any:
    """The right-hand sides dx/dt (kind "ode"), or the next states x+ ("discrete")."""
    names = [s.name for s in states]
    what = "ODE" if kind == "ode" else "next-state equation"
    rhs: list[Any] = []
    ok = True
    for i, state in enumerate(states):
        if state.name not in ode_data:
            errors.error(where.pos("differential_states", i, "name"),
                         f"differential state '{state.name}' has no {what} "
                         f"(add '{state.name}: ...' under equations.inline.{kind})")
            ok = False
            continue
        value = evaluate(ode_data[state.name], scope, where,
                         ("equations", "inline", kind, state.name), errors)
        if value is not None and shape_of(value) != (1, 1):
            errors.error(where.pos("equations", "inline", kind, state.name),
                         f"the {what} of '{state.name}' must be a scalar, not "
                         f"{shape_of(value)[0]}x{shape_of(value)[1]}")
            value = None
        ok = ok and value is not None
        rhs.append(value)
    for key in ode_data:
        if key not in names:
            errors.error(where.key_pos("equations", "inline", kind, key),
                         f"'{key}' in {kind} is not a differential state"
                         f"{did_you_mean(key, names)}")
            ok = False
    return ca.vertcat(*rhs) if ok and rhs else (scope["x"] * 0 if ok else None)


def _build_alg(alg_data: list, algebraic: tuple[Variable, ...], scope: dict[str, Any],
               where: ModelSource, errors: Collector) -> Any:
    if len(alg_data) != len(algebraic):
        at = where.pos("equations", "inline", "alg") if alg_data else where.pos("equations")
        errors.error(at, f"the model has {len(algebraic)} algebraic state(s) but "
                     f"{len(alg_data)} algebraic equation(s): one 'alg' entry per algebraic state")
        return None
    values = []
    for i, text in enumerate(alg_data):
        value = evaluate(text, scope, where, ("equations", "inline", "alg", i), errors)
        if value is None:
            return None
        if value.numel() != 1:
            errors.error(where.pos("equations", "inline", "alg", i),
                         f"an algebraic equation is one scalar residual; this one has "
                         f"{value.shape[0]}x{value.shape[1]} entries")
            return None
        values.append(ca.vec(value))
    return ca.vertcat(*values) if values else scope["z"] * 0
