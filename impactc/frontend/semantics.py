"""Semantic analysis: schema-valid data to IR 1 (Problem), with every check the schema can't do.

Names, shapes, parameter values, expressions, solver and method choices are checked here;
every independent error is collected with its position before anything is raised.
"""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector, UsageError
from impactc.frontend import limits, solver_options
from impactc.frontend.constraints import build_constraints, with_x_current
from impactc.frontend.export_section import export_section
from impactc.frontend.expressions import (
    PREVIOUS,
    ExprError,
    parse_expression,
    report_expression_error,
    shape_of,
)
from impactc.frontend.guesses import initial_guesses
from impactc.frontend.horizon import build_horizon
from impactc.frontend.identifiers import identifier_problem
from impactc.frontend.model import build_model, declared_names, model_parameters, time_names
from impactc.frontend.problem import (
    U_PREV,
    Method,
    Model,
    Parameter,
    Problem,
    SolverConfig,
    Term,
)
from impactc.frontend.source import JsonPath, ModelSource, Source
from impactc.frontend.uncertainty import build_uncertainty
from impactc.frontend.validation import ValidatedInput
from impactc.registries import (
    DEFAULT_QPSOL,
    QPSOLS,
    SOLVERS,
    default_solver,
)

BUILTINS = {"x": "the stacked differential states", "u": "the stacked controls",
            "z": "the stacked algebraic states", "t": "time", "T": "the horizon length",
            "N": "the number of intervals", "dt": "the interval length T/N"}


def build_problem(validated: ValidatedInput) -> Problem:
    src, data = validated.source, validated.source.data
    errors = Collector()
    errors.extend(validated.schema_errors)  # one round: the schema's errors with the rest
    _check_name(src, data["name"], errors)
    model_names = declared_names(validated.model_data)
    _check_unique_names(src, data, validated.model_where, model_names, errors)
    symbolic = _symbolic(validated)
    method = _method(src, data, validated.model_data, errors)
    parameters = _parameters(src, data, validated, symbolic, method.N, errors)
    t, T = symbolic.sym("t"), symbolic.sym("T")
    param_symbols = {p.name: p.symbol for p in parameters}
    time = time_names(t, T, method.N)
    model = build_model(validated.model_data, validated.model_where, param_symbols, time, errors)
    if model is None:
        errors.raise_if_errors()
    assert model is not None
    _warn_shadowing(validated.model_where, model, model_names, errors)
    scope = _problem_scope(model, param_symbols, time)
    previous = symbolic.sym("previous_u", model.nu)
    with_previous = {**scope, PREVIOUS: {"u": previous, **{v.name: previous[i] for i, v in
                                                           enumerate(model.controls)}}}
    horizon = build_horizon(src, data, parameters, errors, model.constants)
    objective = _objective(src, data, scope, with_previous, model.discrete, errors)
    constraints = build_constraints(src, data, scope, with_previous, model, horizon, T, previous,
                               errors)
    uses_previous = model.nu > 0 and any(ca.depends_on(e, previous) for e in
                        [t.expr for t in objective] + [c.expr for c in constraints])
    if uses_previous:
        parameters = _with_u_prev(src, data, model, parameters, symbolic,
                                  validated.created_values.get(U_PREV), errors)
    elif U_PREV in validated.created_values:
        raise UsageError(f"--set: unknown parameter '{U_PREV}': the problem has no previous()")
    guesses, T_guess = initial_guesses(src, data, model, parameters, time, horizon, method.N,
                                       errors)
    if T_guess is not None and horizon.kind == "free":
        horizon = replace(horizon, guess=min(max(T_guess, horizon.min), horizon.max))
    solver = _solver(src, data, errors)
    problem = Problem(
        name=data["name"], description=data.get("description", ""), file=src.file, model=model,
        parameters=parameters, horizon=horizon, initial_guess=guesses,
        objective=objective, constraints=constraints, method=method, solver=solver,
        uncertainty=build_uncertainty(src, data, parameters, method, solver, errors),
        **export_section(src, data, errors), t=t, T=T,
        source_hash=_hash(validated), warnings=tuple(errors.warnings),
        inputs=_inputs(validated), previous=previous if uses_previous else None)
    errors.raise_if_errors()
    return with_x_current(problem)


def _hash(validated: ValidatedInput) -> str:
    digest = hashlib.sha256()
    digest.update(repr(validated.source.data).encode())
    digest.update(repr(validated.model_data).encode())
    return digest.hexdigest()


def _inputs(validated: ValidatedInput) -> tuple[str, ...]:
    """The files the problem is read from: the problem file, its model file, the model's
    external equations (a .casadi Function, an FMU), as paths the user's make can use."""
    files = [validated.source.file]
    model_file = validated.model_where.source.file
    if model_file != validated.source.file:
        files.append(model_file)
    external = (validated.model_data.get("equations") or {}).get("external")
    if isinstance(external, dict) and isinstance(external.get("file_name"), str):
        files.append(str(Path(model_file).parent / external["file_name"]))
    guess_file = (validated.source.data.get("initial_guess") or {}).get("file")
    if isinstance(guess_file, str):
        files.append(str(Path(validated.source.file).parent / guess_file))
    return tuple(files)


def _symbolic(validated: ValidatedInput) -> Any:
    from impactc.frontend.external_models import symbolic_type
    external = (validated.model_data.get("equations") or {}).get("external")
    return symbolic_type(external, validated.model_where.directory)


def _check_name(src: Source, name: str, errors: Collector) -> None:
    problem = identifier_problem(name, prefix=True)
    if problem:
        errors.error(src.pos(("name",)), problem)


def _check_unique_names(src: Source, data: dict, where: ModelSource,
                        model_names: dict[str, tuple[str, JsonPath]], errors: Collector) -> None:
    seen: dict[str, str] = {}
    model = where.source.data if where.prefix == () else src.data["model"]
    for kind_key, kind in [("differential_states", "state"), ("algebraic_states", "algebraic "
                           "state"), ("controls", "control"), ("parameters", "parameter")]:
        for i, item in enumerate(model.get(kind_key) or []):
            _claim(item["name"], kind, where.pos(kind_key, i, "name"), seen, errors)
    for name, (kind, path) in model_names.items():
        if kind in ("output", "constant"):
            _claim(name, kind, where.pos(*path) if kind != "constant" else where.key_pos(*path),
                   seen, errors)
    for name in data.get("parameters") or {}:
        _claim(name, "parameter", src.key_pos(("parameters", name)), seen, errors)


def _claim(name: str, kind: str, position: Any, seen: dict[str, str], errors: Collector) -> None:
    problem = identifier_problem(name)
    if problem:
        errors.error(position, problem)
    elif name in seen:
        errors.error(position, f"the name '{name}' is used twice: for a {seen[name]} and for a "
                     f"{kind} (names are unique across states, controls, outputs, constants "
                     "and parameters)")
    else:
        seen[name] = kind


def _warn_shadowing(where: ModelSource, model: Model, model_names: dict,
                    errors: Collector) -> None:
    # a single control named u (state x, algebraic state z) is the stacked vector itself
    same = {"u": ("control", model.nu), "x": ("state", model.nx), "z": ("algebraic state",
                                                                       model.nz)}
    sizes = {"u": model.nu, "x": model.nx, "z": model.nz}
    for name, (kind, path) in model_names.items():
        if name in same and same[name] == (kind, 1):
            continue
        if name in sizes and sizes[name] == 0:  # the built-in is empty: nothing is hidden
            continue
        if name in ("dt", "T") and kind in ("state", "control"):
            continue  # a time step or a horizon as a decision variable: the user's own
        if name in BUILTINS:
            errors.warning(where.pos(*path) if kind != "constant" else where.key_pos(*path),
                           f"the {kind} '{name}' hides the built-in '{name}' "
                           f"({BUILTINS[name]}) in expressions")


def _problem_scope(model: Model, params: dict[str, Any], time: dict[str, Any]) -> dict[str, Any]:
    scope: dict[str, Any] = {**time, "x": model.x, "u": model.u, "z": model.z}
    scope.update({v.name: model.x[i] for i, v in enumerate(model.states)})
    scope.update({v.name: model.z[i] for i, v in enumerate(model.algebraic)})
    scope.update({v.name: model.u[i] for i, v in enumerate(model.controls)})
    scope.update(model.constants)
    scope.update(model.output_exprs)
    scope.update(params)
    return scope


# -- parameters --

def _parameters(src: Source, data: dict, validated: ValidatedInput, symbolic: Any, N: int,
                errors: Collector) -> tuple[Parameter, ...]:
    result = []
    for name, spec in (data.get("parameters") or {}).items():
        shape = _shape(spec.get("shape", 1))
        grid = spec.get("grid", "")
        entries = shape[0] * shape[1] * (N + 1 if grid else 1)
        if limits.over(entries, limits.MAX_PARAMETER_ENTRIES):
            errors.error(src.pos(("parameters", name, "shape")), f"the parameter '{name}' has "
                         f"{entries:,d} numbers; impactc's limit is "
                         f"{limits.MAX_PARAMETER_ENTRIES:,d} ({limits.LIFT})")
            continue
        values = _parameter_values(src, ("parameters", name, "value"), spec["value"], shape,
                                   {"": 1, "control": N, "control+": N + 1}[grid], grid, errors)
        result.append(Parameter(name, shape, values, grid, symbolic.sym(name, *shape),
                                spec.get("unit", ""), spec.get("description", "")))
    for mp in model_parameters(validated.model_data, validated.model_where):
        value = np.array(mp.value, dtype=float)
        shape = (value.size, 1) if value.ndim <= 1 else value.shape
        if not np.all(np.isfinite(value)):
            errors.error(validated.model_where.source.pos(mp.path + ("value",)),
                         f"the value of model parameter '{mp.name}' must be finite")
        result.append(Parameter(mp.name, shape, value.reshape(1, -1, order="F"), "",
                                symbolic.sym(mp.name, *shape), mp.unit, mp.description))
    return tuple(result)


def _shape(shape: Any) -> tuple[int, int]:
    return (shape, 1) if isinstance(shape, int) else (shape[0], shape[1])


def _parameter_values(src: Source, path: JsonPath, value: Any, shape: tuple[int, int],
                      copies: int, grid: str, errors: Collector) -> np.ndarray:
    """One column-major row per grid copy; a value of the parameter's shape fills every copy."""
    size = shape[0] * shape[1]
    array = _as_array(value)
    if array is None:
        errors.error(src.pos(path), "rows of a matrix value must all have the same length")
        return np.zeros((copies, size))
    if not np.all(np.isfinite(array)):
        errors.error(src.pos(path), "parameter values must be finite numbers")
    one = _fit(array, shape)
    if one is not None:
        return np.tile(one, (copies, 1))
    if grid and array.ndim >= 1 and array.shape[0] == copies:
        rows = [_fit(array[k], shape) for k in range(copies)]
        if all(r is not None for r in rows):
            return np.array(rows)
    expected = f"{shape[0]}x{shape[1]}" if shape[1] > 1 else f"{shape[0]}"
    got = "x".join(str(n) for n in array.shape) or "1"
    per_grid = f", or {copies} values of that shape (one per grid point)" if grid else ""
    errors.error(src.pos(path), f"the value has shape {got} but the parameter's shape is "
                 f"{expected}{per_grid}")
    return np.zeros((copies, size))


def _as_array(value: Any) -> np.ndarray | None:
    try:
        return np.array(value, dtype=float)
    except ValueError:
        return None


def _fit(array: np.ndarray, shape: tuple[int, int]) -> np.ndarray | None:
    """A value as a column-major row of the shape's size, or None if it doesn't fit."""
    rows, cols = shape
    if array.ndim == 0:
        return np.full(rows * cols, float(array))
    if array.ndim == 1 and cols == 1 and array.size == rows:
        return array.copy()
    if array.ndim == 1 and rows == 1 and array.size == cols:
        return array.copy()
    if array.ndim == 2 and array.shape == (rows, cols):
        return array.flatten(order="F")
    return None


# -- horizon, guesses, objective --

def _with_u_prev(src: Source, data: dict, model: Model, parameters: tuple[Parameter, ...],
                 symbolic: Any, given: Any, errors: Collector) -> tuple[Parameter, ...]:
    """previous() at k = 0 is the control applied last: the parameter U_PREV (0 by default),
    which the command line, the C API and `impactc simulate` set."""
    taken = {p.name for p in parameters} | {v.name for v in model.states + model.controls +
                                            model.algebraic + model.outputs}
    if U_PREV in taken:
        declared = U_PREV in (data.get("parameters") or {})
        errors.error(src.key_pos(("parameters", U_PREV)) if declared else src.pos(("name",)),
                     f"'{U_PREV}' is the parameter previous() creates (the control applied "
                     "before the horizon): give yours another name")
        return parameters
    nu = model.nu
    value = np.zeros((1, nu))
    if given is not None:
        array = _as_array(given)
        if array is None or array.size != nu or not np.all(np.isfinite(array)):
            raise UsageError(f"--set {U_PREV}: the control applied last has {nu} finite "
                             f"number{'s' if nu > 1 else ''}")
        value = array.reshape(1, nu)
    return parameters + (Parameter(U_PREV, (nu, 1), value, "",
                                   symbolic.sym(U_PREV, nu), "",
                                   "the control applied before the horizon "
                                   "(previous(u) at k = 0)"),)


def _objective(src: Source, data: dict, scope: dict[str, Any], with_previous: dict[str, Any],
               discrete: bool, errors: Collector) -> tuple[Term, ...]:
    terms = []
    for kind, text in (data.get("objective") or {}).items():
        path = ("objective", kind)
        if kind == "integral" and discrete:
            errors.error(src.key_pos(path), "a discrete model has no integral: use 'sum' "
                         "(times dt for a Riemann sum)")
            continue
        try:
            expr = parse_expression(str(text), with_previous if kind == "sum" else scope)
        except ExprError as err:
            report_expression_error(src, path, err, errors)
            continue
        if shape_of(expr) != (1, 1):
            rows, cols = shape_of(expr)
            errors.error(src.pos(path), f"the {kind} objective term must be a scalar, not "
                         f"{rows}x{cols} (use sumsqr(...) or a quadratic form)")
            continue
        terms.append(Term(kind, expr, str(text), src.pos(path)))
    return tuple(terms)


# -- method and solver --

def _method(src: Source, data: dict, model_data: dict, errors: Collector) -> Method:
    spec = data["method"]
    has_alg = bool(model_data.get("algebraic_states"))
    kind = spec.get("type", "multiple_shooting")
    inline = (model_data.get("equations") or {}).get("inline")
    if isinstance(inline, dict) and "discrete" in inline:
        return _discrete_method(src, spec, kind, errors)
    integrator = spec.get("integrator", "collocation" if has_alg else "rk4")
    if has_alg and kind != "direct_collocation" and integrator != "collocation":
        errors.error(src.pos(("method", "integrator")),
                     f"the model has algebraic states: the '{integrator}' integrator cannot "
                     "integrate a DAE; use 'integrator: collocation' or 'type: "
                     "direct_collocation'")
    if kind == "direct_collocation" and "integrator" in spec:
        errors.warning(src.key_pos(("method", "integrator")),
                       "direct_collocation has no integrator; 'integrator' is ignored")
    collocating = kind == "direct_collocation" or integrator == "collocation"
    for key in ("degree", "scheme"):
        if key in spec and not collocating:
            errors.warning(src.key_pos(("method", key)),
                           f"'{key}' applies to collocation (direct_collocation, or the "
                           f"collocation integrator); the {integrator} integrator ignores it")
    N, steps = spec["N"], spec.get("steps", 1)
    _check_method_limits(src, spec, errors)
    return Method(type=kind, N=N, integrator=integrator, steps=steps,
                  degree=spec.get("degree", 3), scheme=spec.get("scheme", "radau"))


def _discrete_method(src: Source, spec: dict, kind: str, errors: Collector) -> Method:
    """A discrete model is its own integrator: one step per interval."""
    if kind == "direct_collocation":
        errors.error(src.pos(("method", "type")), "a discrete model has no collocation: use "
                     "multiple_shooting or single_shooting")
    for key in ("integrator", "steps", "degree", "scheme"):
        if key in spec:
            errors.error(src.key_pos(("method", key)), f"a discrete model steps once per "
                         f"interval by its own equations: '{key}' does not apply")
    _check_method_limits(src, spec, errors)
    return Method(type=kind, N=spec["N"], integrator="discrete")


def _check_method_limits(src: Source, spec: dict, errors: Collector) -> None:
    for key, limit in (("N", limits.MAX_INTERVALS), ("steps", limits.MAX_STEPS)):
        value = spec.get(key, 1)
        if limits.over(value, limit):
            errors.error(src.pos(("method", key)), f"{key} = {value:,d} is above impactc's limit "
                         f"of {limit:,d} ({limits.LIFT})")
            return
    points = limits.integration_points(spec)
    if limits.over(points, limits.MAX_POINTS):
        errors.error(src.pos(("method", "N")), f"N, steps and the integrator make {points:,d} "
                     f"points where the model is evaluated; impactc's limit is "
                     f"{limits.MAX_POINTS:,d}, beyond which the transcription takes minutes "
                     f"and gigabytes ({limits.LIFT})")


def _solver(src: Source, data: dict, errors: Collector) -> SolverConfig:
    spec = data.get("solver") or {"name": default_solver((data.get("method") or {}).get("type"))}
    name = spec["name"]
    if name not in SOLVERS:
        errors.error(src.pos(("solver", "name")), f"unknown solver '{name}'"
                     f"{did_you_mean(name, SOLVERS)}; known: {', '.join(SOLVERS)}")
    qpsol = spec.get("qpsol", "")
    takes_qpsol = name in SOLVERS and SOLVERS[name].takes_qpsol
    if qpsol and not takes_qpsol:
        errors.error(src.pos(("solver", "qpsol")), f"'qpsol' only applies to sqpmethod, "
                     f"not to {name}")
    elif qpsol and qpsol not in QPSOLS:
        errors.error(src.pos(("solver", "qpsol")), f"unknown QP solver '{qpsol}'"
                     f"{did_you_mean(qpsol, QPSOLS)}; known: {', '.join(QPSOLS)}")
    if takes_qpsol and not qpsol:
        qpsol = DEFAULT_QPSOL
    options, qpsol_options = dict(spec.get("options", {})), dict(spec.get("qpsol_options", {}))
    where = ("solver", "options") if "options" in spec else ("solver", "name")
    for problem in solver_options.problems(name, options, qpsol if qpsol in QPSOLS else "",
                                           qpsol_options):
        errors.error(src.pos(where), problem)
    return SolverConfig(name, qpsol, options, qpsol_options, src.pos(("solver", "name")))
