"""Stage: source. YAML loading keeps positions, reads numbers as YAML 1.2, refuses tags."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from impactc.errors import ProblemError
from impactc.frontend.source import load_source, load_text


def test_positions_of_keys_values_and_items() -> None:
    src = load_text("a:\n  b: [1, 2]\n  c:\n    - x\n    - 'y + z'\n", "f.yaml")
    assert src.data == {"a": {"b": [1, 2], "c": ["x", "y + z"]}}
    assert (src.pos(("a", "b")).line, src.pos(("a", "b")).col) == (2, 6)
    assert (src.key_pos(("a", "b")).line, src.key_pos(("a", "b")).col) == (2, 3)
    assert (src.pos(("a", "b", 1)).line, src.pos(("a", "b", 1)).col) == (2, 10)
    assert (src.pos(("a", "c", 0)).line, src.pos(("a", "c", 0)).col) == (4, 7)
    # inside a quoted string: the column counts the quote
    assert src.char_pos(("a", "c", 1), 4).col == 12


def test_position_of_missing_path_falls_back_to_nearest_ancestor() -> None:
    src = load_text("a:\n  b: 1\n", "f.yaml")
    assert src.pos(("a", "nothing", 3)) == src.pos(("a",))


@pytest.mark.parametrize("text, value", [
    ("1e-10", 1e-10), ("5e4", 5e4), ("-2.5E+3", -2500.0), (".5", 0.5), ("3", 3),
    ("0x1F", 31), (".inf", math.inf), ("-.inf", -math.inf),
])
def test_numbers_as_a_person_writes_them(text: str, value: float) -> None:
    loaded = load_text(f"v: {text}\n", "f.yaml").data["v"]
    assert loaded == value and type(loaded) is type(value)


@pytest.mark.parametrize("text", ["on", "yes", "no", "off", "y", "n", "1:20", "theta"])
def test_yaml_1_1_oddities_stay_strings(text: str) -> None:
    assert load_text(f"v: {text}\n", "f.yaml").data["v"] == text


def test_booleans_and_null() -> None:
    data = load_text("a: true\nb: False\nc: null\nd: ~\n", "f.yaml").data
    assert data == {"a": True, "b": False, "c": None, "d": None}


def test_duplicate_key_is_an_error_with_both_positions() -> None:
    with pytest.raises(ProblemError) as err:
        load_text("a: 1\nb: 2\na: 3\n", "f.yaml")
    (d,) = err.value.diagnostics
    assert (d.position.line, d.position.col) == (3, 1)
    assert "given twice" in d.message and "line 1" in d.message


def test_all_duplicate_keys_are_reported_at_once() -> None:
    with pytest.raises(ProblemError) as err:
        load_text("a: 1\na: 2\nm:\n  k: 1\n  k: 2\n", "f.yaml")
    assert [d.position.line for d in err.value.diagnostics] == [2, 5]


@pytest.mark.parametrize("tagged", [
    "!!python/object/apply:os.system ['touch {marker}']",
    "!!python/object/new:os.system ['touch {marker}']",
    "!!python/name:os.system",
    "!custom 3",
    "!!binary aGVsbG8=",
])
def test_tags_are_refused_and_never_run(tagged: str, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    path = tmp_path / "p.yaml"
    path.write_text("a: " + tagged.format(marker=marker) + "\n")
    with pytest.raises(ProblemError) as err:
        load_source(path)
    assert "not allowed" in err.value.diagnostics[0].message
    assert err.value.diagnostics[0].position.line == 1
    assert not marker.exists()


def test_invalid_yaml_has_a_position() -> None:
    with pytest.raises(ProblemError) as err:
        load_text("a: [1, 2\nb: 3\n", "f.yaml")
    d = err.value.diagnostics[0]
    assert d.message.startswith("invalid YAML") and d.position.line >= 1


def test_unreadable_file() -> None:
    with pytest.raises(ProblemError) as err:
        load_source("/nonexistent/problem.yaml")
    assert "cannot read file" in err.value.diagnostics[0].message
