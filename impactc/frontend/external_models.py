"""Model equations from files: a serialized CasADi Function or an FMU (through DaeBuilder).

Native code (an FMU's binary, an External in a serialized Function) is loaded, and so run,
only with the user's consent (native.py); without it the model is built from what can be read
as data, its equations stand-ins that check validates around and nothing transcribes."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import casadi as ca

from impactc.errors import Collector
from impactc.frontend.native import NEVER, POLICY, consented, fmu_variables, native_code
from impactc.frontend.problem import Model, Variable

INPUTS = ("x", "u", "z", "p")
OUTPUTS = ("ode", "alg", "y")


@functools.lru_cache(maxsize=32)
def _load_function(kind: str, path: str, mtime: float) -> tuple[Any, dict[str, list[str]]]:
    if kind == "casadi_serialized":
        return ca.Function.load(path), {}
    dae = ca.DaeBuilder(Path(path).stem, path, {})
    inputs = [name for name, n in (("x", dae.nx()), ("u", dae.nu()), ("p", dae.np()))
              if n > 0]
    outputs = ["ode"] + (["y"] if dae.ny() > 0 else [])
    function = dae.create("fmu_model", inputs, outputs, {"uses_directional_derivatives": False})
    names = {"x": dae.x(), "u": dae.u(), "p": dae.p(), "y": dae.y()}
    return function, names


def load_external(external: dict, directory: Path) -> tuple[Any, dict[str, list[str]]]:
    """The Function (and for an FMU, its variable names); raises RuntimeError if unreadable."""
    path = str((directory / external["file_name"]).resolve())
    if not Path(path).is_file():
        raise RuntimeError(f"file not found: {external['file_name']}")
    return _load_function(external["type"], path, Path(path).stat().st_mtime)


def symbolic_type(external: dict | None, directory: Path) -> Any:
    """SX where the equations can be expanded, MX for an FMU, native code or an MX-only
    Function (found without loading native code)."""
    if not external:
        return ca.SX
    if external["type"] == "fmu":
        return ca.MX
    try:
        if native_code(external["type"], (directory / external["file_name"]).resolve()):
            return ca.MX
        function, _ = load_external(external, directory)
    except (OSError, RuntimeError):
        return ca.SX
    return ca.SX if function.is_a("SXFunction") else ca.MX


def _native(external: dict, where: Any, errors: Collector) -> str | None:
    """What native code the model file holds ('' if none); None where it is unreadable (an
    error then says why)."""
    path = (where.directory / external["file_name"]).resolve()
    try:
        return native_code(external["type"], path) if path.is_file() else ""
    except OSError as err:
        errors.error(where.pos("equations", "external", "file_name"),
                     f"cannot read the model equations: {err.strerror or err}")
        return None


def build_external(external: dict, where: Any, common: dict, parameters: Mapping[str, Any],
                   outputs: tuple, errors: Collector) -> Any:
    path = ("equations", "external", "file_name")
    native = _native(external, where, errors)
    if native is None:
        return None
    if native and not consented(external):
        return _unloaded(external, where, common, outputs, native, errors)
    if native:
        errors.warning(where.pos(*path), f"running native code: {native} (asked for with "
                       "native: true or --native)")
    try:
        function, fmu_names = load_external(external, where.directory)
    except RuntimeError as err:
        errors.error(where.pos(*path), f"cannot load the model equations: {_short(err)}")
        return None
    p = ca.vertcat(*[ca.vec(parameters[mp.name]) for mp in common["parameters"]]) \
        if common["parameters"] else common["symbolic"](0, 1)
    stacked = {"x": common["x"], "u": common["u"], "z": common["z"], "p": p}
    if fmu_names:
        problem = _check_fmu_names(fmu_names, common, outputs)
        if problem:
            errors.error(where.pos(*path), problem)
            return None
    arguments = {}
    for name in function.name_in():
        if name not in INPUTS:
            errors.error(where.pos(*path), f"the Function's input '{name}' is not one of "
                         f"{', '.join(INPUTS)}")
            return None
        expected = stacked[name].shape
        if function.size_in(name) != expected:
            errors.error(where.pos(*path), f"the Function's input '{name}' is "
                         f"{function.size_in(name)}, but the model says {expected}")
            return None
        arguments[name] = stacked[name]
    results = function.call(arguments)
    unknown = [k for k in results if k not in OUTPUTS]
    if unknown or "ode" not in results:
        errors.error(where.pos(*path), f"the Function needs an output 'ode' (and optionally "
                     f"'alg', 'y'); it has {', '.join(function.name_out())}")
        return None
    nz = common["z"].shape[0]
    alg = results.get("alg", common["z"] * 0)
    if alg.shape[0] != nz or results["ode"].shape[0] != common["x"].shape[0]:
        errors.error(where.pos(*path), "the Function's 'ode'/'alg' outputs do not match the "
                     "number of differential/algebraic states")
        return None
    y = results.get("y")
    output_vars = outputs or tuple(Variable(f"y{i}") for i in range(y.shape[0] if y is not None
                                                                    else 0))
    if y is not None and y.shape[0] != len(output_vars):
        errors.error(where.pos(*path), f"the Function has {y.shape[0]} outputs y, the model "
                     f"declares {len(output_vars)}")
        return None
    output_exprs = {v.name: y[i] for i, v in enumerate(output_vars)} if y is not None else {}
    return Model(outputs=output_vars, ode=results["ode"], alg=alg, output_exprs=output_exprs,
                 external=external["type"], external_file=external["file_name"], **common)


def _unloaded(external: dict, where: Any, common: dict, outputs: tuple, native: str,
              errors: Collector) -> Any:
    """The model around native code that may not run: from what reads as data (an FMU's
    modelDescription.xml), with stand-in equations; in a solve, an error saying how to ask."""
    path = ("equations", "external", "file_name")
    if POLICY.get() != NEVER:
        errors.error(where.pos(*path), f"the model's equations are native code ({native}): "
                     "impactc runs it only when asked, with 'native: true' in the model's "
                     "equations.external or --native on the command line")
        return None
    if external["type"] == "fmu":
        try:
            found = fmu_variables((where.directory / external["file_name"]).resolve())
        except ValueError as err:
            errors.error(where.pos(*path), f"cannot read the FMU: {err}")
            return None
        problem = _check_fmu_names({"x": found.x, "u": found.u, "p": found.p, "y": found.y},
                                   common, outputs)
        if problem:
            errors.error(where.pos(*path), problem)
            return None
        outputs = outputs or tuple(Variable(name) for name in found.y)
    errors.warning(where.pos(*path), f"the model's equations are native code ({native}): "
                   "check does not run them (solve, build and simulate do, with 'native: "
                   "true' in equations.external or --native)")
    symbolic = common["symbolic"]
    stand_in = {"ode": symbolic.zeros(len(common["states"])),
                "alg": symbolic.zeros(len(common["algebraic"]))}
    return Model(outputs=tuple(outputs), ode=stand_in["ode"], alg=stand_in["alg"],
                 output_exprs={v.name: symbolic.zeros(1) for v in outputs},
                 external=external["type"], external_file=external["file_name"],
                 unloaded=native, **common)


def _check_fmu_names(names: Mapping[str, Any], common: dict, outputs: tuple) -> str:
    declared = {"x": [v.name for v in common["states"]], "u": [v.name for v in common["controls"]],
                "p": [p.name for p in common["parameters"]]}
    for key, label in (("x", "differential_states"), ("u", "controls"), ("p", "parameters")):
        if list(names[key]) != declared[key]:
            return (f"the FMU's {label} are [{', '.join(names[key])}] but the model declares "
                    f"[{', '.join(declared[key])}] (same names, same order)")
    if outputs and [v.name for v in outputs] != list(names["y"]):
        return (f"the FMU's outputs are [{', '.join(names['y'])}] but the model declares "
                f"[{', '.join(v.name for v in outputs)}]")
    return ""


def _short(err: Exception) -> str:
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return lines[-1] if lines else type(err).__name__
