"""Simulink artifacts: the S-functions driven by a stand-in run-time, and the .slx by structure."""

from __future__ import annotations

import re
import subprocess
import zipfile
from pathlib import Path

import pytest
from c_programs import SANITIZE, STRICT, compile_library
from lxml import etree

from conftest import ROOT, require_tool

HARNESS = ROOT / "tests" / "c" / "simulink"

pytestmark = pytest.mark.c


@pytest.mark.sanitize
def test_sfunctions_in_a_closed_loop_under_sanitizers(sqp_folders,
                                                      tmp_path: Path) -> None:
    cc = require_tool("cc")
    folder = sqp_folders["motor"]
    objects = compile_library(folder, tmp_path, SANITIZE)
    exe = tmp_path / "harness"
    build = subprocess.run([cc, *STRICT, *SANITIZE, f"-I{HARNESS}", f"-I{folder}", "-o", str(exe),
                            str(HARNESS / "harness.c"), *objects, "-lm"],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300, cwd=folder)
    assert "FAIL" not in run.stdout, run.stdout
    assert run.returncode == 0 and "0 failures" in run.stdout, run.stdout + run.stderr
    assert "ERROR: AddressSanitizer" not in run.stderr and "runtime error" not in run.stderr
    assert run.stdout.count("ok ") == 13


def test_sfunction_sources_compile_strictly_against_the_harness(sqp_folders) -> None:
    cc = require_tool("cc")
    folder = sqp_folders["cart_pendulum_dae"]
    for source in ("cart_pendulum_dae_sfunction.c", "cart_pendulum_dae_plant_sfunction.c",
                   "cart_pendulum_dae_cost_sfunction.c"):
        result = subprocess.run([cc, *STRICT, "-fsyntax-only", f"-I{HARNESS}", source],
                                cwd=folder, capture_output=True, text=True)
        assert result.returncode == 0, result.stderr


def test_slx_is_a_valid_opc_package_with_the_problems_blocks(sqp_folders) -> None:
    folder = sqp_folders["motor"]
    with zipfile.ZipFile(folder / "motor.slx") as archive:
        names = archive.namelist()
        assert names == sorted(names)
        assert set(names) == {"[Content_Types].xml", "_rels/.rels", "metadata/coreProperties.xml",
                              "simulink/blockdiagram.xml"}
        parts = {n: etree.fromstring(archive.read(n)) for n in names}  # well-formed XML
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in archive.infolist())
    types = parts["[Content_Types].xml"]
    overrides = {e.get("PartName") for e in types if e.tag.endswith("Override")}
    assert overrides == {"/simulink/blockdiagram.xml", "/metadata/coreProperties.xml"}
    targets = {e.get("Target") for e in parts["_rels/.rels"]}
    assert targets == {"simulink/blockdiagram.xml", "metadata/coreProperties.xml"}
    diagram = parts["simulink/blockdiagram.xml"]
    assert diagram.find("Library").get("Name") == "motor"
    blocks = diagram.findall(".//Block")
    assert [b.get("Name") for b in blocks] == ["motor MPC", "motor plant", "motor cost"]
    assert all(b.get("BlockType") == "S-Function" for b in blocks)

    def param(block, name):
        return next(p.text for p in block.findall("P") if p.get("Name") == name)

    mpc, plant, cost = blocks
    assert param(mpc, "FunctionName") == "motor_sfunction"
    # inputs: x_current and the 5 other parameters of problems/motor.yaml, then start
    assert param(mpc, "Ports") == "[7, 4]" and param(plant, "Ports") == "[1, 1]"
    assert param(cost, "Ports") == "[2, 1]"
    labels = re.findall(r"port_label\('(input|output)', (\d+), '([^']+)'\)",
                        mpc.find("Mask/Display").text)
    assert [label for kind, _, label in labels if kind == "input"] == \
        ["x_current", "x_s", "u_s", "Q", "R", "Qf", "start"]
    assert [label for kind, _, label in labels if kind == "output"] == \
        ["u_opt(0)", "x_opt", "u_opt", "status"]
    sample = mpc.find("Mask/MaskParameter")
    assert sample.get("Name") == "Ts" and float(sample.find("Value").text) == 0.1666 / 50


def test_the_slx_of_a_problem_without_x_current(sqp_folders) -> None:
    with zipfile.ZipFile(sqp_folders["min_time"] / "min_time.slx") as archive:
        diagram = etree.fromstring(archive.read("simulink/blockdiagram.xml"))
    mpc = diagram.findall(".//Block")[0]
    assert "port_label('input', 1, 'start')" in mpc.find("Mask/Display").text


def test_build_scripts_use_relative_paths(sqp_folders) -> None:
    folder = sqp_folders["motor"]
    for script in ("build_motor_sfunction.m", "build_motor_mex.m"):
        text = (folder / script).read_text()
        assert "mex(" in text and "/tmp" not in text and str(ROOT) not in text
