"""The solver options a file or --option gives, checked before any solver is built: a name the
solver knows, a value of its type, every number finite and within what C takes. CasADi's own
solvers say their options' names and types (nlpsol_option_type, conic_option_type); impactc_sqp's
are in the JSON Schema; clarabel's and piqp's are their settings' attributes. A plugin's own
dictionary (ipopt's `ipopt: {...}`) is passed through, its numbers checked finite.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import casadi as ca
import jsonschema

from impactc.diagnostics import did_you_mean
from impactc.registries import SOLVERS

INT_MAX = 2**31 - 1
# CasADi's option types a problem file can write, and what each takes
WRITABLE = {
    "OT_INT": "an integer", "OT_DOUBLE": "a number", "OT_BOOL": "true or false",
    "OT_STRING": "a string", "OT_DICT": "a mapping", "OT_INTVECTOR": "a list of integers",
    "OT_DOUBLEVECTOR": "a list of numbers", "OT_BOOLVECTOR": "a list of booleans",
    "OT_STRINGVECTOR": "a list of strings",
}


def _integer(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and -INT_MAX - 1 <= v <= INT_MAX


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _fits(kind: str, value: Any) -> bool:
    vector = isinstance(value, list)
    return {
        "OT_INT": _integer(value), "OT_DOUBLE": _number(value),
        "OT_BOOL": isinstance(value, bool), "OT_STRING": isinstance(value, str),
        "OT_DICT": isinstance(value, dict),
        "OT_INTVECTOR": vector and all(_integer(v) for v in value),
        "OT_DOUBLEVECTOR": vector and all(_number(v) for v in value),
        "OT_BOOLVECTOR": vector and all(isinstance(v, bool) for v in value),
        "OT_STRINGVECTOR": vector and all(isinstance(v, str) for v in value),
    }.get(kind, False)


def non_finite(value: Any, where: str) -> list[str]:
    """Every number in a value (a plugin's own options, nested) must be finite."""
    if isinstance(value, dict):
        return [m for k, v in value.items() for m in non_finite(v, f"{where}.{k}")]
    if isinstance(value, list):
        return [m for i, v in enumerate(value) for m in non_finite(v, f"{where}[{i}]")]
    if isinstance(value, float) and not math.isfinite(value):
        return [f"{where}: {value} is not a finite number"]
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2**63:
        return [f"{where}: {value} is larger than any integer a solver takes"]
    return []


def _casadi_type(kind: str, plugin: str, name: str) -> str | None:
    """CasADi's type of a plugin's option, or None when it has no such option."""
    lookup = ca.nlpsol_option_type if kind == "nlpsol" else ca.conic_option_type
    try:
        return str(lookup(plugin, name))
    except RuntimeError:
        return None


def _known_names(solver: str) -> list[str]:
    """The names a did-you-mean picks from (CasADi's plugin options, or the settings')."""
    info = SOLVERS[solver]
    if info.backend == "nlpsol":
        return list(ca.nlpsol_options(solver)) + ["print_time", "expand", "error_on_fail"]
    if info.backend == "conic":
        return list(ca.conic_options(solver)) + ["print_time", "expand", "error_on_fail"]
    return _settings(solver)


def _settings(solver: str) -> list[str]:
    if solver == "clarabel":
        import clarabel
        return [n for n in dir(clarabel.DefaultSettings()) if not n.startswith("_")]
    if solver == "piqp":
        import piqp
        return [n for n in dir(piqp.DenseSolver().settings) if not n.startswith("_")]
    return []


def problems(solver: str, options: dict[str, Any], qpsol: str = "",
             qpsol_options: dict[str, Any] | None = None) -> list[str]:
    """What is wrong with a solver's options (empty: nothing), one message each."""
    if solver not in SOLVERS:
        return []  # the solver's name is reported by itself
    if SOLVERS[solver].backend == "compiled":  # impactc's own: its options are its schema's
        return _schema_problems(options)
    info = SOLVERS[solver]

    def check(name: str, value: Any) -> str | None:
        if info.backend in ("nlpsol", "conic"):
            kind = _casadi_type(info.backend, solver, name)
            if kind is None:
                hint = f"; {solver}'s own options go under its '{solver}' mapping" if \
                    _casadi_type(info.backend, solver, solver) == "OT_DICT" else ""
                return (f"{solver} has no option '{name}'"
                        f"{did_you_mean(name, _known_names(solver))}{hint}")
            if kind not in WRITABLE:
                return f"{solver}'s option '{name}' cannot be written in a problem file"
            if not _fits(kind, value):
                return f"{solver}'s option '{name}' takes {WRITABLE[kind]}, not {value!r}"
            return None
        if name not in _settings(solver):
            return f"{solver} has no option '{name}'{did_you_mean(name, _settings(solver))}"
        if not _like(_setting_default(solver, name), value):
            return (f"{solver}'s option '{name}' takes a value like "
                    f"{_setting_default(solver, name)!r}, not {value!r}")
        return None
    found = _each(options, check)
    return found + (qpsol_problems(qpsol, qpsol_options or {}) if qpsol else [])


def _setting_default(solver: str, name: str) -> Any:
    if solver == "clarabel":
        import clarabel
        return getattr(clarabel.DefaultSettings(), name)
    import piqp
    return getattr(piqp.DenseSolver().settings, name)


def _like(default: Any, value: Any) -> bool:
    """A value of the default's kind (a bool for a bool, a number for a number, ...)."""
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return _integer(value)
    if isinstance(default, float):
        return _number(value)
    return isinstance(value, str)


def qpsol_problems(qpsol: str, options: dict[str, Any]) -> list[str]:
    def check(name: str, value: Any) -> str | None:
        kind = _casadi_type("conic", qpsol, name)
        if kind is None:
            return (f"{qpsol} has no option '{name}'"
                    f"{did_you_mean(name, list(ca.conic_options(qpsol)))}")
        if kind in WRITABLE and not _fits(kind, value):
            return f"{qpsol}'s option '{name}' takes {WRITABLE[kind]}, not {value!r}"
        return None
    return _each(options, check)


def _schema_problems(options: dict[str, Any]) -> list[str]:
    from impactc.frontend.schema import schema
    known = schema()["$defs"]["impactc_sqp_options"]["properties"]

    def check(name: str, value: Any) -> str | None:
        if name not in known:
            return (f"impactc_sqp has no option '{name}'{did_you_mean(name, list(known))}"
                    f"; options: {', '.join(known)}")
        error = jsonschema.exceptions.best_match(
            jsonschema.Draft202012Validator(known[name]).iter_errors(value))
        return None if error is None else \
            f"{name}={value!r}: {error.message}; {known[name]['description']}"
    return _each(options, check)


def _each(options: dict[str, Any], check: Callable[[str, Any], str | None]) -> list[str]:
    """Every option's problem: a number that is not finite, else what check says of it."""
    found = []
    for name, value in options.items():
        bad = non_finite(value, name)
        problem = None if bad else check(name, value)
        found += bad + ([problem] if problem else [])
    return found
