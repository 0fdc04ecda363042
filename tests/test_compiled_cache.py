"""The compiled cache behind `impactc solve --solver impactc_sqp`: keyed by what changes the C
and nothing else, safe under two processes at once, never loading a damaged entry, bounded.
Each test has a cache of its own (a fresh folder), and real processes where it takes them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

from conftest import ROOT, run_process

MOTOR = ROOT / "problems" / "motor.yaml"


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("IMPACTC_CACHE", str(folder))
    return folder


def entries(cache: Path) -> list[str]:
    """The compiled solvers (a folder beside its .json), not the templates' folder."""
    return sorted(p.stem for p in cache.glob("*.json") if p.with_suffix("").is_dir())


def solve(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return run_process("solve", "--json", *args, "--solver", "impactc_sqp", env=env)


@pytest.mark.c
def test_parameters_and_run_time_options_share_one_entry(cache: Path) -> None:
    runs = [solve(str(MOTOR)), solve(str(MOTOR), "--set", "R=0.5"),
            solve(str(MOTOR), "--set", "x_s=[-1, 0]", "--option", "print_level=1",
                  "--option", "max_iter=30")]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    objectives = [json.loads(r.stdout.splitlines()[-1])["objective"] for r in runs]
    assert len(set(objectives)) == 3  # the parameters did reach the C
    assert len(entries(cache)) == 1
    other = solve(str(MOTOR), "--option", "hessian=gauss_newton")
    assert other.returncode == 0 and len(entries(cache)) == 2  # a Hessian changes the C


def casadi_model(folder: Path, b: float) -> Path:
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    ca.Function("motor", [x, u], [ca.vertcat(x[1], -12.5 * x[1] + b * u)], ["x", "u"],
                ["ode"]).save(str(folder / "motor.casadi"))
    model = folder / "model.yaml"
    model.write_text("differential_states: [{name: theta}, {name: omega}]\n"
                     "controls: [{name: v}]\n"
                     "equations: {external: {type: casadi_serialized, file_name: motor.casadi}}\n")
    text = MOTOR.read_text()
    start, end = text.index("model:"), text.index("parameters:")
    problem = folder / "motor.yaml"
    problem.write_text(text[:start] + "model: {file: model.yaml}\n\n" + text[end:])
    return problem


@pytest.mark.c
def test_an_edited_casadi_model_is_noticed(cache: Path, tmp_path: Path) -> None:
    problem = casadi_model(tmp_path, 230.0)
    first = solve(str(problem))
    casadi_model(tmp_path, 150.0)
    second = solve(str(problem))
    reference = run_process("solve", "--json", str(problem), "--solver", "ipopt")
    values = [json.loads(r.stdout.splitlines()[-1])["objective"] for r in
              (first, second, reference)]
    assert values[0] != pytest.approx(values[1], rel=1e-3)
    assert values[1] == pytest.approx(values[2], rel=1e-6)
    assert len(entries(cache)) == 2


@pytest.mark.c
def test_two_solves_at_once_build_one_entry(cache: Path) -> None:
    command = [sys.executable, "-m", "impactc", "solve", str(MOTOR), "--solver", "impactc_sqp"]
    env = {**os.environ, "IMPACTC_CACHE": str(cache)}
    both = [subprocess.Popen(command, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in both]
    assert [p.returncode for p in both] == [0, 0], [err for _, err in results]
    assert len(entries(cache)) == 1


@pytest.mark.c
@pytest.mark.parametrize("damage", ["truncate the library", "remove the bindings"])
def test_a_damaged_entry_is_rebuilt_never_loaded(cache: Path, damage: str) -> None:
    assert solve(str(MOTOR)).returncode == 0
    (entry,) = entries(cache)
    folder = cache / entry
    if damage == "truncate the library":
        library = folder / "libmotor.so"
        library.write_bytes(library.read_bytes()[:4096])  # a SIGBUS if it were loaded
    else:
        (folder / "motor.py").unlink()
    again = solve(str(MOTOR))
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.splitlines()[-1])["status"] == "solved"


@pytest.mark.c
def test_the_cache_keeps_within_its_size(cache: Path, tmp_path: Path) -> None:
    small = {"IMPACTC_CACHE_MB": "0.1"}  # less than one entry: only the last one stays
    assert solve(str(MOTOR), env=small).returncode == 0
    assert solve(str(ROOT / "problems" / "cart_pendulum.yaml"), env=small).returncode == 0
    assert [e.split("-")[0] for e in entries(cache)] == ["cart_pendulum"]


def test_two_builds_into_one_folder_at_once_take_turns(tmp_path: Path) -> None:
    out = tmp_path / "out"
    command = [sys.executable, "-m", "impactc", "build", str(MOTOR), "-o", str(out),
               "--no-compile", "--force"]
    both = [subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in both]
    assert [p.returncode for p in both] == [0, 0], [err for _, err in results]
    assert (out / "manifest.json").is_file()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no staging left


def exported_sources(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.suffix in (".c", ".h")}


def test_the_templates_are_compiled_once_and_render_the_same(tmp_path: Path) -> None:
    """Jinja's compiled templates are kept in the cache: a second build loads them (not one
    rewritten), and the C they write is the C of templates compiled afresh, which is what a
    build does where the cache cannot be written (IMPACTC_CACHE a file)."""
    cache, blocked = tmp_path / "cache", tmp_path / "blocked"
    blocked.write_text("not a folder")
    builds = {}
    for name, root in (("first", cache), ("second", cache), ("uncached", blocked)):
        result = run_process("build", str(MOTOR), "--no-compile", "-o", str(tmp_path / name),
                             env={"IMPACTC_CACHE": str(root)})
        assert result.returncode == 0, result.stderr
        if name == "first":
            compiled = {p.name: p.stat().st_mtime_ns for p in (cache / "templates").iterdir()}
            assert compiled and all(n.endswith(".cache") for n in compiled)
        builds[name] = exported_sources(tmp_path / name)
    assert {p.name: p.stat().st_mtime_ns for p in (cache / "templates").iterdir()} == compiled
    assert builds["first"] and builds["first"] == builds["second"] == builds["uncached"]


def test_the_tests_cache_is_not_the_users() -> None:
    """The session's compiled cache is a temporary folder (conftest), never under HOME."""
    from impactc.solve.compiled import cache_root
    assert not cache_root().resolve().is_relative_to(Path.home().resolve())
    assert cache_root() == Path(os.environ["IMPACTC_CACHE"])


def test_the_default_cache_follows_xdg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from impactc.solve.compiled import cache_root
    monkeypatch.delenv("IMPACTC_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_root() == tmp_path / "impactc"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_root() == tmp_path / "home" / ".cache" / "impactc"
