"""Stage: the house. Imports go one way, down the pipeline, and the schema, the registries and
the command line speak one vocabulary."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from impactc import registries

from conftest import ROOT

PACKAGE = ROOT / "impactc"
# the pipeline's order: a module may import from its own rank or a lower one, never higher
RANKS = {
    "impactc": 0, "impactc.diagnostics": 0, "impactc.errors": 1, "impactc.registries": 1,
    "impactc.frontend": 2, "impactc.transcription": 3, "impactc.export": 4, "impactc.solve": 5,
    "impactc.simulate": 6, "impactc.pipeline": 7, "impactc.batch": 7, "impactc.campaign": 8,
    "impactc.cli": 9,
    "impactc.__main__": 10,
}


def rank(module: str) -> int:
    parts = module.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        if prefix in RANKS and (n > 1 or len(parts) == 1):
            return RANKS[prefix]
    raise AssertionError(f"{module} has no place in the pipeline: add it to RANKS")


def module_name(path: Path) -> str:
    relative = path.relative_to(ROOT).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imports_of(path: Path) -> list[tuple[str, int]]:
    """Every impactc module imported anywhere in the file (function-level imports too)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] if node.module != "impactc" else \
                [f"impactc.{alias.name}" if _is_module(f"impactc.{alias.name}") else "impactc"
                 for alias in node.names]
            found += [(name, node.lineno) for name in names if name.startswith("impactc")]
        elif isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names
                      if alias.name.startswith("impactc")]
    return found


def test_imports_go_down_the_pipeline() -> None:
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        own = module_name(path)
        for imported, line in imports_of(path):
            if rank(imported) > rank(own):
                upward.append(f"{path.relative_to(ROOT)}:{line}: {own} imports {imported}")
    assert not upward, "imports that go back up the pipeline:\n" + "\n".join(upward)


# a module past this many lines holds more than one idea (the runtime's C has its own files)
MAX_MODULE_LINES = 450


def test_no_module_is_over_the_size_of_one_idea() -> None:
    sizes = {str(path.relative_to(ROOT)): len(path.read_text().splitlines())
             for path in PACKAGE.rglob("*.py")}
    assert len(sizes) > 40
    assert {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES} == {}


def test_the_import_check_catches_an_upward_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from impactc.export.build import build\n")
    assert rank(imports_of(bad)[0][0]) > rank("impactc.frontend.semantics")


def test_no_module_depends_on_a_module_that_is_not_in_the_tree() -> None:
    modules = {module_name(p) for p in PACKAGE.rglob("*.py")}
    for path in PACKAGE.rglob("*.py"):
        for imported, line in imports_of(path):
            assert imported in modules or imported.rsplit(".", 1)[0] in modules, \
                f"{path}:{line}: {imported}"


def _schema() -> dict:
    return json.loads((ROOT / "schemas" / "impactc.schema.json").read_text())


def test_schema_enums_are_the_registries() -> None:
    props = _schema()["properties"]
    method = props["method"]["properties"]
    assert method["type"]["enum"] == list(registries.METHODS)
    assert method["integrator"]["enum"] == list(registries.INTEGRATORS)
    assert method["scheme"]["enum"] == list(registries.COLLOCATION_SCHEMES)
    defs = _schema()["$defs"]
    assert defs["export_targets"]["items"]["enum"] == list(registries.TARGETS)
    assert defs["export_section"]["properties"]["precision"]["enum"] == \
        list(registries.PRECISIONS)
    assert defs["export_section"]["properties"]["target"]["enum"] == list(registries.MACHINES)


def test_implementations_cover_every_registry_entry() -> None:
    from impactc.export import render
    from impactc.export.build import AFTER_COMPILE
    from impactc.transcription import TRANSCRIBERS
    assert set(TRANSCRIBERS) == set(registries.METHODS)
    for target in registries.TARGETS.values():
        assert all(extra in render.EXTRAS for extra in target.extras), target.name
        assert all(step in AFTER_COMPILE for step in target.after_compile), target.name
        for template, _ in target.templates:
            assert (PACKAGE / "export" / "templates" / template).is_file(), template


@pytest.mark.parametrize("option, vocabulary", [("--method", registries.METHODS),
                                                ("--integrator", registries.INTEGRATORS)])
def test_command_line_choices_are_the_registries(option: str, vocabulary: dict) -> None:
    from impactc.cli import main
    solve = main.commands["solve"]
    choice = next(p for p in solve.params if option in p.opts)
    assert list(choice.type.choices) == list(vocabulary)
