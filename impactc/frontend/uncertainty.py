"""`uncertainty:` of a problem file: the scenario tree of robust multi-stage MPC, checked.

The tree is do-mpc's: each of the first robust_horizon stages branches into every combination
of the uncertain parameters' candidate values; a scenario (a leaf) keeps its last branch's
values after them. Its transcription is in transcription/scenario_tree.py.
"""

from __future__ import annotations

import math

from impactc.diagnostics import did_you_mean
from impactc.errors import Collector
from impactc.frontend.problem import Method, Parameter, SolverConfig, Uncertainty
from impactc.frontend.source import Source

# bounded resources: the tree's NLP is this many copies of the problem's
MAX_SCENARIOS = 1000
# the solvers that take a tree's NLP: those that need a chain of stages (fatrop's structure
# detection, hpipm's, impactc_sqp's Riccati recursion) do not
TREE_SOLVERS = ("ipopt", "sqpmethod")


def build_uncertainty(src: Source, data: dict, parameters: tuple[Parameter, ...],
                      method: Method, solver: SolverConfig,
                      errors: Collector) -> Uncertainty | None:
    spec = data.get("uncertainty")
    if spec is None:
        return None
    where = ("uncertainty",)
    by_name = {p.name: p for p in parameters}
    horizon = int(spec.get("robust_horizon", 1))
    chosen: list[tuple[str, tuple[float, ...]]] = []
    for name, values in spec["parameters"].items():
        position = src.key_pos((*where, "parameters", name))
        parameter = by_name.get(name)
        if parameter is None:
            errors.error(position, f"unknown parameter '{name}'"
                         f"{did_you_mean(name, by_name)}: an uncertain parameter is one of "
                         "the file's parameters")
        elif parameter.size != 1:
            errors.error(position, f"the uncertain parameter '{name}' must be a scalar, not "
                         f"{parameter.shape[0]}x{parameter.shape[1]}")
        elif horizon > 1 and not parameter.grid:
            errors.error(position, f"robust_horizon {horizon} branches at {horizon} stages, so "
                         f"'{name}' takes a value per stage: give it grid: control")
        elif not all(math.isfinite(float(v)) for v in values):
            errors.error(src.pos((*where, "parameters", name)),
                         f"the candidate values of '{name}' must be finite")
        else:
            chosen.append((name, tuple(float(v) for v in values)))
    if horizon > method.N:
        errors.error(src.pos((*where, "robust_horizon")), f"robust_horizon {horizon} is more "
                     f"than the {method.N} stages of the horizon")
    count = math.prod(len(values) for values in spec["parameters"].values()) ** horizon
    if count > MAX_SCENARIOS:
        errors.error(src.pos(where), f"the tree has {count:,d} scenarios, more than "
                     f"{MAX_SCENARIOS:,d}: fewer candidate values or a shorter robust_horizon")
    if solver.name not in TREE_SOLVERS or solver.qpsol == "hpipm":
        used = solver.name + (f" with qpsol {solver.qpsol}" if solver.qpsol else "")
        errors.error(solver.position or src.pos(where), f"a scenario tree is solved by "
                     f"{' or '.join(TREE_SOLVERS)} (exported by sqpmethod), not by {used}: "
                     "its scenarios are chains that share their first controls, not one chain "
                     "of stages")
    return Uncertainty(tuple(chosen), horizon, src.key_pos(where))
