"""The plants a closed loop runs against: the problem's model over one sample time (RK4 with
many steps, collocation for a DAE, or SUNDIALS' cvodes and idas for stiff models), another
model file, or the transcription's own integrator (what the exported C API simulates)."""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import Collector, ProblemError, UsageError
from impactc.frontend.external_models import symbolic_type
from impactc.frontend.model import build_model, time_names
from impactc.frontend.schema import check_against_schema
from impactc.frontend.source import ModelSource, load_source
from impactc.transcription.integrators import collocation
from impactc.transcription.nlp import Nlp
from impactc.transcription.point_functions import make_stage

PLANT_SUBSTEPS = 20


# a plant: (x, u, p, T) -> the state one sample time later (T: the controller's horizon)
Plant = Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]


# how the plant is integrated over a sample: fixed-step RK4 (or Radau collocation for a DAE),
# or SUNDIALS through CasADi, adaptive and implicit, for stiff models
PLANT_INTEGRATORS = ("rk4", "cvodes", "idas")


def model_plant(nlp: Nlp, sample_time: float, substeps: int = PLANT_SUBSTEPS,
                integrator: str = "rk4") -> Plant:
    """The problem's model over one sample: by RK4 (collocation for a DAE) with many steps, or
    by SUNDIALS' cvodes (an ODE) or idas (a DAE too)."""
    problem = nlp.problem
    model = problem.model
    if integrator != "rk4" and not model.discrete:
        return _sundials_plant(nlp, sample_time, integrator)
    if model.nz:
        return _dae_plant(nlp, sample_time, substeps)
    ps = [ca.vec(p.symbol) for p in problem.parameters]
    f = ca.Function("f", [model.x, model.u, ca.vertcat(model.symbolic(0, 1), *ps),
                          problem.t, problem.T], [model.ode])
    if model.discrete:  # its equations are the plant: one step per sample time T/N
        return _discrete_plant(f, nlp.problem.nominal_T, nlp.stage_index[:, 0])
    return _rk4_plant(f, sample_time, substeps, nlp)


def _discrete_plant(f: ca.Function, T: float, stage0: np.ndarray) -> Plant:
    def plant(xv: np.ndarray, uv: np.ndarray, p: np.ndarray, _: float) -> np.ndarray:
        ps = p[stage0] if stage0.size else np.zeros(0)
        return np.array(f(xv, uv, ps, 0.0, T)).ravel()
    return plant


def _rk4(f: ca.Function, dt: float, substeps: int, T: float) -> ca.Function:
    """(x, u, ps) -> x after dt, by RK4 with ``substeps`` steps on f(x, u, ps, t, T)."""
    x, u = ca.MX.sym("x", f.size1_in(0)), ca.MX.sym("u", f.size1_in(1))
    ps = ca.MX.sym("ps", f.size1_in(2))
    h, xk = dt / substeps, x
    for i in range(substeps):
        t = i * h
        k1 = f(xk, u, ps, t, T)
        k2 = f(xk + h / 2 * k1, u, ps, t + h / 2, T)
        k3 = f(xk + h / 2 * k2, u, ps, t + h / 2, T)
        k4 = f(xk + h * k3, u, ps, t + h, T)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant", [x, u, ps], [xk])


def _rk4_plant(f: ca.Function, dt: float, substeps: int, nlp: Nlp) -> Plant:
    step = _rk4(f, dt, substeps, nlp.problem.nominal_T)
    stage0 = nlp.stage_index[:, 0]

    def plant(xv: np.ndarray, uv: np.ndarray, p: np.ndarray, T: float) -> np.ndarray:
        return np.array(step(xv, uv, p[stage0] if stage0.size else np.zeros(0))).ravel()
    return plant


def _sundials_plant(nlp: Nlp, dt: float, method: str) -> Plant:
    """cvodes or idas over one sample (absolute and relative tolerances 1e-10, 1e-8)."""
    problem, model = nlp.problem, nlp.problem.model
    if method == "cvodes" and model.nz:
        raise UsageError("--plant-integrator cvodes integrates ODEs; the model has algebraic "
                         "states: use idas")
    ps = ca.vertcat(model.symbolic(0, 1), *[ca.vec(p.symbol) for p in problem.parameters])
    T = ca.DM(problem.nominal_T)
    dae = {"x": model.x, "p": ca.vertcat(model.u, ps), "t": problem.t,
           "ode": ca.substitute(model.ode, problem.T, T)}
    if model.nz:
        dae.update(z=model.z, alg=ca.substitute(model.alg, problem.T, T))
    step = _sundials(method, dae, dt)
    stage0 = nlp.stage_index[:, 0]
    z0 = nlp.guess_Z[:, 0] if model.nz else np.zeros(0)

    def plant(x: np.ndarray, u: np.ndarray, p: np.ndarray, T: float) -> np.ndarray:
        return step(x, u, p[stage0] if stage0.size else np.zeros(0), z0)
    return plant


def _sundials(method: str, dae: dict, dt: float) -> Callable[..., np.ndarray]:
    """(x, u, ps, z0) -> x one sample later, by SUNDIALS; a failure is a PlantFailure."""
    integrator = ca.integrator("plant", method, dae, 0.0, dt,
                               {"abstol": 1e-10, "reltol": 1e-8})

    def step(x: np.ndarray, u: np.ndarray, ps: np.ndarray, z0: np.ndarray) -> np.ndarray:
        try:
            out = integrator(x0=x, p=np.concatenate([np.ravel(u), ps]), z0=z0)
        except RuntimeError as err:
            raise PlantFailure(f"{method} failed: {str(err).splitlines()[-1]}") from None
        return np.array(out["xf"]).ravel()
    return step


class PlantFailure(Exception):
    """The plant's integration failed or left the finite numbers."""


def _dae_plant(nlp: Nlp, dt: float, substeps: int = PLANT_SUBSTEPS) -> Plant:
    integrator = collocation(make_stage(nlp.problem), 1, substeps, 3, "radau")
    stage0 = nlp.stage_index[:, 0]
    z0 = np.zeros(nlp.problem.model.nz)

    def plant(x: np.ndarray, u: np.ndarray, p: np.ndarray, T: float) -> np.ndarray:
        xf, _, _ = integrator(x, u, z0, p[stage0], 0.0, dt)
        return np.array(xf).ravel()
    return plant


def file_plant(path: str, nlp: Nlp, sample_time: float, integrator: str | None = None,
               substeps: int | None = None) -> Plant:
    """Another model file as plant: same differential states and controls, its own equations
    (constants and default parameters), integrated as its `simulation` key says unless the
    caller (the command line) says otherwise."""
    source = load_source(path)
    errors = check_against_schema(source, source.data, definition="model")
    if errors:
        raise ProblemError(errors)
    simulation = source.data.get("simulation") or {}
    integrator = integrator or simulation.get("integrator", "rk4")
    substeps = substeps or simulation.get("steps", PLANT_SUBSTEPS)
    collector = Collector()
    where = ModelSource(source, ())
    symbolic = symbolic_type((source.data.get("equations") or {}).get("external"),
                             where.directory)
    params = {p["name"]: symbolic.sym(p["name"], int(np.size(p["value"])))
              for p in source.data.get("parameters") or []}
    t, T = symbolic.sym("t"), symbolic.sym("T")
    model = build_model(source.data, where, params, time_names(t, T, nlp.problem.method.N),
                        collector)
    collector.raise_if_errors()
    assert model is not None
    ours = nlp.problem.model
    if [v.name for v in model.states] != [v.name for v in ours.states] or \
            [v.name for v in model.controls] != [v.name for v in ours.controls]:
        raise ProblemError([Diagnostic(Position(path, 1, 1), "the plant model must have the "
                                       "problem's differential states and controls, in order")])
    values = [np.ravel(np.asarray(p["value"], dtype=float))
              for p in source.data.get("parameters") or []]
    default = np.concatenate(values) if values else np.zeros(0)
    f = ca.Function("f", [model.x, model.u, ca.vertcat(symbolic(0, 1), *params.values()), t, T],
                    [model.ode])
    if model.discrete:
        return lambda xv, uv, p, T: np.array(f(xv, uv, default, 0.0, T)).ravel()
    if integrator != "rk4":  # an ODE plant file (its algebraic states are not supported)
        dae = {"x": model.x, "p": ca.vertcat(model.u, *params.values()), "t": t,
               "ode": ca.substitute(model.ode, T, ca.DM(0.0))}
        sundials = _sundials("cvodes" if integrator == "idas" else integrator, dae,
                             sample_time)
        return lambda xv, uv, p, _: sundials(xv, uv, default, np.zeros(0))
    step = _rk4(f, sample_time, substeps, 0.0)
    return lambda xv, uv, p, T: np.array(step(xv, uv, default)).ravel()


def transcription_plant(nlp: Nlp) -> Plant:
    """The model over one sample time T/N by the transcription's own integrator: what the
    exported C API's simulate computes (T is the solution's horizon when it is free)."""
    stage0 = nlp.stage_index[:, 0]
    z0 = nlp.guess_Z[:, 0]

    def plant(x: np.ndarray, u: np.ndarray, p: np.ndarray, T: float) -> np.ndarray:
        ps0 = p[stage0] if stage0.size else np.zeros(0)
        xf, _, _ = nlp.simulator(x, u, z0, ps0, 0.0, T)
        return np.array(xf).ravel()
    return plant
