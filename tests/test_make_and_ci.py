"""impactc in make and CI: dependency files, up-to-date builds, annotation formats, many
problems at once, and examples/ci/'s Makefile run for real."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import pytest

from conftest import ROOT, run_cli

SARIF_SCHEMA = ROOT / "tests" / "data" / "sarif-2.1.0.schema.json"
BROKEN = "examples/tour/broken.yaml"


def project(tmp_path: Path) -> Path:
    """problems/ with two problems that share a model file and one with its model inline."""
    root = tmp_path / "controllers"
    (root / "problems" / "models").mkdir(parents=True)
    shutil.copy(ROOT / "problems" / "models" / "cart_pendulum_model.yaml",
                root / "problems" / "models")
    for name in ("cart_pendulum", "cart_pendulum_mpc", "motor"):
        shutil.copy(ROOT / "problems" / f"{name}.yaml", root / "problems")
    shutil.copy(ROOT / "examples" / "ci" / "Makefile", root)
    return root


# -- formats --

def test_github_annotations_one_per_diagnostic() -> None:
    result = run_cli("check", "--format", "github", BROKEN, "problems/motor.yaml")
    assert result.returncode == 1
    lines = result.stdout.splitlines()
    assert lines[0] == (f"::error file={BROKEN},line=18,col=16,title=impactc check::unknown "
                        "name 'omegaa' (did you mean 'omega'?)")
    assert sum(line.startswith("::error ") for line in lines) == 3
    assert any(line.startswith("problems/motor.yaml: ok") for line in lines)


def test_sarif_is_valid_sarif_2_1_0() -> None:
    result = run_cli("check", "--format", "sarif", BROKEN, "problems/min_time.yaml")
    assert result.returncode == 1
    log = json.loads(result.stdout)
    jsonschema.Draft4Validator(json.loads(SARIF_SCHEMA.read_text())).validate(log)
    results = log["runs"][0]["results"]
    assert len(results) == 3 and results[1]["level"] == "error"
    region = results[0]["locations"][0]["physicalLocation"]["region"]
    assert (region["startLine"], region["startColumn"]) == (18, 16)


def test_json_format_is_the_json_flag() -> None:
    a = run_cli("check", "--format", "json", BROKEN).stdout
    b = run_cli("check", "--json", BROKEN).stdout
    assert json.loads(a) == json.loads(b) and json.loads(a)[0]["ok"] is False


def test_check_summary_of_several_files() -> None:
    result = run_cli("check", "problems/motor.yaml", "problems/tracking.yaml", BROKEN)
    assert result.returncode == 1
    assert result.stdout.splitlines()[-1] == "3 files: 2 ok, 1 with 3 errors"


# -- dependency files and up-to-date builds --

def test_depfiles_list_every_input_as_given(tmp_path: Path) -> None:
    root = project(tmp_path)
    result = run_cli("check", "--depfile", "check.d", "problems/cart_pendulum.yaml",
                     "problems/motor.yaml", cwd=root)
    assert result.returncode == 0, result.stderr
    assert (root / "check.d").read_text().splitlines()[0] == (
        "check.d: problems/cart_pendulum.yaml problems/models/cart_pendulum_model.yaml "
        "problems/motor.yaml")
    built = run_cli("build", "problems/cart_pendulum.yaml", "-o", "out/cp", "--no-compile",
                    "--depfile", "out/cp.d", cwd=root)
    assert built.returncode == 0, built.stderr
    text = (root / "out" / "cp.d").read_text()
    assert text.splitlines()[0] == ("out/cp/manifest.json: problems/cart_pendulum.yaml "
                                    "problems/models/cart_pendulum_model.yaml")
    assert "\nproblems/models/cart_pendulum_model.yaml:\n" in text  # as gcc -MP does


@pytest.mark.c
def test_an_unchanged_build_is_up_to_date(tmp_path: Path) -> None:
    root = project(tmp_path)
    args = ("build", "problems/motor.yaml", "-o", "out/motor", "--solver", "impactc_sqp")
    first = run_cli(*args, cwd=root)
    assert first.returncode == 0, first.stderr
    before = (root / "out" / "motor" / "manifest.json").stat().st_mtime_ns
    time.sleep(0.01)
    again = run_cli(*args, cwd=root)
    assert again.returncode == 0 and "is up to date" in again.stdout
    assert (root / "out" / "motor" / "manifest.json").stat().st_mtime_ns > before  # touched
    forced = run_cli(*args, "--force", cwd=root)
    assert forced.returncode == 0 and "built " in forced.stdout
    other = run_cli(*args, "--set", "R=0.5", cwd=root)
    assert "built " in other.stdout, "an override is an input"
    (root / "out" / "motor" / "libmotor.a").unlink()
    missing = run_cli(*args, "--set", "R=0.5", cwd=root)
    assert "built " in missing.stdout, "a folder missing a file it should hold is rebuilt"


def test_a_changed_model_file_rebuilds(tmp_path: Path) -> None:
    root = project(tmp_path)
    args = ("build", "problems/cart_pendulum.yaml", "-o", "out/cp", "--no-compile")
    assert run_cli(*args, cwd=root).returncode == 0
    assert "is up to date" in run_cli(*args, cwd=root).stdout
    with open(root / "problems" / "models" / "cart_pendulum_model.yaml", "a") as model:
        model.write("# an edit\n")
    assert "built " in run_cli(*args, cwd=root).stdout


# -- many problems at once --

@pytest.mark.slow
def test_several_problems_build_in_parallel_and_the_worst_exit_wins(tmp_path: Path) -> None:
    root = project(tmp_path)
    (root / "problems" / "broken.yaml").write_text(
        (ROOT / BROKEN).read_text().replace("name: motor", "name: broken"))
    result = run_cli("build", "problems/motor.yaml", "problems/cart_pendulum.yaml",
                     "problems/broken.yaml", "-o", "out", "-j", "2", "--no-compile", cwd=root)
    assert result.returncode == 1  # the broken file; the others are built anyway
    summary = result.stdout.split("summary:")[1]
    assert "problems/motor.yaml" in summary and "built" in summary
    assert "input error" in summary
    assert (root / "out" / "motor" / "manifest.json").is_file()
    assert (root / "out" / "cart_pendulum" / "manifest.json").is_file()


def test_two_problems_of_one_name_are_refused(tmp_path: Path) -> None:
    root = project(tmp_path)
    shutil.copy(ROOT / BROKEN, root / "problems" / "other_motor.yaml")  # it is named motor
    result = run_cli("build", "problems/motor.yaml", "problems/other_motor.yaml", "-o", "out",
                     cwd=root)
    assert result.returncode == 2 and "are both named 'motor'" in result.stderr


# -- the Makefile of examples/ci --

@pytest.mark.c
@pytest.mark.skipif(shutil.which("make") is None or shutil.which("cc") is None,
                    reason="no make or C compiler")
def test_the_ci_makefile_rebuilds_exactly_what_changed(tmp_path: Path) -> None:
    root = project(tmp_path)
    impactc = f"{sys.executable} -m impactc"

    def make(*targets: str) -> str:
        # impactc_sqp's exports compile in seconds (the files' sqpmethod ones in tens)
        result = subprocess.run(["make", "-j2", f"IMPACTC={impactc}",
                                 "IMPACTC_FLAGS=--solver impactc_sqp", *targets], cwd=root,
                                capture_output=True, text=True, timeout=1800,
                                env={**os.environ, "MAKEFLAGS": ""})
        assert result.returncode == 0, result.stdout + result.stderr
        return result.stdout

    def built(output: str) -> list[str]:
        """the problem files the make run built (its impactc build lines)"""
        return sorted(re.findall(r" build --solver impactc_sqp (problems/\S+) -o ", output))

    assert len(built(make())) == 3
    assert built(make()) == [], "a second make does nothing"
    time.sleep(1.1)  # make compares times to the second on some file systems
    with open(root / "problems" / "models" / "cart_pendulum_model.yaml", "a") as model:
        model.write("# an edit\n")
    assert built(make()) == ["problems/cart_pendulum.yaml", "problems/cart_pendulum_mpc.yaml"]
    assert "step  0: status 0" in make("run")
