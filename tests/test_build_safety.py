"""Stage: build. A build owns only what it wrote: user files are never deleted or overwritten."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from conftest import ROOT, run_cli

MOTOR = ROOT / "problems" / "motor.yaml"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def build(problem: Path, out: Path | str, *extra: str, cwd: Path | None = None):
    return run_cli("build", str(problem), "-o", str(out), "--no-compile", *extra, cwd=cwd)


def test_building_into_the_folder_of_the_problem_file_is_refused(tmp_path: Path) -> None:
    shutil.copy(MOTOR, tmp_path / "motor.yaml")
    (tmp_path / "notes.txt").write_text("my notes")
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "plant.c").write_text("int plant;")
    before = snapshot(tmp_path)
    for out in (".", str(tmp_path)):
        result = build(tmp_path / "motor.yaml", out, cwd=tmp_path)
        assert result.returncode == 2, result.stderr
        assert "holds the problem file" in result.stderr
        result = build(tmp_path / "motor.yaml", out, "--allow-existing", cwd=tmp_path)
        assert result.returncode == 2
    assert snapshot(tmp_path) == before


def test_a_non_empty_folder_impactc_did_not_write_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    result = build(MOTOR, out)
    assert result.returncode == 2 and "--allow-existing" in result.stderr
    assert snapshot(out) == {"mine.txt": b"mine"}
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folder left


def test_allow_existing_adds_our_files_and_changes_none_of_the_users(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("mine")
    result = build(MOTOR, out, "--allow-existing")
    assert result.returncode == 0, result.stderr
    assert (out / "mine.txt").read_text() == "mine"
    manifest = json.loads((out / "manifest.json").read_text())
    assert "mine.txt" not in manifest["files"] and "motor.c" in manifest["files"]
    assert set(os.listdir(out)) - {"mine.txt"} <= set(manifest["files"])


def test_a_user_file_with_the_name_of_an_output_is_never_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "README.md").write_text("my readme")
    result = build(MOTOR, out, "--allow-existing")
    assert result.returncode == 2 and "README.md" in result.stderr
    assert snapshot(out) == {"README.md": b"my readme"}


def test_a_rebuild_replaces_its_own_files_and_keeps_the_users(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert build(MOTOR, out).returncode == 0
    (out / "notes.txt").write_text("added by the user")
    (out / "tools").mkdir()
    (out / "tools" / "run.sh").write_text("echo hi")
    (out / "motor.c").write_text("stale")  # ours: replaced
    without_simulink = tmp_path / "motor.yaml"
    without_simulink.write_text(MOTOR.read_text().replace(
        "export: [c, python, simulink, matlab]", "export: [c, python]"))
    result = build(without_simulink, out)
    assert result.returncode == 0, result.stderr
    assert (out / "notes.txt").read_text() == "added by the user"
    assert (out / "tools" / "run.sh").read_text() == "echo hi"
    assert (out / "motor.c").read_text() != "stale"
    assert not (out / "motor.slx").exists()  # the earlier build's, no longer made: removed
    assert not (out / "Motor.m").exists()


def test_a_manifest_without_our_signature_does_not_make_a_folder_ours(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.json").write_text(json.dumps({"files": ["notes.txt"]}))
    (out / "notes.txt").write_text("keep")
    assert build(MOTOR, out).returncode == 2
    assert (out / "notes.txt").read_text() == "keep"


def test_an_unwritable_output_is_an_environment_problem(tmp_path: Path) -> None:
    # /proc takes no new folders, even from root
    result = build(MOTOR, "/proc/impactc-test/motor")
    assert result.returncode == 2 and "cannot write the output folder" in result.stderr
    assert "internal error" not in result.stderr and "Traceback" not in result.stderr
