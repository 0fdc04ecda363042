"""Command-line overrides (--set, --solver, --method, ...) applied to the file's data.

They are applied before semantic analysis, so that an overridden value is checked exactly
like one written in the file.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass, field
from typing import Any

from impactc.diagnostics import did_you_mean
from impactc.errors import UsageError
from impactc.frontend.problem import U_PREV
from impactc.frontend.source import Source
from impactc.frontend.validation import ValidatedInput


@dataclass(frozen=True)
class Overrides:
    parameters: dict[str, Any] = field(default_factory=dict)
    solver: str | None = None
    qpsol: str | None = None
    method: str | None = None
    N: int | None = None
    integrator: str | None = None
    solver_options: dict[str, Any] = field(default_factory=dict)
    precision: str | None = None  # build's --precision
    machine: str | None = None  # build's --target

    @staticmethod
    def parse_options(items: tuple[str, ...]) -> dict[str, Any]:
        """--option KEY=VALUE: VALUE is JSON (a number, true, a list), else a plain word."""
        values: dict[str, Any] = {}
        for item in items:
            name, sep, text = item.partition("=")
            if not sep or not name.strip():
                raise UsageError(f"--option takes KEY=VALUE, got '{item}'")
            try:
                values[name.strip()] = json.loads(text)
            except json.JSONDecodeError:
                values[name.strip()] = text
        return values

    @staticmethod
    def parse_sets(sets: tuple[str, ...]) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for item in sets:
            name, sep, text = item.partition("=")
            if not sep or not name:
                raise UsageError(f"--set takes NAME=VALUE, got '{item}'")
            try:
                values[name.strip()] = json.loads(text)
            except json.JSONDecodeError as err:
                raise UsageError(f"--set {name}: VALUE must be JSON (a number or a list), "
                                    f"got '{text}' ({err.msg})") from None
        return values


def apply_to_source(source: Source, o: Overrides) -> Source:
    """Method and solver overrides on the problem file's own data."""
    data = copy.deepcopy(source.data)
    if isinstance(data, dict):
        method = data.setdefault("method", {})
        if isinstance(method, dict):
            for key, value in (("type", o.method), ("N", o.N), ("integrator", o.integrator)):
                if value is not None:
                    method[key] = value
        if o.solver is not None or o.qpsol is not None:
            solver = data.get("solver") if isinstance(data.get("solver"), dict) else {}
            name = o.solver or solver.get("name", "sqpmethod")
            if name != solver.get("name"):
                solver = {"name": name}  # options belong to the solver they were written for
            if o.qpsol is not None:
                solver["qpsol"] = o.qpsol
                solver.pop("qpsol_options", None)
            data["solver"] = solver
        if o.solver_options:
            solver = data.setdefault("solver", {"name": "sqpmethod"})
            if isinstance(solver, dict):
                _check_known_options(solver.get("name"), o.solver_options)
                options = solver.get("options") if isinstance(solver.get("options"), dict) \
                    else {}
                solver["options"] = {**options, **o.solver_options}
        _export_overrides(data, o)
    return Source(source.file, data, source.nodes)


def _export_overrides(data: dict, o: Overrides) -> None:
    """--precision and --target: the export section as a mapping, with them set."""
    if o.precision is None and o.machine is None:
        return
    export = data.get("export")
    section = dict(export) if isinstance(export, dict) else \
        ({"targets": export} if isinstance(export, list) else {})
    for key, value in (("precision", o.precision), ("target", o.machine)):
        if value is not None:
            section[key] = value
    data["export"] = section


def _check_known_options(solver: Any, options: dict[str, Any]) -> None:
    """A misspelt or ill-typed --option is a usage error (the file's position would point at
    the wrong place)."""
    from impactc.frontend.solver_options import problems
    for name, value in options.items():
        found = problems(str(solver), {name: value})
        if found:
            raise UsageError(f"--option {name}={json.dumps(value)}: {found[0]}")


def apply_parameters(validated: ValidatedInput, values: dict[str, Any]) -> ValidatedInput:
    """--set values on problem parameters, on the model's parameters or its constants."""
    if not values:
        return validated
    data = copy.deepcopy(validated.source.data)
    model_data = copy.deepcopy(validated.model_data)
    problem_params = data.get("parameters") or {}
    model_params = {p["name"]: p for p in model_data.get("parameters") or []}
    constants = (model_data.get("constants") or {}).get("inline") or {}
    created = {}
    for name, value in values.items():
        if name == U_PREV and name not in problem_params and name not in model_params:
            created[name] = value  # checked where previous() creates it
        elif name in problem_params:
            problem_params[name]["value"] = value
        elif name in model_params:
            model_params[name]["value"] = value
        elif name in constants:  # a model constant: a number (checked as the file's are)
            constants[name] = value
        else:
            known = list(problem_params) + list(model_params) + list(constants)
            raise UsageError(f"--set: unknown parameter '{name}'{did_you_mean(name, known)}"
                                f"; parameters: {', '.join(known) or 'none'}")
    source = Source(validated.source.file, data, validated.source.nodes)
    if validated.model_where.source is validated.source:
        model_data = data["model"]
        where = type(validated.model_where)(source, validated.model_where.prefix)
    else:
        model_source = Source(validated.model_where.source.file, model_data,
                              validated.model_where.source.nodes)
        where = type(validated.model_where)(model_source, ())
    return ValidatedInput(source, model_data, where, created, validated.schema_errors)
