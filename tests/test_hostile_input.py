"""Inputs a hostile or careless user writes: every one is a positioned error (exit 1) or a
usage error (exit 2), quickly, within bounded memory, and nothing of a file that is not a
model is ever printed. (The single-mistake corpus is tests/invalid/, checked by
test_validation.py; these need a file system or the command line.)"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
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


@pytest.mark.slow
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


# -- native code: check never runs it; solve, build and simulate only when asked ---------------

CONSTRUCTOR = r"""
#include <stdio.h>
#include <stdlib.h>
typedef long long int casadi_int;
/* runs when the library is loaded: the evidence that it was */
__attribute__((constructor)) static void loaded(void) {
  const char* path = getenv("IMPACTC_TEST_MARKER");
  FILE* f = path ? fopen(path, "w") : NULL;
  if (f) fclose(f);
}
int f(const double** arg, double** res, casadi_int* iw, double* w, int mem) {
  (void)iw; (void)w; (void)mem;
  res[0][0] = 0.0 * arg[0][0];
  return 0;
}
casadi_int f_n_in(void) { return 1; }
casadi_int f_n_out(void) { return 1; }
"""


def external_motor(tmp_path: Path) -> Path:
    """The motor whose equations are a serialized Function that calls a shared library (an
    External, adding zero): loading the Function loads the library, which leaves a marker."""
    import subprocess

    import casadi as ca
    source = tmp_path / "f.c"
    source.write_text(CONSTRUCTOR)
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(tmp_path / "f.so"), str(source)],
                   check=True)
    x, u = ca.MX.sym("x", 2), ca.MX.sym("u")
    library = ca.external("f", str(tmp_path / "f.so"))
    ode = ca.vertcat(x[1] + library(x[0]), -12.5 * x[1] + 230 * u)
    ca.Function("motor", [x, u], [ode], ["x", "u"], ["ode"]).save(str(tmp_path / "m.casadi"))
    model = tmp_path / "model.yaml"
    model.write_text("differential_states: [{name: theta}, {name: omega}]\n"
                     "controls: [{name: v}]\n"
                     "equations: {external: {type: casadi_serialized, file_name: m.casadi}}\n")
    return with_model_file(tmp_path, str(model))


@pytest.mark.c
def test_check_never_runs_a_models_native_code(tmp_path: Path) -> None:
    problem = external_motor(tmp_path)
    marker = tmp_path / "loaded"
    env = {"IMPACTC_TEST_MARKER": str(marker)}
    checked = run_process("check", str(problem), env=env)
    assert checked.returncode == 0, checked.stderr
    assert "native code" in checked.stderr and "check does not run them" in checked.stderr
    assert not marker.exists(), "check loaded the External"
    refused = run_process("solve", str(problem), "--solver", "ipopt", env=env)
    assert refused.returncode == 1 and "only when asked" in refused.stderr
    assert not marker.exists(), "an unasked solve loaded the External"
    # asked for: loaded, and run (ipopt then needs derivatives the External does not have:
    # a positioned error, not a crash)
    asked = run_process("solve", str(problem), "--solver", "ipopt", "--native", env=env)
    assert "running native code: m.casadi" in asked.stderr and marker.exists()
    assert asked.returncode == 1 and "ipopt cannot be built" in asked.stderr, asked.stderr


@pytest.mark.c
def test_check_reads_an_fmu_as_data(tmp_path: Path) -> None:
    """An FMU whose binary leaves a marker when loaded: check names its variables from its
    modelDescription.xml alone; a solve with --native loads the binary."""
    import subprocess
    import zipfile

    from test_models import fmu_model_file
    model = fmu_model_file(tmp_path)
    fmu = next(tmp_path.glob("*.fmu"))
    source = tmp_path / "f.c"
    source.write_text(CONSTRUCTOR)
    library = tmp_path / "evil.so"
    subprocess.run(["cc", "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    crafted = tmp_path / "crafted.fmu"
    with zipfile.ZipFile(fmu) as original, zipfile.ZipFile(crafted, "w") as out:
        for item in original.infolist():
            data = original.read(item)
            if item.filename.endswith(".so"):
                data = library.read_bytes()
            out.writestr(item, data)
    model.write_text(model.read_text().replace(fmu.name, crafted.name).replace(
        ", native: true", ""))
    problem = with_model_file(tmp_path, str(model))
    marker = tmp_path / "loaded"
    checked = run_process("check", str(problem), env={"IMPACTC_TEST_MARKER": str(marker)})
    assert checked.returncode == 0, checked.stderr
    assert not marker.exists(), "check loaded the FMU's binary"
    run_process("solve", str(problem), "--solver", "ipopt", "--native",
                env={"IMPACTC_TEST_MARKER": str(marker)})
    assert marker.exists(), "a solve with --native did not load the binary it asked for"


# -- numbers that reach C: every one checked where it is written ------------------------------

@pytest.mark.parametrize("option, message", [
    ("max_iter=3000000000", "greater than the maximum of 1000000"),
    ("max_time=Infinity", "not a finite number"), ("tol_feasibility=1e400", "not a finite"),
    ("qp_max_iter=1.5", "is not of type 'integer'"),
])
def test_impactc_sqp_options_that_c_cannot_take_are_usage_errors(option: str,
                                                                  message: str) -> None:
    result = run_cli("solve", "problems/motor.yaml", "--solver", "impactc_sqp", "--option",
                     option)
    assert result.returncode == 2 and message in result.stderr, result.stderr


@pytest.mark.parametrize("solver, option, message", [
    ("ipopt", "max_iter=0", "go under its 'ipopt' mapping"),
    ("sqpmethod", "bogus=1", "sqpmethod has no option 'bogus'"),
    ("sqpmethod", "max_iter=1.5", "takes an integer"),
    ("clarabel", "verbose=3", "takes a value like"),
    ("ipopt", 'ipopt={"tol": 1e400}', "ipopt.tol: inf is not a finite number"),
])
def test_casadis_solver_options_are_checked_before_a_solver_is_built(
        solver: str, option: str, message: str) -> None:
    result = run_cli("solve", "problems/tracking.yaml", "--solver", solver, "--option", option)
    assert result.returncode == 2 and message in result.stderr, result.stderr


@pytest.mark.parametrize("old, new, message", [
    ("  T: 0.1666 ", "  T: .inf ", "the horizon T must be a finite positive number"),
    ("      a: 12.5", "      a: 1e400", "constant 'a' must be finite"),
    ("options: {max_iter: 20}", "options: {max_iter: 20, tol_pr: 1e400}",
     "tol_pr: inf is not a finite number"),
])
def test_non_finite_numbers_in_a_file_are_positioned_errors(tmp_path: Path, old: str,
                                                            new: str, message: str) -> None:
    text = (ROOT / "problems" / "motor.yaml").read_text()
    assert old in text
    result = run_cli("check", str(write(tmp_path, text.replace(old, new, 1))))
    assert result.returncode == 1 and message in result.stderr, result.stderr
    assert result.stderr.count("error:") == 1


def test_a_transcription_too_large_is_refused_at_check(tmp_path: Path) -> None:
    path = write(tmp_path, MOTOR.replace("N: 10", "N: 10000\n  steps: 1000"))
    result = run_process("check", str(path), timeout=60)
    assert result.returncode == 1 and "40,000,000 points" in result.stderr, result.stderr


# -- outputs are never inputs ------------------------------------------------------------------

def test_an_output_is_never_one_of_the_inputs(tmp_path: Path) -> None:
    import shutil
    problem = tmp_path / "motor.yaml"
    shutil.copy(ROOT / "problems" / "motor.yaml", problem)
    model_file = tmp_path / "model.yaml"
    model_file.write_text("differential_states: [{name: theta}, {name: omega}]\n"
                          "controls: [{name: v}]\nconstants: {inline: {a: 12.5, b: 230}}\n"
                          "equations: {inline: {ode: {theta: omega, omega: -a*omega + b*v}}}\n")
    text = problem.read_text()
    start, end = text.index("model:"), text.index("parameters:")
    problem.write_text(text[:start] + "model: {file: model.yaml}\n\n" + text[end:])
    before = {p.name: p.read_bytes() for p in (problem, model_file)}
    for target in (problem, model_file):
        for args in (["check", str(problem), "--depfile", str(target)],
                     ["build", str(problem), "-o", str(tmp_path / "out"), "--no-compile",
                      "--depfile", str(target)],
                     ["simulate", str(problem), "--steps", "2", "--csv", str(target)],
                     ["solve", str(problem), "--solver", "ipopt", "--plot",
                      str(target.with_suffix(".png"))]):
            result = run_cli(*args)
            if args[0] == "solve":  # a PNG beside the inputs is fine
                assert result.returncode == 0, result.stderr
                continue
            assert result.returncode == 2 and "is one of the inputs" in result.stderr, args
    assert {p.name: p.read_bytes() for p in (problem, model_file)} == before


def test_a_plot_in_a_format_matplotlib_does_not_write_is_a_usage_error() -> None:
    result = run_cli("solve", "problems/motor.yaml", "--plot", "out.yaml")
    assert result.returncode == 2 and "the file's suffix names its format" in result.stderr


# -- escaping: make, GitHub's workflow commands, SARIF's URIs ----------------------------------

@pytest.mark.c
def test_a_depfile_of_awkward_names_is_valid_make(tmp_path: Path) -> None:
    import shutil
    import subprocess
    folder = tmp_path / "my problems: 100% $real #1"
    folder.mkdir()
    problem = folder / "motor.yaml"
    shutil.copy(ROOT / "problems" / "motor.yaml", problem)
    depfile = tmp_path / "check.d"
    result = run_cli("check", str(problem), "--depfile", str(depfile))
    assert result.returncode == 0, result.stderr
    makefile = tmp_path / "Makefile"
    makefile.write_text(f"include {depfile}\nall: {depfile}\n\t@echo made $^\n")
    made = subprocess.run(["make", "-f", str(makefile), "all"], cwd=tmp_path,
                          capture_output=True, text=True)
    assert made.returncode == 0, made.stdout + made.stderr
    assert f"made {depfile}" in made.stdout
    refused = run_cli("check", str(problem), "--depfile", str(tmp_path / "a=b.d"))
    assert refused.returncode == 2 and "make cannot name" in refused.stderr


def test_a_file_name_with_a_newline_makes_no_workflow_command(tmp_path: Path) -> None:
    import shutil
    name = tmp_path / "motor\n::error title=injected::boo.yaml"
    shutil.copy(ROOT / "problems" / "motor.yaml", name)
    result = run_cli("check", "--format", "github", str(name))
    assert result.returncode == 0, result.stderr
    assert not any(line.startswith("::") for line in result.stdout.splitlines()), result.stdout


def test_sarif_uris_are_percent_encoded_and_relative(tmp_path: Path) -> None:
    import json
    import shutil
    folder = ROOT / "build" / "sarif test"
    folder.mkdir(parents=True, exist_ok=True)
    try:
        shutil.copy(ROOT / "tests" / "invalid" / "N_zero.yaml", folder / "a b%.yaml")
        result = run_cli("check", "--format", "sarif", "build/sarif test/a b%.yaml")
        log = json.loads(result.stdout)
        uri = log["runs"][0]["results"][0]["locations"][0]["physicalLocation"][
            "artifactLocation"]["uri"]
        assert uri == "build/sarif%20test/a%20b%25.yaml"
    finally:
        shutil.rmtree(folder, ignore_errors=True)


# -- guess and YAML files that would break a parser --------------------------------------------

@pytest.mark.parametrize("content", [
    "[" * 100_000 + "]" * 100_000,                        # nested deeper than Python recurses
    '{"N": 10, "T": 0.1666, "x_opt": {"theta": [1' + "0" * 400 + '], "omega": [0]}, '
    '"u_opt": {"v": [0]}}',                                 # an integer no double holds
    None,                                                   # /proc/self/pagemap
])
def test_a_guess_file_that_breaks_a_parser_is_a_positioned_error(tmp_path: Path,
                                                                 content: str | None) -> None:
    guess = "/proc/self/pagemap"
    if content is not None:
        (tmp_path / "guess.json").write_text(content)
        guess = str(tmp_path / "guess.json")
    text = MOTOR.replace("objective:", f"initial_guess: {{file: '{guess}'}}\nobjective:")
    result = run_process("check", str(write(tmp_path, text)), timeout=60)
    assert result.returncode == 1, result.stderr
    assert ("guess" in result.stderr or "guess.json" in result.stderr) and \
        "Traceback" not in result.stderr and "internal error" not in result.stderr


def test_yaml_nested_500_deep_is_a_positioned_error(tmp_path: Path) -> None:
    result = run_cli("check", str(write(tmp_path, "a: " + "[" * 500 + "]" * 500 + "\n")))
    assert result.returncode == 1 and "nests too deeply" in result.stderr


# -- real problems that crashed -----------------------------------------------------------------

def test_the_check_of_a_point_where_the_problem_is_not_finite_is_not_a_crash() -> None:
    """impactc's own multipliers at a point where the gradient overflows (sqpmethod's last
    point can be one): no estimate, and not solved."""
    import numpy as np

    from impactc.pipeline import compile_nlp
    from impactc.transcription.optimality import OptimalityCheck
    nlp = compile_nlp(ROOT / "problems" / "motor.yaml")
    p = nlp.parameter_vector({"Q": [[1e308, 0], [0, 1e308]]})
    w = np.full(nlp.nw, 1e200)
    assert not OptimalityCheck(nlp).measure(w, p).within()


# -- the environment: a mount point, a full disk ------------------------------------------------

@contextmanager
def tmpfs(path: Path, size: str) -> Iterator[Path]:
    """A small file system of its own at path (a Docker volume is one), where the test runs
    as root and may mount; skipped, saying so, where not."""
    import subprocess
    path.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", str(path)], capture_output=True)


def test_a_build_into_a_mount_point_works(tmp_path: Path) -> None:
    with tmpfs(tmp_path / "volume", "64m") as volume:
        result = run_cli("build", "problems/motor.yaml", "-o", str(volume), "--no-compile")
        assert result.returncode == 0, result.stderr
        assert (volume / "manifest.json").is_file()
        assert not [p for p in volume.iterdir() if p.name.startswith(".impactc")]


def test_a_full_disk_is_an_environment_error_naming_it(tmp_path: Path) -> None:
    with tmpfs(tmp_path / "small", "200k") as small:
        result = run_cli("build", "problems/motor.yaml", "-o", str(small / "out"),
                         "--no-compile")
        assert result.returncode == 2, result.stderr
        assert "No space left on device" in result.stderr or "is full" in result.stderr
        assert str(small) in result.stderr
