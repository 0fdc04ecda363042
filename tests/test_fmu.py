"""Stage: export as FMUs. The controller as FMI 3.0 and 2.0 co-simulation units, run by a real
FMI client (fmpy): validated, stepped, closed with a plant FMU made by CasADi, misused."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from impactc.export.build import build
from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.simulate.closed_loop import CompiledController, simulate
from impactc.simulate.plants import PLANT_SUBSTEPS, model_plant

from conftest import ROOT, run_cli

fmpy = pytest.importorskip("fmpy", reason="fmpy is the FMI client of these tests")
pytestmark = [pytest.mark.c,
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")]

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Model, FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402


@pytest.fixture(scope="session")
def fmu_folder(builds, tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """The motor's controller with both FMUs, built once."""
    directory = tmp_path_factory.mktemp("fmu")
    text = (ROOT / "problems" / "motor.yaml").read_text()
    problem = directory / "motor.yaml"
    problem.write_text(text.replace("export: [c, python, simulink, matlab]",
                                    "export: [c, python, fmu, fmu2]"))
    nlp = compile_nlp(problem, Overrides(solver="impactc_sqp"))
    return nlp, builds.folder("fmu-motor", lambda out: build(nlp, out, "motor.yaml"))


class Controller:
    """One instance of a controller FMU through fmpy, either version."""

    def __init__(self, fmu: Path, instance: str = "controller"):
        self.md = read_model_description(str(fmu))
        self.version = 3 if self.md.fmiVersion.startswith("3") else 2
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        cls = FMU3Slave if self.version == 3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(str(fmu)),
                       modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName=instance)
        if self.version == 3:
            self.fmu.instantiate(loggingOn=True, logMessage=self._log3)
        else:
            self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks2())
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def _log3(self, environment: Any, status: int, category: bytes, message: bytes) -> None:
        self.messages.append(message.decode())

    def _log2(self, environment: Any, instance: bytes, status: int, category: bytes,
              message: bytes) -> None:
        self.messages.append(message.decode())

    def _callbacks2(self) -> Any:
        """FMI 2.0's callbacks, the logger formatted by fmpy's proxy (it is variadic)."""
        from ctypes import byref

        from fmpy import calloc, free
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )
        from fmpy.logging import addLoggerProxy
        self._keep = callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        return callbacks

    def set(self, names: list[str], values: list[float]) -> None:
        refs = [self.vr[n] for n in names]
        (self.fmu.setFloat64 if self.version == 3 else self.fmu.setReal)(refs, list(values))

    def get(self, names: list[str]) -> list[float]:
        refs = [self.vr[n] for n in names]
        return list((self.fmu.getFloat64 if self.version == 3 else self.fmu.getReal)(refs))

    def status(self) -> list[int]:
        refs = [self.vr["status"], self.vr["iterations"]]
        return list((self.fmu.getInt32 if self.version == 3 else self.fmu.getInteger)(refs))


FMUS = ["motor.fmu", "motor_fmi2.fmu"]


@pytest.mark.parametrize("name", FMUS)
def test_the_fmus_pass_fmpys_validation(fmu_folder, name: str) -> None:
    _, folder = fmu_folder
    assert validate_fmu(str(folder / name)) == []
    md = read_model_description(str(folder / name))
    names = [v.name for v in md.modelVariables]
    assert names[:3] == ["time", "theta", "omega"] and "v" in names and "status" in names
    assert float(md.defaultExperiment.stepSize) == pytest.approx(0.1666 / 50)
    units = {v.name: v.unit for v in md.modelVariables if getattr(v, "unit", None)}
    assert units["theta"] == "rad" and units["v"] == "V"
    # the control depends directly on the measured state (direct feedthrough)
    outputs = {o.variable.name: [d.name for d in o.dependencies] for o in md.outputs}
    assert outputs["v"] == ["theta", "omega"]


@pytest.mark.parametrize("name", FMUS)
def test_every_fmi_function_is_exported(fmu_folder, name: str) -> None:
    import inspect
    _, folder = fmu_folder
    cls, prefix = (FMU3Slave, "fmi3") if name == "motor.fmu" else (FMU2Slave, "fmi2")
    with zipfile.ZipFile(folder / name) as zf:
        binaries = [n for n in zf.namelist() if n.startswith("binaries/") and n.endswith(".so")]
        assert binaries == [f"binaries/{'x86_64-linux' if prefix == 'fmi3' else 'linux64'}/"
                            f"{'motor' if prefix == 'fmi3' else 'motor_fmi2'}.so"] or \
            sys.platform != "linux"
        assert "sources/buildDescription.xml" in zf.namelist() or prefix == "fmi2"
        library = Path(extract(str(folder / name))) / binaries[0]
    dll = ctypes.CDLL(str(library))
    functions = [n for n, _ in inspect.getmembers(cls) if n.startswith(prefix)]
    assert len(functions) > 30
    missing = [f for f in functions if not hasattr(dll, f)]
    assert not missing


def test_the_units_sources_build_its_binary(fmu_folder, tmp_path: Path) -> None:
    """A tool without the binary builds it from the archive's sources alone, as its
    buildDescription.xml lists them: the FMU holds every file they include."""
    from lxml import etree
    _, folder = fmu_folder
    with zipfile.ZipFile(folder / "motor.fmu") as zf:
        zf.extractall(tmp_path, [n for n in zf.namelist() if n.startswith("sources/")])
    sources = tmp_path / "sources"
    listed = [e.get("name") for e in etree.parse(str(sources / "buildDescription.xml"))
              .iter("SourceFile")]
    assert "motor_qp.c" in listed and "motor_casadi.c" in listed
    library = tmp_path / "motor.so"
    result = subprocess.run(["cc", "-std=c99", "-O1", "-shared", "-fPIC", "-o", str(library),
                             *listed, "-lm"], cwd=sources, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert hasattr(ctypes.CDLL(str(library)), "fmi3InstantiateCoSimulation")


@pytest.mark.parametrize("name", FMUS)
def test_the_first_control_is_the_c_apis(fmu_folder, name: str) -> None:
    nlp, folder = fmu_folder
    controller = Controller(folder / name)
    c_api = CompiledController(folder, nlp, nlp.p_default.copy())
    for state, target in (([0.0, 0.0], [-3.0, 0.0]), ([0.4, -7.0], [-1.0, 0.0]),
                          ([-2.0, 3.0], [-1.0, 0.0])):
        controller.set(["theta", "omega", "x_s[1]", "x_s[2]"], state + target)
        c_api.set_parameter("x_s", np.array(target))
        u, _, _ = c_api.step(np.array(state))
        assert controller.get(["v"])[0] == pytest.approx(float(u[0]), abs=1e-12, rel=1e-12)
        assert controller.status() == [0, c_api.m.stats["iterations"]]
    controller.fmu.terminate()
    controller.fmu.freeInstance()


def plant_fmu(directory: Path) -> Any:
    """The motor as a model-exchange FMU made by CasADi, integrated here by RK4 with
    impactc simulate's substeps, through fmpy."""
    sys.path.insert(0, str(ROOT / "tests"))
    from test_models import make_fmu
    path = make_fmu(directory)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    model = FMU3Model(guid=md.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=md.modelExchange.modelIdentifier, instanceName="plant")
    model.instantiate()
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.enterContinuousTimeMode()

    states, derivatives = (ctypes.c_double * 2)(), (ctypes.c_double * 2)()

    def derivative(x: np.ndarray, u: float) -> np.ndarray:
        model.setFloat64([vr["v"]], [u])
        states[0], states[1] = float(x[0]), float(x[1])
        model.setContinuousStates(states, 2)
        model.getContinuousStateDerivatives(derivatives, 2)
        return np.array(list(derivatives))

    def step(x: np.ndarray, u: float, dt: float) -> np.ndarray:
        h = dt / PLANT_SUBSTEPS
        for _ in range(PLANT_SUBSTEPS):
            k1 = derivative(x, u)
            k2 = derivative(x + h / 2 * k1, u)
            k3 = derivative(x + h / 2 * k2, u)
            k4 = derivative(x + h * k3, u)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x
    return step


@pytest.mark.parametrize("name", FMUS)
def test_a_closed_loop_of_fmus_is_impactc_simulates(fmu_folder, tmp_path: Path,
                                                    name: str) -> None:
    nlp, folder = fmu_folder
    steps, dt = 40, nlp.problem.sample_time
    expected = simulate(nlp, steps, CompiledController(folder, nlp, nlp.p_default.copy()),
                        model_plant(nlp, dt), nlp.p_default.copy())
    controller = Controller(folder / name)
    plant = plant_fmu(tmp_path)
    x, X = np.zeros(2), [np.zeros(2)]
    for k in range(steps):
        controller.set(["theta", "omega"], x.tolist())
        (u,) = controller.get(["v"])
        controller.fmu.doStep(k * dt, dt)
        x = plant(x, u, dt)
        X.append(x)
    np.testing.assert_allclose(np.array(X).T, expected.X, rtol=1e-8, atol=1e-8)
    assert expected.X[0, -1] < -2  # the loop went somewhere: the motor turns to x_s = -3


@pytest.mark.parametrize("name", FMUS)
def test_bad_use_is_an_fmi_error_and_a_logged_message(fmu_folder, name: str) -> None:
    _, folder = fmu_folder
    c = Controller(folder / name)
    def refused(call: Any) -> None:
        with pytest.raises(FMICallException) as raised:
            call()
        assert raised.value.status == 3  # fmi2Error and fmi3Error alike
    refused(lambda: c.fmu.getFloat64([9999]) if c.version == 3 else c.fmu.getReal([9999]))
    assert any("no variable has the value reference 9999" in m for m in c.messages)
    refused(lambda: c.set(["theta"], [float("nan")]))
    assert any("must be finite" in m for m in c.messages)
    refused(lambda: c.set(["v"], [1.0]))
    assert any("cannot be set" in m for m in c.messages)
    # stepping before the initialization is done, after a reset
    c.fmu.reset()
    refused(lambda: c.fmu.doStep(0.0, 0.01))
    assert any("doStep before the initialization" in m for m in c.messages)
    # and the instance is still usable
    if c.version == 2:
        c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.exitInitializationMode()
    c.set(["theta", "omega"], [0.0, 0.0])
    assert c.get(["v"])[0] == pytest.approx(-10.0)
    assert c.status()[0] == 0
    c.fmu.doStep(0.0, 0.01)
    c.fmu.terminate()
    c.fmu.freeInstance()


def test_the_fmus_hold_no_path_of_the_build(fmu_folder, tmp_path: Path) -> None:
    _, folder = fmu_folder
    for name in FMUS:
        copy = tmp_path / "elsewhere" / name
        copy.parent.mkdir(exist_ok=True)
        shutil.copy(folder / name, copy)
        with zipfile.ZipFile(copy) as zf:
            for member in zf.namelist():
                data = zf.read(member)
                assert str(folder).encode() not in data, member
                assert str(folder.parent).encode() not in data, member
        c = Controller(copy, instance="moved")
        c.set(["theta", "omega"], [0.0, 0.0])
        assert c.get(["v"])[0] == pytest.approx(-10.0)


def test_an_fmu_is_asked_for_in_the_file_or_on_the_command_line(tmp_path: Path) -> None:
    result = run_cli("build", "problems/motor.yaml", "--export", "fmu2", "--no-compile",
                     "-o", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "motor_fmi2.c").is_file()
    assert not (tmp_path / "out" / "motor_fmi3.c").exists()
