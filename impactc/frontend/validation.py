"""Validation: the JSON Schema on the problem file and its model file, all errors at once."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from impactc.diagnostics import Diagnostic
from impactc.errors import Collector, ProblemError
from impactc.frontend.schema import check_against_schema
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


def validate(source: Source) -> ValidatedInput:
    """Check the file against the schema; load and check a separate model file too."""
    errors = Collector()
    errors.extend(check_against_schema(source, source.data))
    errors.raise_if_errors()
    model = source.data["model"]
    if "file" not in model:
        return ValidatedInput(source, model, ModelSource(source, ("model",)))
    model_path = source.directory / model["file"]
    shown = str(Path(source.file).parent / model["file"])
    here = source.pos(("model", "file"))
    if not model_path.exists():
        raise ProblemError([Diagnostic(here, f"model file not found: {model['file']}")])
    if model_path.suffix.lower() not in (".yaml", ".yml"):
        # only YAML files are read as models: a path to anything else (a key, /etc/passwd)
        # must not have its content quoted into an error, and a CI log
        raise ProblemError([Diagnostic(here, f"the model file {model['file']} is not a .yaml "
                                       "file (an IMPACT model file is YAML)")])
    model_source = load_source(model_path, display_name=shown)
    if not isinstance(model_source.data, dict) or not MODEL_KEYS & set(model_source.data):
        raise ProblemError([Diagnostic(here, f"the model file {model['file']} is not an IMPACT "
                                       "model (a YAML mapping with differential_states and "
                                       "equations)")])
    errors.extend(check_against_schema(model_source, model_source.data, definition="model"))
    errors.raise_if_errors()
    return ValidatedInput(source, model_source.data, ModelSource(model_source, ()))
