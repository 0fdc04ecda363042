"""The controller as a Functional Mock-up Unit (FMI 3.0 and 2.0 co-simulation).

The FMU's variables: the measured state x_current as inputs (one per state), every other run-time
parameter as tunable parameters (one per number), and as outputs the first control, the solver
status, its iterations and the solve time. Reading an output solves the MPC for the inputs set
(once, until an input changes); doStep only advances time. Here: the variable table the C
wrapper is rendered from, modelDescription.xml (written with lxml) and the packing of the
.fmu archive."""

from __future__ import annotations

import platform
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

from impactc import __version__
from impactc.export import codegen
from impactc.transcription.nlp import Nlp

# the FMI version each export target makes
FMI_TARGETS = ((3, "fmu"), (2, "fmu2"))

# what each variable is, as the C wrapper's table says it (fmu_common.c.j2)
TIME, STATE, PARAMETER, CONTROL, STATUS, ITERATIONS, SOLVE_TIME = range(7)


@dataclass(frozen=True)
class FmuVariable:
    vr: int  # value reference: the index in the C table
    name: str
    kind: int
    causality: str  # independent | input | parameter | output
    variability: str  # continuous | tunable | discrete
    type: str  # Float64 | Int32
    start: float | None = None
    unit: str = ""
    description: str = ""
    pool: int = -1  # the parameter's index in the wrapper's list of parameter pools
    offset: int = 0  # the entry in the wrapper's buffer of that kind


def variables(nlp: Nlp) -> list[FmuVariable]:
    problem, model = nlp.problem, nlp.problem.model
    found = [FmuVariable(0, "time", TIME, "independent", "continuous", "Float64",
                         description="simulation time")]
    x_current = problem.parameter(problem.x_current).values[0] if problem.x_current else \
        np.zeros(model.nx)
    for i, v in enumerate(model.states):
        found.append(FmuVariable(len(found), v.name, STATE, "input", "continuous", "Float64",
                                 float(x_current[i]), v.unit,
                                 v.description or f"the measured {v.name}", offset=i))
    offset = 0
    for pool, p in enumerate(parameter_pools(nlp)):
        values = nlp.p_default[nlp.p_index[p.name].ravel()]
        for j, (name, value) in enumerate(zip(_entry_names(p, nlp.N), values, strict=True)):
            found.append(FmuVariable(len(found), name, PARAMETER, "parameter", "tunable",
                                     "Float64", float(value), p.unit, p.description,
                                     pool=pool, offset=offset + j))
        offset += values.size
    for i, v in enumerate(model.controls):
        found.append(FmuVariable(len(found), v.name, CONTROL, "output", "continuous", "Float64",
                                 unit=v.unit, description=f"the control {v.name} to apply "
                                 "over the next step (the first of the MPC's plan)",
                                 offset=i))
    found.append(FmuVariable(len(found), "status", STATUS, "output", "discrete", "Int32",
                             description="the solve's status: 0 solved (see the C API's "
                             "IMPACT_* codes)"))
    found.append(FmuVariable(len(found), "iterations", ITERATIONS, "output", "discrete",
                             "Int32", description="the solver's iterations"))
    found.append(FmuVariable(len(found), "solve_time", SOLVE_TIME, "output", "discrete",
                             "Float64", unit="s", description="the solve's wall time"))
    return found


def parameter_pools(nlp: Nlp) -> list[Any]:
    """The run-time parameters the FMU exposes: all but the measured state."""
    return [p for p in nlp.problem.parameters if p.name != nlp.problem.x_current]


def _entry_names(p: Any, N: int) -> list[str]:
    """One name per number, in the C API's layout (a grid point's values together, each
    column-major): p, p[i], p[i,j]; a grid parameter adds the grid point last, all 1-based."""
    rows, cols = p.shape
    copies = p.copies(N)
    names = []
    for k in range(copies):
        for j in range(cols):
            for i in range(rows):
                index = [i + 1] if cols == 1 else [i + 1, j + 1]
                if rows * cols == 1:
                    index = []
                if copies > 1:
                    index.append(k + 1)
                names.append(f"{p.name}[{','.join(map(str, index))}]" if index else p.name)
    return names


def fmu_view(nlp: Nlp) -> dict[str, Any]:
    """What the C wrappers print."""
    table = variables(nlp)
    pools = parameter_pools(nlp)
    sizes = [int(nlp.p_index[p.name].size) for p in pools]
    return {
        "variables": [{"kind": v.kind, "pool": v.pool, "offset": v.offset} for v in table],
        "count": len(table),
        "pools": [{"name": p.name, "size": size, "start": int(sum(sizes[:i]))}
                  for i, (p, size) in enumerate(zip(pools, sizes, strict=True))],
        "parameter_values": int(sum(sizes)),
        "token": instantiation_token(nlp),
    }


def instantiation_token(nlp: Nlp) -> str:
    """The same for the same problem, so that a master can check the binary it loads."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "impactc:" + nlp.problem.source_hash
                                + repr(nlp.method) + __version__)) + "}"


def model_description(nlp: Nlp, version: int) -> bytes:
    """modelDescription.xml of the FMI 3.0 (version 3) or 2.0 (version 2) FMU."""
    problem = nlp.problem
    table = variables(nlp)
    root = etree.Element("fmiModelDescription", fmiVersion="3.0" if version == 3 else "2.0",
                         modelName=problem.name,
                         description=problem.description or f"MPC controller {problem.name}",
                         generationTool=f"impactc {__version__}",
                         variableNamingConvention="structured")
    root.set("instantiationToken" if version == 3 else "guid", instantiation_token(nlp))
    etree.SubElement(root, "CoSimulation", modelIdentifier=_identifier(problem.name, version),
                     canHandleVariableCommunicationStepSize="true",
                     **({"canGetAndSetFMUState": "false", "canSerializeFMUState": "false"}
                        if version == 3 else {}))
    units = sorted({v.unit for v in table if v.unit})
    if units:
        definitions = etree.SubElement(root, "UnitDefinitions")
        for unit in units:
            etree.SubElement(definitions, "Unit", name=unit)
    etree.SubElement(root, "DefaultExperiment", startTime="0",
                     stepSize=repr(float(problem.sample_time)))
    if version == 3:
        _variables_fmi3(root, table)
    else:
        _variables_fmi2(root, table)
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def fmi_versions(exports: tuple[str, ...] | list[str]) -> list[int]:
    """The FMI versions an export list asks for."""
    return [version for version, target in FMI_TARGETS if target in exports]


def archive_name(name: str, version: int) -> str:
    return f"{_identifier(name, version)}.fmu"


def _identifier(name: str, version: int) -> str:
    return name if version == 3 else f"{name}_fmi2"


def _variables_fmi3(root: Any, table: list[FmuVariable]) -> None:
    section = etree.SubElement(root, "ModelVariables")
    for v in table:
        attributes = {"name": v.name, "valueReference": str(v.vr), "causality": v.causality,
                      "variability": v.variability}
        if v.description:
            attributes["description"] = v.description
        if v.start is not None:
            attributes["start"] = repr(v.start)
        if v.unit and v.type == "Float64":
            attributes["unit"] = v.unit
        etree.SubElement(section, v.type, **attributes)
    structure = etree.SubElement(root, "ModelStructure")
    inputs = " ".join(str(v.vr) for v in table if v.causality == "input")
    for tag in ("Output", "InitialUnknown"):
        for v in table:
            if v.causality == "output":
                element = etree.SubElement(structure, tag, valueReference=str(v.vr))
                if inputs:
                    element.set("dependencies", inputs)
                    element.set("dependenciesKind", " ".join(["dependent"] *
                                                             len(inputs.split())))


def _variables_fmi2(root: Any, table: list[FmuVariable]) -> None:
    section = etree.SubElement(root, "ModelVariables")
    index = {}
    for v in table:
        if v.causality == "independent":
            attributes = {"causality": "independent", "variability": "continuous"}
        else:
            attributes = {"causality": v.causality, "variability": v.variability}
        attributes = {"name": v.name, "valueReference": str(v.vr), **attributes}
        if v.description:
            attributes["description"] = v.description
        if v.causality == "parameter":
            attributes["initial"] = "exact"
        variable = etree.SubElement(section, "ScalarVariable", **attributes)
        index[v.vr] = len(index) + 1  # 1-based, in the order of ModelVariables
        typed = etree.SubElement(variable, "Real" if v.type == "Float64" else "Integer")
        if v.start is not None:
            typed.set("start", repr(v.start))
        if v.unit and v.type == "Float64":
            typed.set("unit", v.unit)
    structure = etree.SubElement(root, "ModelStructure")
    inputs = " ".join(str(index[v.vr]) for v in table if v.causality == "input")
    for tag in ("Outputs", "InitialUnknowns"):
        group = etree.SubElement(structure, tag)
        for v in table:
            if v.causality == "output":
                element = etree.SubElement(group, "Unknown", index=str(index[v.vr]))
                if inputs:
                    element.set("dependencies", inputs)
                    element.set("dependenciesKind", " ".join(["dependent"] *
                                                             len(inputs.split())))


def platform_folder(version: int) -> str:
    """Where the binary for this machine goes in the archive."""
    machine = platform.machine().lower()
    system = platform.system().lower()
    if version == 2:
        bits = "64" if machine in ("x86_64", "amd64", "aarch64", "arm64") else "32"
        return {"linux": f"linux{bits}", "darwin": f"darwin{bits}",
                "windows": f"win{bits}"}.get(system, f"{system}{bits}")
    arch = {"amd64": "x86_64", "arm64": "aarch64"}.get(machine, machine)
    return f"{arch}-{system}"


def build_description(name: str, sources: list[str], version: int) -> bytes:
    """sources/buildDescription.xml: how a tool builds the binary on another platform."""
    root = etree.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = etree.SubElement(root, "BuildConfiguration",
                                     modelIdentifier=_identifier(name, version))
    source_set = etree.SubElement(configuration, "SourceFileSet", language="C99")
    for source in sources:
        etree.SubElement(source_set, "SourceFile", name=source)
    etree.SubElement(configuration, "Library", name="m")
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def package(nlp: Nlp, directory: Path, version: int, library: list[str]) -> Path:
    """<name>.fmu (3.0) or <name>_fmi2.fmu (2.0) in ``directory``, from its compiled wrapper
    library and sources (``library``: the C files of the controller's library). Paths inside
    are relative: the archive loads anywhere."""
    name = nlp.problem.name
    identifier = _identifier(name, version)
    wrapper = f"{name}_fmi{version}.c"
    generated = codegen.generated_stems(name, directory)
    sources = [wrapper, *library]
    headers = [f"{name}.h", f"{name}_config.h"] + [f"{stem}.h" for stem in generated] + \
        sorted(p.name for p in directory.glob("impactc_*.[ch]") if p.is_file())
    archive = directory / archive_name(name, version)
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", model_description(nlp, version))
        zf.write(directory / f"{name}_fmi{version}.so",
                 f"binaries/{platform_folder(version)}/{identifier}.so")
        for source in sources + headers:
            zf.write(directory / source, f"sources/{source}")
        if version == 3:
            zf.writestr("sources/buildDescription.xml", build_description(name, sources, 3))
    return archive


def _stub(ret: str, name: str, *params: str) -> dict[str, Any]:
    return {"ret": ret, "name": name, "params": list(params),
            "unused": [p.split()[-1].strip("*[]") for p in params[1:]]}


_VR = ("const fmi3ValueReference valueReferences[]", "size_t nValueReferences")
# the FMI 3.0 functions this co-simulation FMU does not support, with their signatures:
# each logs and returns fmi3Error (a master finds every symbol the standard names)
FMI3_STUBS = [
    *[_stub("fmi3Status", f"fmi3Get{t}", "fmi3Instance instance", *_VR, f"fmi3{t} values[]",
            "size_t nValues")
      for t in ("Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "Int64", "UInt64",
                "Boolean", "String")],
    *[_stub("fmi3Status", f"fmi3Set{t}", "fmi3Instance instance", *_VR,
            f"const fmi3{t} values[]", "size_t nValues")
      for t in ("Float32", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
                "UInt64", "Boolean", "String")],
    _stub("fmi3Status", "fmi3GetBinary", "fmi3Instance instance", *_VR, "size_t valueSizes[]",
          "fmi3Binary values[]", "size_t nValues"),
    _stub("fmi3Status", "fmi3SetBinary", "fmi3Instance instance", *_VR,
          "const size_t valueSizes[]", "const fmi3Binary values[]", "size_t nValues"),
    _stub("fmi3Status", "fmi3GetClock", "fmi3Instance instance", *_VR, "fmi3Clock values[]"),
    _stub("fmi3Status", "fmi3SetClock", "fmi3Instance instance", *_VR,
          "const fmi3Clock values[]"),
    _stub("fmi3Status", "fmi3GetNumberOfVariableDependencies", "fmi3Instance instance",
          "fmi3ValueReference valueReference", "size_t* nDependencies"),
    _stub("fmi3Status", "fmi3GetVariableDependencies", "fmi3Instance instance",
          "fmi3ValueReference dependent", "size_t elementIndicesOfDependent[]",
          "fmi3ValueReference independents[]", "size_t elementIndicesOfIndependents[]",
          "fmi3DependencyKind dependencyKinds[]", "size_t nDependencies"),
    _stub("fmi3Status", "fmi3GetFMUState", "fmi3Instance instance", "fmi3FMUState* FMUState"),
    _stub("fmi3Status", "fmi3SetFMUState", "fmi3Instance instance", "fmi3FMUState FMUState"),
    _stub("fmi3Status", "fmi3FreeFMUState", "fmi3Instance instance", "fmi3FMUState* FMUState"),
    _stub("fmi3Status", "fmi3SerializedFMUStateSize", "fmi3Instance instance",
          "fmi3FMUState FMUState", "size_t* size"),
    _stub("fmi3Status", "fmi3SerializeFMUState", "fmi3Instance instance",
          "fmi3FMUState FMUState", "fmi3Byte serializedState[]", "size_t size"),
    _stub("fmi3Status", "fmi3DeserializeFMUState", "fmi3Instance instance",
          "const fmi3Byte serializedState[]", "size_t size", "fmi3FMUState* FMUState"),
    *[_stub("fmi3Status", f"fmi3Get{kind}Derivative", "fmi3Instance instance",
            "const fmi3ValueReference unknowns[]", "size_t nUnknowns",
            "const fmi3ValueReference knowns[]", "size_t nKnowns", "const fmi3Float64 seed[]",
            "size_t nSeed", "fmi3Float64 sensitivity[]", "size_t nSensitivity")
      for kind in ("Directional", "Adjoint")],
    _stub("fmi3Status", "fmi3EnterConfigurationMode", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3ExitConfigurationMode", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3GetIntervalDecimal", "fmi3Instance instance", *_VR,
          "fmi3Float64 intervals[]", "fmi3IntervalQualifier qualifiers[]"),
    _stub("fmi3Status", "fmi3GetIntervalFraction", "fmi3Instance instance", *_VR,
          "fmi3UInt64 counters[]", "fmi3UInt64 resolutions[]",
          "fmi3IntervalQualifier qualifiers[]"),
    _stub("fmi3Status", "fmi3GetShiftDecimal", "fmi3Instance instance", *_VR,
          "fmi3Float64 shifts[]"),
    _stub("fmi3Status", "fmi3GetShiftFraction", "fmi3Instance instance", *_VR,
          "fmi3UInt64 counters[]", "fmi3UInt64 resolutions[]"),
    _stub("fmi3Status", "fmi3SetIntervalDecimal", "fmi3Instance instance", *_VR,
          "const fmi3Float64 intervals[]"),
    _stub("fmi3Status", "fmi3SetIntervalFraction", "fmi3Instance instance", *_VR,
          "const fmi3UInt64 counters[]", "const fmi3UInt64 resolutions[]"),
    _stub("fmi3Status", "fmi3SetShiftDecimal", "fmi3Instance instance", *_VR,
          "const fmi3Float64 shifts[]"),
    _stub("fmi3Status", "fmi3SetShiftFraction", "fmi3Instance instance", *_VR,
          "const fmi3UInt64 counters[]", "const fmi3UInt64 resolutions[]"),
    _stub("fmi3Status", "fmi3EvaluateDiscreteStates", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3UpdateDiscreteStates", "fmi3Instance instance",
          "fmi3Boolean* discreteStatesNeedUpdate", "fmi3Boolean* terminateSimulation",
          "fmi3Boolean* nominalsOfContinuousStatesChanged",
          "fmi3Boolean* valuesOfContinuousStatesChanged", "fmi3Boolean* nextEventTimeDefined",
          "fmi3Float64* nextEventTime"),
    _stub("fmi3Status", "fmi3EnterEventMode", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3EnterContinuousTimeMode", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3CompletedIntegratorStep", "fmi3Instance instance",
          "fmi3Boolean noSetFMUStatePriorToCurrentPoint", "fmi3Boolean* enterEventMode",
          "fmi3Boolean* terminateSimulation"),
    _stub("fmi3Status", "fmi3SetTime", "fmi3Instance instance", "fmi3Float64 time"),
    _stub("fmi3Status", "fmi3SetContinuousStates", "fmi3Instance instance",
          "const fmi3Float64 continuousStates[]", "size_t nContinuousStates"),
    _stub("fmi3Status", "fmi3GetContinuousStateDerivatives", "fmi3Instance instance",
          "fmi3Float64 derivatives[]", "size_t nContinuousStates"),
    _stub("fmi3Status", "fmi3GetEventIndicators", "fmi3Instance instance",
          "fmi3Float64 eventIndicators[]", "size_t nEventIndicators"),
    _stub("fmi3Status", "fmi3GetContinuousStates", "fmi3Instance instance",
          "fmi3Float64 continuousStates[]", "size_t nContinuousStates"),
    _stub("fmi3Status", "fmi3GetNominalsOfContinuousStates", "fmi3Instance instance",
          "fmi3Float64 nominals[]", "size_t nContinuousStates"),
    _stub("fmi3Status", "fmi3GetNumberOfEventIndicators", "fmi3Instance instance",
          "size_t* nEventIndicators"),
    _stub("fmi3Status", "fmi3GetNumberOfContinuousStates", "fmi3Instance instance",
          "size_t* nContinuousStates"),
    _stub("fmi3Status", "fmi3EnterStepMode", "fmi3Instance instance"),
    _stub("fmi3Status", "fmi3GetOutputDerivatives", "fmi3Instance instance", *_VR,
          "const fmi3Int32 orders[]", "fmi3Float64 values[]", "size_t nValues"),
    _stub("fmi3Status", "fmi3ActivateModelPartition", "fmi3Instance instance",
          "fmi3ValueReference clockReference", "fmi3Float64 activationTime"),
]

_VR2 = ("const fmi2ValueReference vr[]", "size_t nvr")
FMI2_STUBS = [
    _stub("fmi2Status", "fmi2GetBoolean", "fmi2Component c", *_VR2, "fmi2Boolean value[]"),
    _stub("fmi2Status", "fmi2GetString", "fmi2Component c", *_VR2, "fmi2String value[]"),
    _stub("fmi2Status", "fmi2SetInteger", "fmi2Component c", *_VR2,
          "const fmi2Integer value[]"),
    _stub("fmi2Status", "fmi2SetBoolean", "fmi2Component c", *_VR2,
          "const fmi2Boolean value[]"),
    _stub("fmi2Status", "fmi2SetString", "fmi2Component c", *_VR2, "const fmi2String value[]"),
    _stub("fmi2Status", "fmi2GetFMUstate", "fmi2Component c", "fmi2FMUstate* FMUstate"),
    _stub("fmi2Status", "fmi2SetFMUstate", "fmi2Component c", "fmi2FMUstate FMUstate"),
    _stub("fmi2Status", "fmi2FreeFMUstate", "fmi2Component c", "fmi2FMUstate* FMUstate"),
    _stub("fmi2Status", "fmi2SerializedFMUstateSize", "fmi2Component c",
          "fmi2FMUstate FMUstate", "size_t* size"),
    _stub("fmi2Status", "fmi2SerializeFMUstate", "fmi2Component c", "fmi2FMUstate FMUstate",
          "fmi2Byte serializedState[]", "size_t size"),
    _stub("fmi2Status", "fmi2DeSerializeFMUstate", "fmi2Component c",
          "const fmi2Byte serializedState[]", "size_t size", "fmi2FMUstate* FMUstate"),
    _stub("fmi2Status", "fmi2GetDirectionalDerivative", "fmi2Component c",
          "const fmi2ValueReference vUnknown_ref[]", "size_t nUnknown",
          "const fmi2ValueReference vKnown_ref[]", "size_t nKnown",
          "const fmi2Real dvKnown[]", "fmi2Real dvUnknown[]"),
    _stub("fmi2Status", "fmi2SetRealInputDerivatives", "fmi2Component c", *_VR2,
          "const fmi2Integer order[]", "const fmi2Real value[]"),
    _stub("fmi2Status", "fmi2GetRealOutputDerivatives", "fmi2Component c", *_VR2,
          "const fmi2Integer order[]", "fmi2Real value[]"),
    _stub("fmi2Status", "fmi2CancelStep", "fmi2Component c"),
    *[_stub("fmi2Status", f"fmi2Get{t}Status", "fmi2Component c", "const fmi2StatusKind s",
            f"{c_type}* value") for t, c_type in (("", "fmi2Status"), ("Real", "fmi2Real"),
                                                  ("Integer", "fmi2Integer"),
                                                  ("Boolean", "fmi2Boolean"),
                                                  ("String", "fmi2String"))],
]
