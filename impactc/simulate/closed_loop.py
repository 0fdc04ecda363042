"""Closed loops: the problem's MPC against a plant, for `impactc simulate` and the tests.

The controller is impactc's Python solve (with the exported C API's start semantics: the first
solve starts fresh, every later one hot-starts from the previous solution and its multipliers)
or an exported folder's Python bindings. The plant is the problem's own model integrated
accurately (RK4 with many steps per sample), another model file with the same states and
controls, or the transcription's own integrator over T/N (what the C API's simulate does).
Parameters follow a schedule; an input disturbance can be added to the plant's input.
"""

from __future__ import annotations

import json
import math
import statistics
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic, Position, did_you_mean
from impactc.errors import ProblemError, SolverFailure, UsageError
from impactc.frontend.problem import U_PREV
from impactc.frontend.source import load_source
from impactc.registries import SOLVERS
from impactc.simulate.plants import (
    Plant,
    PlantFailure,
    transcription_plant,
)
from impactc.solve.solver import Solver, SolveResult
from impactc.transcription.nlp import Nlp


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


def load_schedule(path: str, problem: Any) -> list[Event]:
    """schedule: [{t: 1.0, set: {x_s: [-3, 0]}}, ...], from that time on; every name a
    parameter of the problem, every value finite and of its shape."""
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
        if not math.isfinite(event["t"]):
            problems.append(Diagnostic(source.pos(("schedule", i, "t")),
                                       "the time of an event must be finite"))
            continue
        for name, value in event["set"].items():
            where = ("schedule", i, "set", name)
            problem_text = _scheduled_value_problem(problem, name, value)
            if problem_text:
                problems.append(Diagnostic(source.key_pos(where) if "unknown" in problem_text
                                           else source.pos(where), problem_text))
        result.append(Event(float(event["t"]), dict(event["set"])))
    if problems:
        raise ProblemError(problems)
    return sorted(result, key=lambda e: e.t)


def _scheduled_value_problem(problem: Any, name: str, value: Any) -> str | None:
    known = [p.name for p in problem.parameters]
    if name not in known:
        return f"unknown parameter '{name}'{did_you_mean(name, known)}; parameters: " \
               f"{', '.join(known) or 'none'}"
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return f"the value of '{name}' must be a number or a list of numbers"
    size = int(np.prod(problem.parameter(name).shape))
    if array.size != size:
        return f"'{name}' takes {size} number{'s' if size > 1 else ''}, got {array.size}"
    if not np.all(np.isfinite(array)):
        return f"the value of '{name}' must be finite"
    return None


class CasadiController:
    """The MPC through impactc's Python solve, started as the exported C API starts it: fresh
    the first time, then hot from the last solution, and after a failed solve from the last
    solution that succeeded (fresh again if none did)."""

    def __init__(self, nlp: Nlp, p: np.ndarray | None = None):
        if not nlp.problem.x_current:
            raise ValueError(f"problem '{nlp.problem.name}' has no x_current parameter")
        self.nlp = nlp
        self.solver = Solver(nlp)
        self.p = nlp.p_default.copy() if p is None else np.array(p, dtype=float)
        self.last: SolveResult | None = None
        self.good: SolveResult | None = None

    def set_parameter(self, name: str, value: Any) -> None:
        self.nlp.set_parameter(self.p, name, value)

    def reset(self, p: np.ndarray) -> None:
        """As new, with these parameters: the next solve starts fresh."""
        self.p, self.last, self.good = np.array(p, dtype=float), None, None

    def solve(self, x: np.ndarray) -> SolveResult:
        self.set_parameter(self.nlp.problem.x_current, x)
        compiled = SOLVERS[self.nlp.problem.solver.name].backend == "compiled"
        base = self.last if self.last is not None and self.last.success else self.good
        if compiled and self.last is not None:  # the C controller keeps its own starts
            result = self.solver.solve(self.p, hot=True)
        elif base is None:
            result = self.solver.solve(self.p)
        else:
            lam = (base.lam_w, base.lam_g) if base.lam_w is not None else None
            result = self.solver.solve(self.p, w0=base.w, lam=lam)
        self.last = result
        if result.success:
            self.good = result
        return result

    def step(self, x: np.ndarray) -> tuple[np.ndarray, bool, float]:
        result = self.solve(x)
        return result.U[:, 0], result.success, result.t_wall

    @property
    def horizon(self) -> float:
        return self.last.T if self.last is not None else self.nlp.problem.nominal_T


def _check_built_from(directory: Path, nlp: Nlp) -> None:
    """The folder must be this problem's build: the same file (its hash) and the same sizes,
    or the controller would run another problem's C against this one's parameters."""
    try:
        manifest = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError):
        raise UsageError(f"--compiled: {directory} has no readable manifest.json; it was not "
                         "written by impactc build") from None
    dims = manifest.get("dimensions", {})
    ours = {"N": nlp.N, "nx": nlp.problem.model.nx, "nu": nlp.problem.model.nu}
    if manifest.get("source_sha256") != nlp.problem.source_hash or \
            any(dims.get(k) != v for k, v in ours.items()):
        raise UsageError(f"--compiled: {directory} was built from another problem, or from "
                         "another version of this one (its manifest's hash or sizes differ); "
                         "rebuild it with impactc build")


class CompiledController:
    """The MPC through an exported folder's Python bindings."""

    def __init__(self, directory: Path, nlp: Nlp, p: np.ndarray):
        name = nlp.problem.name
        module_path = directory / f"{name}.py"
        if not module_path.is_file():
            raise ProblemError([Diagnostic(Position(str(directory), 1, 1),
                                           f"no Python bindings {name}.py in this folder "
                                           "(impactc build writes them)")])
        _check_built_from(directory, nlp)
        from impactc.solve.compiled import load_controller
        self.m = load_controller(directory, name)
        self.m.set("p", p)

    def set_parameter(self, name: str, value: Any) -> None:
        self.m.set(name, np.asarray(value, dtype=float))

    def reset(self, p: np.ndarray) -> None:
        """As new, with these parameters: the next solve starts from the file's guess."""
        self.m.freshstart()
        self.m.set("p", p)

    def step(self, x: np.ndarray) -> tuple[np.ndarray, bool, float]:
        self.m.set("x_current", x)
        status = self.m.solve()
        return self.m.get("u_opt", stage=0), status == 0, self.m.stats["solve_time"]

    @property
    def horizon(self) -> float:
        return float(self.m.get("T")[0])


def simulate(nlp: Nlp, steps: int, controller: Any, plant: Plant, p: np.ndarray,
             schedule: list[Event] | None = None, disturbance: tuple[np.ndarray, float] | None
             = None, x0: np.ndarray | None = None,
             progress: Callable[[int], None] | None = None,
             measure: Callable[[np.ndarray], np.ndarray] | None = None) -> SimulationResult:
    """The closed loop: at each sample the controller gets the state (``measure``d: with a
    measurement's noise), its first control goes to the plant."""
    problem = nlp.problem
    dt = problem.sample_time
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
                nlp.set_parameter(p, name, current[name])
        u, ok, solve_time = controller.step(measure(x) if measure else x)
        result.solve_times.append(solve_time)
        if not ok:
            result.failed_steps.append(k)
        applied = np.array(u, dtype=float)
        if disturbance is not None and t >= disturbance[1] - 1e-12:
            applied = applied + disturbance[0]
        try:
            x = plant(x, applied, p, controller.horizon)
        except PlantFailure as failure:
            raise SolverFailure(f"the plant, at step {k} (t = {t:.6g} s): {failure}") from None
        if not np.all(np.isfinite(x)):
            raise SolverFailure(f"the plant's state is not finite after step {k} (t = "
                                f"{t + dt:.6g} s): a stiff model needs an implicit integrator "
                                "(--plant-integrator cvodes, or idas for a DAE) or more "
                                "--plant-steps")
        if problem.previous is not None:  # previous(u) at the next solve: what was applied
            controller.set_parameter(U_PREV, np.array(u, dtype=float))
        X.append(x)
        U.append(np.array(u, dtype=float))
        for name in scheduled:
            refs[name].append(np.ravel(current[name]))
        if progress:
            progress(1)
    result.X, result.U = np.array(X).T, np.array(U).T
    result.references = {name: np.array(v) for name, v in refs.items()}
    return result


def closed_loop(nlp: Nlp, x0: Any, steps: int, p: np.ndarray | None = None) -> SimulationResult:
    """The Python MPC against the transcription's integrator: the loop the exported C API's
    hello world runs, for comparing C with Python."""
    p = nlp.p_default.copy() if p is None else p
    return simulate(nlp, steps, CasadiController(nlp, p), transcription_plant(nlp), p, x0=x0)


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


def tracked_references(problem: Any) -> list[Any]:
    """The parameters the objective tracks the states to: of the states' size, not the
    measured state, and every objective term they are in depends on x and them only through
    x - reference (shifting both by the same amount changes nothing: checked numerically)."""
    x = problem.model.x
    found = []
    for p in problem.parameters:
        if p.shape != (problem.model.nx, 1) or p.name == problem.x_current:
            continue
        terms = [t.expr for t in problem.objective if ca.depends_on(t.expr, p.symbol)]
        if terms and all(_depends_through_difference(e, x, p.symbol) for e in terms):
            found.append(p)
    return found


def _depends_through_difference(expr: Any, x: Any, reference: Any) -> bool:
    if not ca.depends_on(expr, x):
        return False
    symbols = ca.symvar(expr)
    shift = ca.Function("shift", symbols, [ca.jacobian(expr, x) + ca.jacobian(expr, reference)])
    scale = ca.Function("scale", symbols, [ca.jacobian(expr, x)])
    rng = np.random.default_rng(0)
    for _ in range(3):  # positive values: a weight under sqrt() must stay real
        point = [rng.uniform(0.5, 1.5, s.shape) for s in symbols]
        if np.max(np.abs(shift(*point).full())) > \
                1e-9 * (1 + np.max(np.abs(scale(*point).full()))):
            return False
    return True


def plot_simulation(nlp: Nlp, result: SimulationResult, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from impactc.solve.plot import axis_label, save
    model = nlp.problem.model
    panels = len(model.states) + len(model.controls)
    fig, axes = plt.subplots(panels, 1, sharex=True, figsize=(8, 1.9 * panels + 0.6),
                             squeeze=False)
    t = result.t
    constant = [p for p in tracked_references(nlp.problem) if p.name not in result.references]
    for i, v in enumerate(model.states):
        ax = axes[i, 0]
        ax.plot(t, result.X[i], label=v.name)
        for name, values in result.references.items():
            if values.shape[1] == model.nx:
                ax.step(t[:-1], values[:, i], where="post", linestyle="--", label=f"{name}[{i}]")
        for p in constant:
            ax.axhline(float(np.ravel(p.values[0])[i]), linestyle="--", color="tab:gray",
                       label=f"{p.name}[{i}]")
        ax.set_ylabel(axis_label(v))
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    for j, v in enumerate(model.controls):
        ax = axes[len(model.states) + j, 0]
        ax.step(t[:-1], result.U[j], where="post", color="tab:orange")
        ax.set_ylabel(axis_label(v))
        ax.grid(True, alpha=0.3)
    save(fig, axes, f"{nlp.problem.name}: closed loop", path)
