"""IR 1: the problem as the user wrote it, checked, typed and frozen, with CasADi expressions."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic, Position
from impactc.frontend.source import JsonPath


@dataclass(frozen=True)
class Variable:
    name: str
    unit: str = ""
    description: str = ""
    scale: float = 1.0  # the nominal magnitude: the solver sees the variable divided by it


@dataclass(frozen=True)
class ModelParameter:
    name: str
    value: Any
    unit: str = ""
    description: str = ""
    path: JsonPath = ()


@dataclass(frozen=True)
class Model:
    """A model: stacked symbols x, z, u and the expressions of its equations."""

    states: tuple[Variable, ...]
    algebraic: tuple[Variable, ...]
    controls: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    x: Any
    z: Any
    u: Any
    ode: Any  # dx/dt; for a discrete model the next state x_{k+1}
    alg: Any
    output_exprs: Mapping[str, Any]
    constants: Mapping[str, Any]
    parameters: tuple[ModelParameter, ...]
    # where each ODE right-hand side / algebraic equation was written (for messages)
    ode_positions: tuple[Position, ...] = ()
    alg_positions: tuple[Position, ...] = ()
    external: str = ""  # "", "casadi_serialized" or "fmu"
    external_file: str = ""
    symbolic: Any = field(default=ca.SX)
    discrete: bool = False  # ode is the state one interval dt later
    # native code that check did not load (what it is): the equations are stand-ins then,
    # and nothing may be transcribed from them
    unloaded: str = ""

    @property
    def nx(self) -> int:
        return len(self.states)

    @property
    def nz(self) -> int:
        return len(self.algebraic)

    @property
    def nu(self) -> int:
        return len(self.controls)

    @property
    def self_contained(self) -> bool:
        """An FMU needs its binary at run time: its C code can never stand alone."""
        return self.external != "fmu"


@dataclass(frozen=True)
class Parameter:
    """A run-time parameter. ``values`` has one row per grid copy, each column-major."""

    name: str
    shape: tuple[int, int]
    values: np.ndarray
    grid: str  # "" | "control" | "control+"
    symbol: Any
    unit: str = ""
    description: str = ""

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    def copies(self, N: int) -> int:
        return {"": 1, "control": N, "control+": N + 1}[self.grid]


@dataclass(frozen=True)
class Horizon:
    kind: str  # "fixed" | "free" | "parameter" | "expression"
    value: float = 0.0  # the fixed T
    guess: float = 0.0
    min: float = 0.0
    max: float = float("inf")
    parameter: str = ""  # the horizon parameter (kind "parameter")
    # kind "expression": T = expression(*parameters), a Function of scalar parameters (the
    # file's text is kept for messages and the printed IR)
    parameters: tuple[str, ...] = ()
    expression: Any = None
    text: str = ""

    def of_parameters(self, lookup: Callable[[str], Any]) -> Any:
        """T where it depends on parameters ("parameter" or "expression"), from each
        parameter's value or symbol that ``lookup(name)`` returns."""
        if self.kind == "parameter":
            return lookup(self.parameter)
        return self.expression(*[lookup(name) for name in self.parameters])


@dataclass(frozen=True)
class Uncertainty:
    """A scenario tree (robust multi-stage MPC): every combination of the uncertain
    parameters' candidate values is a branch at each of the first ``robust_horizon`` stages."""

    parameters: tuple[tuple[str, tuple[float, ...]], ...]  # (name, candidate values) each
    robust_horizon: int
    position: Position | None = None

    def combinations(self) -> list[tuple[float, ...]]:
        """The branches of a node: one value per uncertain parameter, do-mpc's order (the
        last parameter's values fastest)."""
        return list(itertools.product(*(values for _, values in self.parameters)))

    def scenarios(self) -> list[tuple[int, ...]]:
        """Every leaf of the tree as the combination it takes at each branching stage."""
        count = len(self.combinations())
        return list(itertools.product(range(count), repeat=self.robust_horizon))


@dataclass(frozen=True)
class Guess:
    """The initial guess of one variable on the grid: N + 1 values for a state or an
    algebraic state, N for a control."""

    name: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class Term:
    kind: str  # "integral" | "sum" | "terminal" | "initial"
    expr: Any
    text: str
    position: Position


@dataclass(frozen=True)
class Constraint:
    """lower <= expr <= upper, where the bounds depend on parameters only."""

    at: str  # "t0" | "tf" | "path"
    expr: Any
    lower: Any
    upper: Any
    text: str
    position: Position
    equality: bool = False
    include_first: bool = True
    include_last: bool = True
    soft: tuple[float, float] | None = None  # (linear, quadratic) weights of its slacks
    grid: str = "control"  # "integrator": also at the integrator's points inside each interval
    intervals: str = "all"  # with grid integrator: "all_but_last" leaves out the last one's


@dataclass(frozen=True)
class Method:
    type: str = "multiple_shooting"
    N: int = 20
    integrator: str = "rk4"
    steps: int = 1
    degree: int = 3
    scheme: str = "radau"


@dataclass(frozen=True)
class SolverConfig:
    name: str
    qpsol: str = ""
    options: dict = field(default_factory=dict)
    qpsol_options: dict = field(default_factory=dict)
    position: Position | None = None


U_PREV = "u_prev"  # the parameter previous(u) takes at k = 0


def nominal_horizon(horizon: Horizon, parameters: tuple[Parameter, ...]) -> float:
    """The horizon length the problem file gives: fixed, the free T's guess, or the default
    value of the horizon parameter."""
    if horizon.kind == "fixed":
        return horizon.value
    if horizon.kind in ("parameter", "expression"):
        defaults = {p.name: float(p.values[0, 0]) for p in parameters}
        # (1 while an unknown horizon parameter is still being reported)
        return float(horizon.of_parameters(lambda name: defaults.get(name, 1.0)))
    return horizon.guess


@dataclass(frozen=True)
class Problem:
    name: str
    description: str
    file: str
    model: Model
    parameters: tuple[Parameter, ...]
    horizon: Horizon
    initial_guess: tuple[Guess, ...]
    objective: tuple[Term, ...]
    constraints: tuple[Constraint, ...]
    method: Method
    solver: SolverConfig
    export: tuple[str, ...]
    t: Any
    T: Any
    precision: str = "double"  # the controller's numbers: double or single (float)
    machine: str = "native"  # what the C is compiled for (registries.MACHINES)
    x_current: str = ""  # the parameter an 'at: t0' constraint equates with x
    source_hash: str = ""
    warnings: tuple[Diagnostic, ...] = ()  # printed by the command line before any result
    inputs: tuple[str, ...] = ()  # every file the problem was read from, as the user named it
    # previous(u) in sum terms and path constraints: the IR's symbol for the controls of the
    # previous interval (at k = 0 the parameter U_PREV, the control applied last); None if unused
    previous: Any = None
    uncertainty: Uncertainty | None = None  # a scenario tree over uncertain parameters

    def parameter(self, name: str) -> Parameter:
        return next(p for p in self.parameters if p.name == name)

    @property
    def nominal_T(self) -> float:
        return nominal_horizon(self.horizon, self.parameters)

    @property
    def sample_time(self) -> float:
        return self.nominal_T / self.method.N

    @property
    def np(self) -> int:
        return sum(p.size * p.copies(self.method.N) for p in self.parameters)

    def summary(self) -> dict[str, Any]:
        m = self.model
        return {"file": self.file, "name": self.name, "nx": m.nx, "nu": m.nu, "nz": m.nz,
                "np": self.np, "N": self.method.N, "method": self.method.type,
                "solver": self.solver.name + (f"+{self.solver.qpsol}" if self.solver.qpsol
                                              else "")}

    def dump(self) -> str:
        """A readable listing of the whole IR, for `impactc check --dump`."""
        m = self.model
        lines = [f"problem {self.name}: {self.description}".rstrip(": "),
                 f"  file: {self.file}"]
        for label, variables in (("state", m.states), ("algebraic", m.algebraic),
                                 ("control", m.controls), ("output", m.outputs)):
            for v in variables:
                unit = f" [{v.unit}]" if v.unit else ""
                lines.append(f"  {label} {v.name}{unit}")
        for i, v in enumerate(m.states):
            lines.append(f"  {v.name}+ = {m.ode[i]}" if m.discrete else
                         f"  d{v.name}/dt = {m.ode[i]}")
        for i in range(m.nz):
            lines.append(f"  0 = {m.alg[i]}")
        for name, expr in m.output_exprs.items():
            lines.append(f"  output {name} = {expr}")
        for name, value in m.constants.items():
            lines.append(f"  constant {name} = {float(value)}")
        for p in self.parameters:
            grid = f", grid {p.grid}" if p.grid else ""
            lines.append(f"  parameter {p.name} {p.shape[0]}x{p.shape[1]}{grid} = "
                         f"{p.values.tolist()}")
        h = self.horizon
        lines.append({"fixed": f"  horizon T = {h.value}",
                      "free": f"  horizon T free, guess {h.guess}, in [{h.min}, {h.max}]",
                      "parameter": f"  horizon T = parameter {h.parameter}",
                      "expression": f"  horizon T = {h.text} (of parameters "
                                    f"{', '.join(h.parameters)})"}[h.kind])
        if self.uncertainty is not None:
            u = self.uncertainty
            lines.append(f"  scenario tree: {len(u.scenarios())} scenarios, branching at the "
                         f"first {u.robust_horizon} stage(s) over " + ", ".join(
                             f"{name} in {list(values)}" for name, values in u.parameters))
        for g in self.initial_guess:
            values = g.values if len(g.values) <= 6 else \
                [*g.values[:3], "...", *g.values[-2:]]
            lines.append(f"  initial guess {g.name}: {', '.join(map(str, values))}")
        for term in self.objective:
            lines.append(f"  objective {term.kind}: {term.expr}")
        for c in self.constraints:
            flags = "" if c.at != "path" else \
                f" (include_first={c.include_first}, include_last={c.include_last})"
            soft = f" soft (linear {c.soft[0]:g}, quadratic {c.soft[1]:g})" if c.soft else ""
            soft += ", grid integrator" if c.grid == "integrator" else ""
            lines.append(f"  constraint at {c.at}: {c.lower} <= {c.expr} <= {c.upper}{flags}"
                         f"{soft}")
        meth = self.method
        lines.append(f"  method {meth.type}, N={meth.N}, integrator {meth.integrator}, "
                     f"steps {meth.steps}, degree {meth.degree}, scheme {meth.scheme}")
        s = self.solver
        lines.append(f"  solver {s.name}{' + ' + s.qpsol if s.qpsol else ''} {s.options}")
        if self.x_current:
            lines.append(f"  x_current: parameter {self.x_current}")
        lines.append(f"  export: {', '.join(self.export)} ({self.precision} precision, for "
                     f"{self.machine})")
        return "\n".join(lines)
