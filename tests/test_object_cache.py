"""Stage: export, the solver's own translation units kept compiled in the user's cache
(impactc/export/object_cache.py): a rebuild with another N takes them from there, the objects
are those that make compiles from the folder's sources, and whatever else would make another
object (flags, the runtime's text, a header of the user's) is compiled."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from impactc.export import object_cache
from impactc.export.build import build
from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp

from conftest import ROOT

pytestmark = [pytest.mark.c, pytest.mark.skipif(shutil.which("cc") is None,
                                                reason="no C compiler")]
UNITS = ["motor_qp.o", "motor_sqp.o"]


def motor(N: int):
    return compile_nlp(ROOT / "problems" / "motor.yaml", Overrides(solver="impactc_sqp", N=N))


@pytest.fixture()
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("IMPACTC_CACHE", str(folder))
    monkeypatch.delenv("CFLAGS", raising=False)
    return folder


def test_a_rebuild_takes_the_units_that_make_compiles(cache: Path, tmp_path: Path) -> None:
    first = build(motor(20), tmp_path / "a", "motor.yaml")
    assert first.reused == []
    assert len(list((cache / "objects").glob("*.o"))) == 2
    second = build(motor(30), tmp_path / "b", "motor.yaml")  # another N: the same units
    assert second.reused == UNITS and "step  9: status 0" in second.hello_world["c"]
    assert "as compiled before" in second.summary()
    kept = {o: (tmp_path / "b" / o).read_bytes() for o in UNITS}
    assert kept == {o: (tmp_path / "a" / o).read_bytes() for o in UNITS}
    # the folder's own make gives the same objects from its sources
    subprocess.run(["make", "clean"], cwd=tmp_path / "b", check=True, capture_output=True)
    subprocess.run(["make", "-j2"], cwd=tmp_path / "b", check=True, capture_output=True)
    assert {o: (tmp_path / "b" / o).read_bytes() for o in UNITS} == kept


def test_other_flags_compile_the_units_again(cache: Path, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    build(motor(20), tmp_path / "a", "motor.yaml")
    monkeypatch.setenv("CFLAGS", "-O1")
    assert build(motor(20), tmp_path / "b", "motor.yaml").reused == []
    assert len(list((cache / "objects").glob("*.o"))) == 4


def test_the_key_sees_the_runtime_and_refuses_a_users_header(cache: Path, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    folder = tmp_path / "a"
    build(motor(20), folder, "motor.yaml")
    units = ["motor_qp.c", "motor_sqp.c"]
    keys = object_cache._keys(folder, "motor", units)
    assert set(keys) == set(UNITS)
    with (folder / "impactc_dense.c").open("a") as f:
        f.write("/* edited */\n")
    edited = object_cache._keys(folder, "motor", units)
    assert all(edited[o] != keys[o] for o in UNITS)
    monkeypatch.setenv("CFLAGS", '-O2 -DIMPACTC_USER_CONFIG=\\"board.h\\"')
    assert object_cache._keys(folder, "motor", units) == {}


def test_a_missing_compiler_is_reported_not_cached(cache: Path, tmp_path: Path) -> None:
    """The key asks the compiler for its version: where there is none, nothing is cached and
    the build says what is missing (exit 2), as without the units."""
    result = subprocess.run([sys.executable, "-m", "impactc", "build", "problems/motor.yaml",
                             "--solver", "impactc_sqp", "-o", str(tmp_path / "motor")],
                            cwd=ROOT, capture_output=True, text=True, timeout=300,
                            env={**os.environ, "CC": "/nonexistent/cc"})
    assert result.returncode == 2 and "no C compiler: '/nonexistent/cc'" in result.stderr
    assert not (cache / "objects").exists() or not list((cache / "objects").iterdir())
