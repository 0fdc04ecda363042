"""Inputs a hostile or careless user writes: every one is a positioned error (exit 1) or a
usage error (exit 2), quickly, within bounded memory, and nothing of a file that is not a
model is ever printed. (The single-mistake corpus is tests/invalid/, checked by
test_validation.py; these need a file system or the command line.)"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conftest import ROOT, run_cli, run_process

MOTOR = (ROOT / "tests" / "invalid" / "N_float.yaml").read_text().split("\n", 1)[1] \
    .replace("N: 10.5", "N: 10")


def write(tmp_path: Path, text: str, name: str = "problem.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def with_model_file(tmp_path: Path, model_file: str) -> Path:
    start, end = MOTOR.index("model:"), MOTOR.index("parameters:")
    return write(tmp_path, MOTOR[:start] + f"model: {{file: {model_file}}}\n" + MOTOR[end:])


def test_a_model_file_that_is_no_model_is_named_never_quoted(tmp_path: Path) -> None:
    secret = tmp_path / "id_key"
    secret.write_text("-----BEGIN PRIVATE KEY-----\nMIIEvQIBADANBgkqhkiG9w0BAQEFAASC\n")
    for target in (str(secret), "/etc/passwd"):
        result = run_cli("check", str(with_model_file(tmp_path, target)))
        assert result.returncode == 1 and "is not a .yaml file" in result.stderr
        assert "MIIEvQ" not in result.stderr + result.stdout
        assert "root:" not in result.stderr + result.stdout
    yaml_secret = tmp_path / "secrets.yaml"
    yaml_secret.write_text("aws_key: AKIAIOSFODNN7EXAMPLE\n")
    result = run_cli("check", str(with_model_file(tmp_path, str(yaml_secret))))
    assert result.returncode == 1 and "is not an IMPACT model" in result.stderr
    assert "AKIA" not in result.stderr + result.stdout


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_or_a_device_is_refused_without_reading(tmp_path: Path) -> None:
    fifo = tmp_path / "model.yaml"
    os.mkfifo(fifo)
    for target in (str(fifo), "/dev/zero"):
        # a process of its own, with a time limit: a FIFO read would block forever
        result = run_process("check", str(with_model_file(tmp_path, target)), timeout=60)
        assert result.returncode == 1, result.stderr
        assert "not a regular file" in result.stderr or "is not a .yaml file" in result.stderr


def test_a_huge_file_is_refused_by_its_size(tmp_path: Path) -> None:
    path = write(tmp_path, MOTOR + "# " + "x" * 5_000_000 + "\n")
    result = run_cli("check", str(path))
    assert result.returncode == 1 and "the most impactc reads" in result.stderr


def test_an_alias_bomb_is_refused(tmp_path: Path) -> None:
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n"
        for i in range(8))
    result = run_cli("check", str(write(tmp_path, MOTOR + bomb)))
    assert result.returncode == 1 and "anchors and aliases" in result.stderr


def test_an_objective_of_ten_thousand_terms_is_read(tmp_path: Path) -> None:
    terms = " + ".join(f"{i % 7 + 1}*v**2" for i in range(10_000))
    path = write(tmp_path, MOTOR.replace("integral: x.T @ Q @ x + v**2",
                                         f"integral: x.T @ Q @ x + {terms}"))
    result = run_cli("check", str(path))
    assert result.returncode == 0, result.stderr


def test_the_limits_can_be_lifted(tmp_path: Path) -> None:
    path = write(tmp_path, MOTOR.replace("N: 10", "N: 20000"))
    assert run_cli("check", str(path)).returncode == 1
    lifted = run_process("check", str(path), env={"IMPACTC_NO_LIMITS": "1"})
    assert lifted.returncode == 0, lifted.stderr


def test_a_schedule_naming_an_unknown_parameter_is_positioned(tmp_path: Path) -> None:
    schedule = write(tmp_path, "schedule:\n  - {t: 0.1, set: {x_sz: [-3, 0]}}\n"
                     "  - {t: 0.2, set: {x_s: [1, 2, 3]}}\n", "schedule.yaml")
    result = run_cli("simulate", "problems/motor.yaml", "--steps", "3", "--schedule",
                     str(schedule))
    assert result.returncode == 1
    assert f"{schedule}:2:20: error: unknown parameter 'x_sz' (did you mean 'x_s'?)" \
        in result.stderr
    assert f"{schedule}:3:25: error: 'x_s' takes 2 numbers, got 3" in result.stderr


@pytest.mark.parametrize("value", ["nan", "inf", "1,nan@0.1", "1@nan"])
def test_a_non_finite_disturbance_is_a_usage_error(value: str) -> None:
    result = run_cli("simulate", "problems/motor.yaml", "--steps", "2", "--disturbance", value)
    assert result.returncode == 2 and "finite" in result.stderr


def test_solver_options_from_the_command_line_are_checked() -> None:
    typo = run_cli("solve", "problems/motor.yaml", "--solver", "impactc_sqp", "--option",
                   "hesian=exact")
    assert typo.returncode == 2 and "did you mean 'hessian'" in typo.stderr
    wrong = run_cli("solve", "problems/motor.yaml", "--solver", "impactc_sqp", "--option",
                    "max_iter=-3")
    assert wrong.returncode == 2 and "max_iter" in wrong.stderr
