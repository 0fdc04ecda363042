"""Validation: the JSON Schema on the problem file and its model file, all errors at once."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from impactc.diagnostics import Diagnostic
from impactc.errors import Collector, ProblemError
from impactc.frontend.schema import check_against_schema
from impactc.frontend.source import ModelSource, Source, load_source


@dataclass(frozen=True)
class ValidatedInput:
    source: Source
    model_data: dict
    model_where: ModelSource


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
    try:
        model_source = load_source(model_path, display_name=shown)
    except ProblemError:
        if not model_path.is_file():
            raise ProblemError([Diagnostic(source.pos(("model", "file")),
                                           f"model file not found: {model['file']}")]) from None
        raise
    errors.extend(check_against_schema(model_source, model_source.data, definition="model"))
    errors.raise_if_errors()
    return ValidatedInput(source, model_source.data, ModelSource(model_source, ()))
