"""The `impactc check` command: summary lines, JSON, exit codes, no tracebacks."""

from __future__ import annotations

import json
from pathlib import Path

from impactc import __version__

from conftest import PROBLEMS, ROOT, run_cli


def test_check_all_examples_prints_one_summary_line_each() -> None:
    result = run_cli("check", *[str(p.relative_to(ROOT)) for p in PROBLEMS])
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) == len(PROBLEMS) + 1
    assert lines[-1] == f"{len(PROBLEMS)} files: {len(PROBLEMS)} ok"
    motor = next(line for line in lines if line.startswith("problems/motor.yaml"))
    assert "nx=2 nu=1 nz=0 np=14 N=50 method=multiple_shooting solver=sqpmethod+qrqp" in motor


def test_check_reports_errors_with_positions_and_exit_1() -> None:
    bad = ROOT / "tests" / "invalid" / "unknown_top_key.yaml"
    result = run_cli("check", str(bad))
    assert result.returncode == 1
    assert f"{bad}:22:1: error: unknown key 'horizn'" in result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_check_exits_1_if_any_file_is_invalid() -> None:
    result = run_cli("check", "problems/motor.yaml", "tests/invalid/N_zero.yaml")
    assert result.returncode == 1
    assert result.stdout.startswith("problems/motor.yaml: ok")


def test_check_json() -> None:
    result = run_cli("check", "--json", "problems/motor.yaml", "tests/invalid/N_zero.yaml")
    assert result.returncode == 1
    good, bad = json.loads(result.stdout)
    assert good["ok"] and good["summary"]["nx"] == 2 and good["summary"]["N"] == 50
    assert not bad["ok"] and bad["diagnostics"][0]["line"] == 31


def test_check_dump_prints_the_problem() -> None:
    result = run_cli("check", "--dump", "problems/motor.yaml")
    assert result.returncode == 0
    assert "domega/dt = ((-12.5*omega)+(230*v))" in result.stdout
    assert "x_current: parameter x_meas" in result.stdout


def test_version() -> None:
    result = run_cli("--version")
    assert result.returncode == 0 and __version__ in result.stdout


def test_usage_error_exits_2() -> None:
    assert run_cli("check").returncode == 2
    assert run_cli("no-such-command").returncode == 2


def test_no_traceback_for_any_invalid_file() -> None:
    files = sorted(str(p) for p in (ROOT / "tests" / "invalid").glob("*.yaml"))
    result = run_cli("check", *files)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr and "internal error" not in result.stderr
    assert result.stderr.count(": error: ") >= len(files)


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    result = run_cli("check", str(tmp_path / "nope.yaml"))
    assert result.returncode == 1 and "cannot read file" in result.stderr


def test_shadowing_a_builtin_name_warns(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "min_time.yaml").read_text()
    text = text.replace("{name: p, unit: m}", "{name: t, unit: m}").replace("p: v", "t: v")
    text = text.replace("p: {from: 0, to: 1}", "t: {from: 0, to: 1}").replace("p == 1", "t == 1")
    path = tmp_path / "shadow.yaml"
    path.write_text(text)
    result = run_cli("check", str(path))
    assert result.returncode == 0, result.stderr
    assert "warning: the state 't' hides the built-in 't' (time)" in result.stderr


def test_an_internal_error_is_one_short_line_and_exit_70(monkeypatch) -> None:
    from click.testing import CliRunner

    import impactc.pipeline
    from impactc.cli import main

    def broken(files):
        raise RuntimeError("simulated bug")
    monkeypatch.setattr(impactc.pipeline, "check_files", broken)
    monkeypatch.delenv("IMPACTC_DEBUG", raising=False)
    result = CliRunner().invoke(main, ["check", "problems/motor.yaml"])
    assert result.exit_code == 70
    assert "impactc: internal error: RuntimeError: simulated bug" in result.output
    assert "Traceback" not in result.output


def test_warnings_reach_the_user_from_every_command(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "motor.yaml").read_text().replace(
        "type: multiple_shooting         # single_shooting | direct_collocation",
        "type: direct_collocation").replace("max_iter: 20", "max_iter: 50")
    problem = tmp_path / "motor.yaml"
    problem.write_text(text)
    for command in (["check"], ["solve"], ["build", "--no-compile", "-o", str(tmp_path / "b")]):
        result = run_cli(*command, str(problem))
        assert result.returncode == 0, result.stderr
        assert "warning: direct_collocation has no integrator; 'integrator' is ignored" in \
            result.stderr, command
        first_line = result.stderr.splitlines()[0]
        assert "warning:" in first_line  # printed before anything else


def test_a_refused_export_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "out" / "motor"
    result = run_cli("build", "problems/motor.yaml", "--solver", "impactc_sqp", "--method",
                     "single_shooting", "-o", str(out))
    assert result.returncode == 1 and "impactc_sqp cannot export this problem" in result.stderr
    assert not (tmp_path / "out").exists()


def test_a_collocation_key_without_collocation_is_a_positioned_warning(tmp_path: Path) -> None:
    text = (ROOT / "problems" / "motor.yaml").read_text()
    text = text.replace("  N: 50", "  N: 50\n  degree: 3", 1)
    assert "degree: 3" in text
    problem = tmp_path / "motor.yaml"
    problem.write_text(text)
    result = run_cli("check", str(problem))
    assert result.returncode == 0, result.stderr
    line = next(n for n, t in enumerate(text.splitlines(), 1) if t == "  degree: 3")
    assert f"motor.yaml:{line}:3: warning: 'degree' applies to collocation" in result.stderr
