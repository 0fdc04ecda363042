"""Validation: the JSON Schema on the problem file and its model file, all errors at once."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from impactc.diagnostics import Diagnostic
from impactc.errors import ProblemError
from impactc.frontend.schema import check_against_schema, without_schema_errors
from impactc.frontend.source import ModelSource, Source, load_source

# the keys of a model file: one of them is there, or the file is not a model at all
MODEL_KEYS = frozenset({"differential_states", "algebraic_states", "controls", "equations"})


@dataclass(frozen=True)
class ValidatedInput:
    source: Source
    model_data: dict
    model_where: ModelSource
    # --set values for the parameters impactc creates itself (u_prev), which no file declares
    created_values: Mapping[str, Any] = field(default_factory=dict)
    # the schema's errors, where the file could still be checked without the keys they name:
    # reported with the rest of the file's errors, in one round
    schema_errors: tuple[Diagnostic, ...] = ()


def validate(source: Source) -> ValidatedInput:
    """Check the file against the schema; load and check a separate model file too."""
    earlier = check_against_schema(source, source.data)
    if earlier:
        pruned = without_schema_errors(source.data)
        if pruned is None:
            raise ProblemError(earlier)
        source = Source(source.file, pruned, source.nodes)
    model = source.data["model"]
    if "file" not in model:
        return ValidatedInput(source, model, ModelSource(source, ("model",)),
                              schema_errors=tuple(earlier))
    model_path = source.directory / model["file"]
    shown = str(Path(source.file).parent / model["file"])
    here = source.pos(("model", "file"))
    if not model_path.exists():
        raise ProblemError(earlier + [Diagnostic(here, f"model file not found: {model['file']}")])
    if model_path.suffix.lower() not in (".yaml", ".yml"):
        # only YAML files are read as models: a path to anything else (a key, /etc/passwd)
        # must not have its content quoted into an error, and a CI log
        raise ProblemError(earlier + [Diagnostic(here, f"the model file {model['file']} is not "
                                                 "a .yaml file (an IMPACT model file is YAML)")])
    model_source = load_source(model_path, display_name=shown)
    if not isinstance(model_source.data, dict) or not MODEL_KEYS & set(model_source.data):
        raise ProblemError(earlier + [Diagnostic(here, f"the model file {model['file']} is not "
                                                 "an IMPACT model (a YAML mapping with "
                                                 "differential_states and equations)")])
    in_model = check_against_schema(model_source, model_source.data, definition="model")
    if in_model:
        pruned = without_schema_errors(model_source.data, definition="model")
        if pruned is None:
            raise ProblemError(earlier + in_model)
        model_source = Source(model_source.file, pruned, model_source.nodes)
    return ValidatedInput(source, model_source.data, ModelSource(model_source, ()),
                          schema_errors=tuple(earlier + in_model))
