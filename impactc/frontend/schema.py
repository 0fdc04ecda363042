"""The JSON Schema of the problem format, and its errors turned into positioned diagnostics."""

from __future__ import annotations

import copy
import functools
import json
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
from jsonschema.exceptions import ValidationError, best_match

from impactc.diagnostics import Diagnostic, did_you_mean
from impactc.frontend.source import JsonPath, Source

SCHEMA_NAME = "impactc.schema.json"
MAX_PRUNING_ROUNDS = 4  # a key taken out can leave its parent empty, and so on up


def schema_text() -> str:
    """The schema as shipped: inside the wheel, or at the top of a source checkout."""
    shipped = resources.files("impactc") / "schemas" / SCHEMA_NAME
    if shipped.is_file():
        return shipped.read_text(encoding="utf-8")
    # An editable install runs from the checkout, where the schema lives at the top level.
    return (Path(__file__).resolve().parents[2] / "schemas" / SCHEMA_NAME).read_text(
        encoding="utf-8")


@functools.cache
def schema() -> dict[str, Any]:
    return json.loads(schema_text())


def _is_integer(_: Any, value: Any) -> bool:
    # JSON Schema counts 50.0 as an integer; a count written 50.0 is a mistake here
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(_: Any, value: Any) -> bool:
    # YAML's .nan is a float; no field of the format means "not a number"
    return isinstance(value, (int, float)) and not isinstance(value, bool) and value == value


_STRICT_TYPES = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many(
    {"integer": _is_integer, "number": _is_number})
_Validator = jsonschema.validators.extend(jsonschema.Draft202012Validator,
                                          type_checker=_STRICT_TYPES)


@functools.cache
def _validator(definition: str | None) -> jsonschema.protocols.Validator:
    root = schema()
    if definition is not None:
        root = {"$defs": root["$defs"], "$ref": f"#/$defs/{definition}"}
    return _Validator(root)


def check_against_schema(source: Source, data: Any, prefix: JsonPath = (),
                         definition: str | None = None) -> list[Diagnostic]:
    """Every schema violation in ``data`` (found at ``prefix`` inside ``source``)."""
    diagnostics = []
    for error in _validator(definition).iter_errors(data):
        diagnostics.append(_to_diagnostic(source, prefix, _most_specific(error)))
    return diagnostics


def without_schema_errors(data: Any, definition: str | None = None) -> Any | None:
    """``data`` with the keys the schema refuses taken out (an unknown key, a wrong optional
    value, and then what that empties), so that the rest of the file can still be checked:
    None where that does not give a valid document (a required key or a list entry is
    wrong)."""
    pruned = copy.deepcopy(data)
    for _ in range(MAX_PRUNING_ROUNDS):
        errors = list(_validator(definition).iter_errors(pruned))
        if not errors:
            return pruned
        for error in errors:
            error = _most_specific(error)
            path = tuple(error.absolute_path)
            if error.validator == "additionalProperties":
                doomed = [path + (key,) for key in _unknown_keys(error)]
            elif path and isinstance(path[-1], str):
                doomed = [path]
            else:
                return None
            for target in doomed:
                parent = _at(pruned, target[:-1])
                if isinstance(parent, dict):
                    parent.pop(target[-1], None)
    return None


def _at(data: Any, path: JsonPath) -> Any:
    for key in path:
        try:
            data = data[key]
        except (KeyError, IndexError, TypeError):
            return None
    return data


def _most_specific(error: ValidationError) -> ValidationError:
    """For oneOf/anyOf, the branch error that best explains the failure."""
    while error.validator in ("oneOf", "anyOf") and error.context:
        # Branches that failed only on the value's type are the ones the user did not mean.
        meant = [e for e in error.context if e.validator != "type"
                 or len(e.absolute_path) > len(error.absolute_path)]
        if not meant:
            return error
        error = best_match(meant)
    return error


def _nan_in(value: Any, path: JsonPath = ()) -> JsonPath | None:
    """Where a NaN sits inside ``value`` (which the schema then refuses as no number)."""
    if isinstance(value, float) and value != value:
        return path
    items = value.items() if isinstance(value, dict) else \
        enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _nan_in(item, path + (key,))
        if found is not None:
            return found
    return None


def _to_diagnostic(source: Source, prefix: JsonPath, error: ValidationError) -> Diagnostic:
    path = prefix + tuple(error.absolute_path)
    nan = _nan_in(error.instance)
    if nan is not None:
        return Diagnostic(source.pos(path + nan), "this value must be finite, not .nan")
    message = _message(error)
    if error.validator == "additionalProperties":
        unknown = _unknown_keys(error)
        if unknown:
            return Diagnostic(source.key_pos(path + (unknown[0],)), message)
    if error.validator == "propertyNames":
        return Diagnostic(source.key_pos(path + (error.instance,)), message)
    return Diagnostic(source.pos(path), message)


def _unknown_keys(error: ValidationError) -> list[str]:
    allowed = error.schema.get("properties", {})
    return [k for k in error.instance if k not in allowed]


def _where(error: ValidationError) -> str:
    path = list(error.absolute_path)
    return "'" + path[-1] + "'" if path and isinstance(path[-1], str) else "this value"


_TYPE_NAMES = {"string": "a string", "number": "a number", "integer": "an integer",
               "object": "a mapping", "array": "a list", "boolean": "true or false",
               "null": "nothing"}


def _describe(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing"
    if isinstance(value, str) and len(value) > 40:
        return repr(value[:37] + "...")  # a message quotes a value, never a whole file
    return repr(value)


def _message(error: ValidationError) -> str:
    kind, value = error.validator, error.validator_value
    if kind == "additionalProperties":
        allowed = list(error.schema.get("properties", {}))
        key = _unknown_keys(error)[0] if _unknown_keys(error) else "?"
        return (f"unknown key '{key}'{did_you_mean(key, allowed)}; "
                f"allowed here: {', '.join(allowed)}")
    if kind == "required":
        missing = error.message.split("'")[1] if "'" in error.message else "?"
        return f"missing required key '{missing}'"
    if kind == "type":
        wanted = value if isinstance(value, list) else [value]
        names = " or ".join(_TYPE_NAMES.get(w, w) for w in wanted)
        return f"{_where(error)} must be {names}, not {_describe(error.instance)}"
    if kind == "enum":
        hint = did_you_mean(str(error.instance), [str(v) for v in value])
        return (f"{_describe(error.instance)} is not one of {', '.join(map(str, value))}{hint}")
    if kind == "const":
        return f"{_where(error)} must be {json.dumps(value)}, not {_describe(error.instance)}"
    if kind == "pattern":
        return f"{_describe(error.instance)} is not a valid name (a C identifier: letters, " \
               "digits and '_', not starting with a digit)"
    if kind == "propertyNames":
        return f"'{error.instance}' is not a valid name (a C identifier)"
    if kind in ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum"):
        relation = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=",
                    "exclusiveMaximum": "<"}[kind]
        return f"{_where(error)} must be {relation} {value}, not {_describe(error.instance)}"
    if kind in ("minItems", "maxItems"):
        return f"{_where(error)} has the wrong number of items ({error.message})"
    if kind == "minProperties":
        return f"{_where(error)} needs at least {value} entry"
    if kind == "uniqueItems":
        return f"{_where(error)} lists an item twice"
    if kind in ("oneOf", "anyOf"):
        return f"{_where(error)} has the wrong form: {error.schema.get('description', '')}"
    return error.message
