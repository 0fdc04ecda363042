"""`impactc simulate`: the problem's MPC in closed loop against a plant.

The plant is the problem's own model (or another model file with the same states and controls)
integrated accurately (RK4 with many steps per sample); the controller is CasADi in Python or
an exported folder's Python bindings. Parameters follow a schedule; an input disturbance can be
added to the plant's input.
"""

from __future__ import annotations

import importlib.util
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from impactc.closed_loop import Controller
from impactc.diagnostics import Diagnostic, Position, ProblemError
from impactc.model import ModelSource, build_model
from impactc.nlp import Nlp
from impactc.schema import check_against_schema
from impactc.source import load_source

PLANT_SUBSTEPS = 20


@dataclass(frozen=True)
class Event:
    t: float
    values: dict[str, Any]


@dataclass
class SimulationResult:
    t: np.ndarray  # steps + 1 sample instants
    X: np.ndarray  # nx x (steps + 1)
    U: np.ndarray  # nu x steps
    references: dict[str, np.ndarray]  # scheduled parameter -> (steps, size)
    solve_times: list[float] = field(default_factory=list)
    failed_steps: list[int] = field(default_factory=list)

    def summary(self) -> str:
        times = np.array(self.solve_times) * 1e3
        return (f"{len(self.solve_times)} steps of {self.t[1] - self.t[0]:.6g} s: solve time "
                f"median {statistics.median(times):.3f} ms, max {times.max():.3f} ms; "
                f"failed steps: {len(self.failed_steps)}"
                + (f" (first at step {self.failed_steps[0]})" if self.failed_steps else ""))


def load_schedule(path: str) -> list[Event]:
    """schedule: [{t: 1.0, set: {x_s: [-3, 0]}}, ...], from that time on."""
    source = load_source(path)
    data = source.data
    events = data.get("schedule") if isinstance(data, dict) else None
    if not isinstance(events, list):
        raise ProblemError([Diagnostic(source.pos(()), "a schedule file holds 'schedule: "
                                       "[{t: time, set: {parameter: value}}, ...]'")])
    problems, result = [], []
    for i, event in enumerate(events):
        if not (isinstance(event, dict) and isinstance(event.get("t"), (int, float))
                and isinstance(event.get("set"), dict)):
            problems.append(Diagnostic(source.pos(("schedule", i)),
                                       "each event is {t: time, set: {parameter: value}}"))
            continue
        result.append(Event(float(event["t"]), dict(event["set"])))
    if problems:
        raise ProblemError(problems)
    return sorted(result, key=lambda e: e.t)


def model_plant(nlp: Nlp, sample_time: float,
                substeps: int = PLANT_SUBSTEPS) -> Callable[[np.ndarray, np.ndarray, np.ndarray],
                                                            np.ndarray]:
    """The problem's model over one sample, by RK4 with many steps: (x, u, p) -> x_next."""
    problem = nlp.problem
    model = problem.model
    if model.nz:
        return _dae_plant(nlp, sample_time)
    ps = [ca.vec(p.symbol) for p in problem.parameters]
    f = ca.Function("f", [model.x, model.u, ca.vertcat(model.symbolic(0, 1), *ps),
                          problem.t, problem.T], [model.ode])
    return _rk4_plant(f, sample_time, substeps, nlp, model.nx, model.nu)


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


def _rk4_plant(f: ca.Function, dt: float, substeps: int, nlp: Nlp, nx: int, nu: int):
    step = _rk4(f, dt, substeps, _horizon_value(nlp))
    stage0 = nlp.stage_index[:, 0]

    def plant(xv: np.ndarray, uv: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.array(step(xv, uv, p[stage0] if stage0.size else np.zeros(0))).ravel()
    return plant


def _dae_plant(nlp: Nlp, dt: float):
    from impactc.transcription.integrators import collocation
    from impactc.transcription.stages import make_stage
    integrator = collocation(make_stage(nlp.problem), 1, PLANT_SUBSTEPS, 3, "radau")
    stage0 = nlp.stage_index[:, 0]
    z0 = np.zeros(nlp.problem.model.nz)

    def plant(x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        xf, _, _ = integrator(x, u, z0, p[stage0], 0.0, dt)
        return np.array(xf).ravel()
    return plant


def file_plant(path: str, nlp: Nlp, sample_time: float):
    """Another model file as plant: same differential states and controls, its own equations
    (constants and default parameters)."""
    source = load_source(path)
    errors = check_against_schema(source, source.data, definition="model")
    if errors:
        raise ProblemError(errors)
    from impactc.diagnostics import Collector
    from impactc.external_models import symbolic_type
    collector = Collector()
    where = ModelSource(source, ())
    symbolic = symbolic_type((source.data.get("equations") or {}).get("external"),
                             where.directory)
    params = {p["name"]: symbolic.sym(p["name"], int(np.size(p["value"])))
              for p in source.data.get("parameters") or []}
    t, T = symbolic.sym("t"), symbolic.sym("T")
    model = build_model(source.data, where, params, {"t": t, "T": T}, collector)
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
    step = _rk4(f, sample_time, PLANT_SUBSTEPS, 0.0)
    return lambda xv, uv, p: np.array(step(xv, uv, default)).ravel()


def _horizon_value(nlp: Nlp) -> float:
    h = nlp.problem.horizon
    if h.kind == "fixed":
        return h.value
    if h.kind == "parameter":
        return float(nlp.problem.parameter(h.parameter).values[0, 0])
    return h.guess


def sample_time(nlp: Nlp) -> float:
    return _horizon_value(nlp) / nlp.N


class CasadiController:
    """The MPC through impactc's Python solve."""

    def __init__(self, nlp: Nlp, p: np.ndarray):
        self.nlp = nlp
        self.inner = Controller(nlp, p)

    def set_parameter(self, name: str, value: Any) -> None:
        index = self.nlp.p_index[name]
        array = np.asarray(value, dtype=float).reshape(-1, order="F")
        self.inner.p[index] = array.reshape(index.shape) if array.size == index.size else \
            np.tile(array, (index.shape[0], 1))

    def step(self, x: np.ndarray) -> tuple[np.ndarray, bool, float]:
        self.inner.set_x_current(x)
        result = self.inner.solve()
        return result.U[:, 0], result.success, result.t_wall


class CompiledController:
    """The MPC through an exported folder's Python bindings."""

    def __init__(self, directory: Path, nlp: Nlp, p: np.ndarray):
        name = nlp.problem.name
        module_path = directory / f"{name}.py"
        if not module_path.is_file():
            raise ProblemError([Diagnostic(Position(str(directory), 1, 1),
                                           f"no Python bindings {name}.py in this folder "
                                           "(impactc build writes them)")])
        spec = importlib.util.spec_from_file_location(f"impactc_compiled_{name}", module_path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        class_name = "".join(part[:1].upper() + part[1:] for part in name.split("_") if part)
        self.m = getattr(module, class_name)()
        self.m.set("p", p)

    def set_parameter(self, name: str, value: Any) -> None:
        self.m.set(name, np.asarray(value, dtype=float))

    def step(self, x: np.ndarray) -> tuple[np.ndarray, bool, float]:
        self.m.set("x_current", x)
        status = self.m.solve()
        return self.m.get("u_opt", stage=0), status == 0, self.m.stats["solve_time"]


def simulate(nlp: Nlp, steps: int, controller: Any, plant: Callable, p: np.ndarray,
             schedule: list[Event] | None = None, disturbance: tuple[np.ndarray, float] | None
             = None, x0: np.ndarray | None = None,
             progress: Callable[[int], None] | None = None) -> SimulationResult:
    problem = nlp.problem
    dt = sample_time(nlp)
    x = np.asarray(x0 if x0 is not None else
                   problem.parameter(problem.x_current).values[0], dtype=float)
    p = p.copy()
    schedule = schedule or []
    scheduled = sorted({name for e in schedule for name in e.values})
    current = {name: np.asarray(problem.parameter(name).values[0]) for name in scheduled}
    X, U, refs = [x], [], {name: [] for name in scheduled}
    result = SimulationResult(np.arange(steps + 1) * dt, np.zeros(0), np.zeros(0), {})
    pending = list(schedule)
    for k in range(steps):
        t = k * dt
        while pending and pending[0].t <= t + 1e-12:
            for name, value in pending.pop(0).values.items():
                controller.set_parameter(name, value)
                current[name] = np.asarray(value, dtype=float)
                p[nlp.p_index[name][0]] = current[name].reshape(-1, order="F")
        u, ok, solve_time = controller.step(x)
        result.solve_times.append(solve_time)
        if not ok:
            result.failed_steps.append(k)
        applied = np.array(u, dtype=float)
        if disturbance is not None and t >= disturbance[1] - 1e-12:
            applied = applied + disturbance[0]
        x = plant(x, applied, p)
        X.append(x)
        U.append(np.array(u, dtype=float))
        for name in scheduled:
            refs[name].append(np.ravel(current[name]))
        if progress:
            progress(1)
    result.X, result.U = np.array(X).T, np.array(U).T
    result.references = {name: np.array(v) for name, v in refs.items()}
    return result


def write_csv(nlp: Nlp, result: SimulationResult, path: str) -> None:
    model = nlp.problem.model
    header = ["t"] + [v.name for v in model.states] + [v.name for v in model.controls]
    for name, values in result.references.items():
        header += [f"{name}[{i}]" for i in range(values.shape[1])]
    rows = []
    for k in range(result.U.shape[1]):
        row = [result.t[k], *result.X[:, k], *result.U[:, k]]
        for values in result.references.values():
            row += list(values[k])
        rows.append(",".join(f"{v:.12g}" for v in row))
    Path(path).write_text(",".join(header) + "\n" + "\n".join(rows) + "\n")


def plot_simulation(nlp: Nlp, result: SimulationResult, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from impactc.plot import axis_label, save
    model = nlp.problem.model
    panels = len(model.states) + len(model.controls)
    fig, axes = plt.subplots(panels, 1, sharex=True, figsize=(8, 1.9 * panels + 0.6),
                             squeeze=False)
    t = result.t
    for i, v in enumerate(model.states):
        ax = axes[i, 0]
        ax.plot(t, result.X[i], label=v.name)
        for name, values in result.references.items():
            if values.shape[1] == model.nx:
                ax.step(t[:-1], values[:, i], where="post", linestyle="--", label=f"{name}[{i}]")
        ax.set_ylabel(axis_label(v))
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    for j, v in enumerate(model.controls):
        ax = axes[len(model.states) + j, 0]
        ax.step(t[:-1], result.U[j], where="post", color="tab:orange")
        ax.set_ylabel(axis_label(v))
        ax.grid(True, alpha=0.3)
    save(fig, axes, f"{nlp.problem.name}: closed loop", path)
