"""Stage: validation. The schema accepts every example and the broken corpus fails as expected.

Each file in tests/invalid/ starts with lines `# expect: LINE:COL: message fragment`; checking
the file must report an error at exactly that position whose message contains the fragment.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from impactc.frontend.checking import check_one
from impactc.frontend.schema import schema
from impactc.frontend.source import load_source

from conftest import PROBLEMS, ROOT, run_cli

INVALID = sorted((ROOT / "tests" / "invalid").glob("*.yaml"))
EXPECT = re.compile(r"^# expect: (\d+):(\d+): (.+)$")


def expectations(path: Path) -> list[tuple[int, int, str]]:
    found = []
    for line in path.read_text().splitlines():
        match = EXPECT.match(line)
        if match:
            found.append((int(match[1]), int(match[2]), match[3]))
    return found


def test_the_corpus_is_large_enough() -> None:
    assert len(INVALID) >= 25
    assert all(expectations(p) for p in INVALID)


@pytest.mark.parametrize("path", INVALID, ids=[p.stem for p in INVALID])
def test_invalid_file_gives_positioned_error(path: Path) -> None:
    result = check_one(str(path))
    assert not result.ok
    errors = [(d.position.line, d.position.col, d.message) for d in result.diagnostics
              if d.severity == "error"]
    assert all(d.position.file == str(path) for d in result.diagnostics)
    for line, col, fragment in expectations(path):
        assert any((ln, cl) == (line, col) and fragment in msg for ln, cl, msg in errors), \
            f"expected {line}:{col}: {fragment!r}, got {errors}"


@pytest.mark.parametrize("path", PROBLEMS, ids=[p.stem for p in PROBLEMS])
def test_every_example_is_schema_valid_and_has_the_modeline(path: Path) -> None:
    jsonschema.Draft202012Validator(schema()).validate(load_source(path).data)
    first = path.read_text().splitlines()[0]
    assert first == "# yaml-language-server: $schema=../schemas/impactc.schema.json"


def _walk_properties(node: Any, where: str = "#"):
    if isinstance(node, dict):
        for name, sub in node.get("properties", {}).items():
            yield f"{where}/properties/{name}", sub
        for key, sub in node.items():
            if isinstance(sub, (dict, list)):
                yield from _walk_properties(sub, f"{where}/{key}")
    elif isinstance(node, list):
        for i, sub in enumerate(node):
            yield from _walk_properties(sub, f"{where}/{i}")


def test_schema_describes_every_property() -> None:
    missing = [where for where, sub in _walk_properties(schema()) if "description" not in sub]
    assert not missing


def test_schema_closes_every_object_with_named_properties() -> None:
    def objects(node: Any):
        if isinstance(node, dict):
            if "properties" in node:
                yield node
            # a conditional (if/then) refines an object closed where it is declared
            for key, sub in node.items():
                if key not in ("if", "then"):
                    yield from objects(sub)
        elif isinstance(node, list):
            for sub in node:
                yield from objects(sub)
    # closed: no other key, or (a map with a few reserved keys, as initial_guess and its
    # `file`) every other key's value checked by a schema
    open_objects = [o for o in objects(schema()) if o.get("additionalProperties") is not False
                    and not isinstance(o.get("additionalProperties"), dict)]
    assert not open_objects


def test_schema_is_a_valid_draft_2020_12_schema() -> None:
    jsonschema.Draft202012Validator.check_schema(schema())


def test_impactc_schema_prints_the_shipped_schema() -> None:
    result = run_cli("schema")
    assert result.returncode == 0
    assert json.loads(result.stdout) == json.loads(
        (ROOT / "schemas" / "impactc.schema.json").read_text())


def test_all_independent_errors_are_reported_at_once(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "motor.yaml").read_text()
    text = text.replace("omega: -a*omega + b*v", "omega: -a*omegaa + b*v")
    text = text.replace("expr: x == x_meas", "expr: x == x_s2")
    text = text.replace("qpsol: qrqp", "qpsol: qrq")
    path = tmp_path / "motor.yaml"
    path.write_text(text)
    result = check_one(str(path))
    messages = [d.message for d in result.diagnostics]
    assert len(messages) == 3, messages
    assert any("omegaa" in m for m in messages)
    assert any("x_s2" in m for m in messages)
    assert any("qrq" in m for m in messages)
