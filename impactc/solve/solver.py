"""The Python solve: an Nlp and a solver configuration in, a SolveResult out."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.export.backends.sqpmethod import expand_for_export, step_function
from impactc.frontend.problem import SolverConfig
from impactc.registries import SOLVERS, solver_options
from impactc.solve.qp import nonlinear_terms
from impactc.solve.qp_backends import ClarabelBackend, PiqpBackend
from impactc.transcription.nlp import Nlp
from impactc.transcription.optimality import OptimalityCheck, Residuals

# impactc's statuses; only "solved" is a success, and only when impactc's own check agrees
SOLVED, INFEASIBLE, UNBOUNDED, MAX_ITER, TIME_LIMIT, NOT_FINITE, NOT_SOLVED = (
    "solved", "infeasible", "unbounded", "max_iter", "time_limit", "not_finite", "not_solved")

# what a solver's own status says beyond "not solved" (ipopt, clarabel, piqp, osqp, sqpmethod)
SOLVER_VERDICTS = {
    INFEASIBLE: {"Infeasible_Problem_Detected", "PrimalInfeasible", "AlmostPrimalInfeasible",
                 "PIQP_PRIMAL_INFEASIBLE", "primal infeasible", "crossed bounds",
                 "infeasible"},
    NOT_FINITE: {NOT_FINITE},
    UNBOUNDED: {"Diverging_Iterates", "DualInfeasible", "AlmostDualInfeasible",
                "PIQP_DUAL_INFEASIBLE", "dual infeasible"},
    MAX_ITER: {"Maximum_Iterations_Exceeded", "MaxIterations", "PIQP_MAX_ITER_REACHED",
               "maximum iterations reached"},
    TIME_LIMIT: {"Maximum_CpuTime_Exceeded", "MaxTime"},
}


NOT_FINITE_REFUSAL = "not finite: "


def not_finite(nlp: Nlp, p: np.ndarray, start: np.ndarray, f: float, g: np.ndarray) -> str:
    """Which number keeps a solve from starting ('': none): a parameter, a variable's start,
    the objective or a constraint there."""
    for name, index in nlp.p_index.items():
        if not np.all(np.isfinite(p[index.ravel()])):
            return f"{NOT_FINITE_REFUSAL}the parameter '{name}'"
    model = nlp.problem.model
    for variables, where in ((model.states, nlp.x_index), (model.controls, nlp.u_index),
                             (model.algebraic, nlp.z_index)):
        for i, v in enumerate(variables):
            bad = [k for k in range(where.shape[0])  # where: (grid points, entries)
                   if where[k, i] >= 0 and not np.isfinite(start[where[k, i]])] \
                if where.size else []
            if bad:
                return f"{NOT_FINITE_REFUSAL}the start of {v.name} at grid point {bad[0]}"
    if not np.all(np.isfinite(start)):
        return f"{NOT_FINITE_REFUSAL}the start (a variable of the transcription)"
    if not np.isfinite(f):
        return f"{NOT_FINITE_REFUSAL}the objective at the start"
    if not np.all(np.isfinite(g)):
        return f"{NOT_FINITE_REFUSAL}constraint row {int(np.argmin(np.isfinite(g)))} at the start"
    return ""


def verdict(solver_status: str, succeeded: bool, residuals: Residuals, finite: bool) -> str:
    """impactc's status of a point: solved only when the solver says it succeeded *and* the
    residuals are within tolerance. A solver that stopped early (an iteration or time limit, a
    failed line search) has not solved the problem, whatever the residuals say there."""
    if finite and succeeded and residuals.within():
        return SOLVED
    for status, names in SOLVER_VERDICTS.items():
        if solver_status in names:
            return status
    if solver_status.startswith(NOT_FINITE_REFUSAL):
        return NOT_FINITE
    return NOT_SOLVED if finite else NOT_FINITE


@dataclass(frozen=True)
class SolveResult:
    success: bool  # the status is "solved": impactc checked the residuals itself
    status: str  # impactc's status (see SOLVED, INFEASIBLE, ...)
    solver_status: str  # what the solver itself said
    residuals: Residuals
    objective: float
    iterations: int | None  # None: the solver does not report them (osqp)
    t_wall: float
    T: float
    w: np.ndarray
    X: np.ndarray  # nx x (N+1)
    U: np.ndarray  # nu x N
    Z: np.ndarray  # nz x (N+1)
    solver: str
    lam_w: np.ndarray | None = None  # multipliers, for a hot start (sqpmethod)
    lam_g: np.ndarray | None = None

    def trajectories(self, nlp: Nlp) -> dict[str, dict[str, list[float | None]]]:
        m = nlp.problem.model
        return {"x_opt": {v.name: _finite_list(self.X[i]) for i, v in enumerate(m.states)},
                "u_opt": {v.name: _finite_list(self.U[i]) for i, v in enumerate(m.controls)},
                "z_opt": {v.name: _finite_list(self.Z[i]) for i, v in enumerate(m.algebraic)}}

    def to_json(self, nlp: Nlp) -> dict[str, Any]:
        """Strict JSON: a number that is not finite is null (the status says why)."""
        return {"success": self.success, "status": self.status,
                "solver_status": self.solver_status, "residuals": self.residuals.to_json(),
                "objective": _finite(self.objective), "iterations": self.iterations,
                "t_wall": self.t_wall, "T": _finite(self.T), "solver": self.solver,
                "N": nlp.N, **self.trajectories(nlp), **self.slacks(nlp)}

    def slacks(self, nlp: Nlp) -> dict[str, Any]:
        """Per soft constraint, its slacks at each grid point where it holds: how far below its
        lower bound and above its upper bound the solution is, summed over its entries
        ("below", "above") and entry by entry ("below_entries", "above_entries": one list of
        the constraint's entries per grid point)."""
        if not nlp.slacks:
            return {}
        grouped: dict[int, dict[int, np.ndarray]] = {}
        for i, k, j, side, index in nlp.slacks:
            size = int(nlp.problem.constraints[i].expr.shape[0])
            point = grouped.setdefault(i, {}).setdefault(k, np.zeros((2, size)))
            point[0 if side == "lower" else 1, j] += float(self.w[index])
        out = []
        for i, points in sorted(grouped.items()):
            c = nlp.problem.constraints[i]
            ks = sorted(points)
            below, above = (np.array([points[k][side] for k in ks]) for side in (0, 1))
            out.append({"constraint": c.text, "line": c.position.line, "grid_points": ks,
                        "below": _finite_list(below.sum(axis=1)),
                        "above": _finite_list(above.sum(axis=1)),
                        "below_entries": [_finite_list(row) for row in below],
                        "above_entries": [_finite_list(row) for row in above]})
        return {"slacks": out}


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [_finite(v) for v in np.asarray(values, dtype=float)]


class Solver:
    """A solver built once for an Nlp; call it with a parameter vector (and a start)."""

    def __init__(self, nlp: Nlp, config: SolverConfig | None = None):
        self.nlp = nlp
        self.config = config or nlp.problem.solver
        info = SOLVERS[self.config.name]
        if info.accepts == "qp":
            self._refuse_if_not_qp()
        functions = nlp.functions()
        expand = nlp.problem.model.symbolic is ca.SX
        self._bounds = functions["bounds"].expand() if expand else functions["bounds"]
        self._trajectories = functions["trajectories"]
        self._objective = functions["nlp"]
        try:
            self._backend = self._make_backend(info.backend, expand)
        except RuntimeError as err:  # CasADi refused to build it: say why, where
            position = self.config.position or Position(nlp.problem.file, 1, 1)
            lines = [line.strip() for line in str(err).splitlines() if line.strip()]
            raise ProblemError([Diagnostic(position, f"{self.config.name} cannot be built "
                                           f"for this problem: {lines[-1] if lines else err}")
                                ]) from None
        self.check = OptimalityCheck(nlp)

    def _refuse_if_not_qp(self) -> None:
        reasons = nonlinear_terms(self.nlp.problem)
        if reasons:
            name = self.config.name
            position = self.config.position or Position(self.nlp.problem.file, 1, 1)
            intro = Diagnostic(position, f"'{name}' solves QPs only, and this problem is not "
                               "a QP; use sqpmethod or ipopt, or make the problem a QP")
            raise ProblemError([intro] + [Diagnostic(r.position, f"(not a QP) {r.message}")
                                          for r in reasons])

    def _make_backend(self, backend: str, expand: bool) -> Any:
        nlp, config = self.nlp, self.config
        options = solver_options(config, nlp)
        if SOLVERS[config.name].takes_qpsol:
            # the very graph the C export generates, so that both agree to the bit
            return SqpSteps(nlp, options, expand=expand_for_export(nlp, options))
        problem = {"x": nlp.w, "p": nlp.p, "f": nlp.f, "g": nlp.g}
        if backend == "nlpsol":
            return ca.nlpsol("solver", config.name, problem, {"expand": expand, **options})
        if backend == "conic":
            return ca.qpsol("solver", config.name, problem, {"expand": expand, **options})
        if backend == "compiled":
            from dataclasses import replace

            from impactc.export.backends import exporting
            from impactc.solve.compiled import CompiledBackend
            reasons = exporting(config.name).fits(nlp)  # its solve is its export: say "solve"
            if reasons:
                position = config.position or Position(nlp.problem.file, 1, 1)
                raise ProblemError([Diagnostic(position, f"{config.name} cannot solve this "
                                               f"problem: {r}") for r in reasons])
            # the export follows the problem's solver: the one asked for here
            return CompiledBackend(replace(nlp, problem=replace(nlp.problem, solver=config)))
        return {"clarabel": ClarabelBackend, "piqp": PiqpBackend}[backend](nlp, options)

    def bounds(self, p: np.ndarray) -> list[np.ndarray]:
        return [np.array(b).ravel() for b in self._bounds(p)]

    def solve(self, p: np.ndarray | None = None, w0: np.ndarray | None = None,
              lam: tuple[np.ndarray, np.ndarray] | None = None,
              hot: bool = False) -> SolveResult:
        """Solve from w0 (default: the problem's guess); ``lam`` hot-starts sqpmethod, ``hot``
        the compiled impactc_sqp from its own last solution."""
        p = self.nlp.p_default if p is None else p
        given = w0
        w0 = self.nlp.w0 if w0 is None else w0
        lbw, ubw, lbg, ubg = self.bounds(p)
        start = time.perf_counter()
        refusal = self._refusal(p, w0, lbw, ubw, lbg, ubg)
        if refusal:
            run = (w0, float("nan"), refusal, 0, None, None)
        elif SOLVERS[self.config.name].backend == "compiled":
            w, status, iterations, lam_w, lam_g = self._backend.solve(given, p, hot)
            run = (w, float(self._objective(w, p)[0]), status, iterations, lam_w, lam_g)
        else:
            run = self._run(w0, p, lbw, ubw, lbg, ubg, lam)
        w, f, solver_status, iterations, lam_w, lam_g = run
        t_wall = time.perf_counter() - start
        finite = bool(np.all(np.isfinite(w)) and np.isfinite(f))
        residuals = self.check.measure(w, p, lam_w, lam_g) if finite else \
            Residuals(np.inf, np.inf, np.inf)
        succeeded = str(solver_status) in SOLVERS[self.config.name].success
        status = verdict(solver_status, succeeded, residuals, finite)
        X, U, Z, T = (np.array(v) for v in self._trajectories(w, p))
        m, N = self.nlp.problem.model, self.nlp.N
        return SolveResult(status == SOLVED, status, solver_status, residuals, f, iterations,
                           t_wall, float(T.ravel()[0]), w, X.reshape(m.nx, N + 1),
                           U.reshape(m.nu, N), Z.reshape(m.nz, N + 1), self.describe(),
                           lam_w, lam_g)

    def _refusal(self, p: np.ndarray, w0: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
                 lbg: np.ndarray, ubg: np.ndarray) -> str:
        """Why no solver should start (crossed bounds, a start where the problem is not
        finite), or ''. A solver handed such a problem may run for minutes or claim success."""
        if np.any(lbw > ubw) or np.any(lbg > ubg):
            return "crossed bounds"
        start = np.clip(w0, lbw, ubw)  # where every solver starts: the guess within the bounds
        f, g = self._objective(start, p)
        return not_finite(self.nlp, p, start, float(f), np.array(g).ravel())

    def _run(self, w0: np.ndarray, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
             lbg: np.ndarray, ubg: np.ndarray,
             lam: tuple[np.ndarray, np.ndarray] | None) -> tuple[Any, ...]:
        """(w, f, the solver's status, iterations, lam_w, lam_g) of one solver run."""
        if isinstance(self._backend, SqpSteps):
            w, _, status, iterations, lam_w, lam_g = self._backend.solve(w0, p, lbw, ubw, lbg,
                                                                         ubg, lam)
            return w, float(self._objective(w, p)[0]), status, iterations, lam_w, lam_g
        if isinstance(self._backend, ca.Function):
            out = self._backend(x0=w0, p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
            stats = self._backend.stats()
            count = int(stats.get("iter_count", stats.get("n_iter", 0)) or 0)
            iterations = count if count >= 0 else None  # osqp's interface does not say
            return (np.array(out["x"]).ravel(), float(out["f"]),
                    str(stats.get("return_status", "unknown")), iterations,
                    np.array(out["lam_x"]).ravel(), np.array(out["lam_g"]).ravel())
        w, f, status, iterations = self._backend.solve(w0, p, lbw, ubw, lbg, ubg)
        return w, f, status, iterations, None, None

    def describe(self) -> str:
        c = self.config
        return f"{c.name}+{c.qpsol}" if c.qpsol and SOLVERS[c.name].takes_qpsol else c.name


class SqpSteps:
    """sqpmethod, one iteration per call, looped here: the exported C solver runs the very
    same loop around the very same generated step, so both give the same iterates.

    A call that takes no step ends the loop, as max_iter steps do. Whether that point solves
    the problem is not the loop's to say: a failed QP takes no step either. impactc's own check
    of the residuals decides.
    """

    def __init__(self, nlp: Nlp, options: dict[str, Any], expand: bool):
        self.max_iter = int(options.get("max_iter", 50))
        self.step = step_function(nlp, options, expand)
        self.nw, self.ng = nlp.nw, nlp.ng

    def solve(self, w0: np.ndarray, p: np.ndarray, lbw: np.ndarray, ubw: np.ndarray,
              lbg: np.ndarray, ubg: np.ndarray,
              lam: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[Any, ...]:
        w = np.array(w0, dtype=float)
        if lam is None:
            lam_w, lam_g = np.zeros(self.nw), np.zeros(self.ng)
        else:  # a hot start, flushed as the exported C does it (see TINY in the C API)
            w, lam_w, lam_g = (flush_tiny(np.array(v, dtype=float)) for v in (w, *lam))
        f = float("nan")
        for iteration in range(self.max_iter + 1):
            out = self.step(x0=w, p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, lam_x0=lam_w,
                            lam_g0=lam_g)
            w_new = np.array(out["x"]).ravel()
            lam_w_new, lam_g_new = np.array(out["lam_x"]).ravel(), np.array(out["lam_g"]).ravel()
            f = float(out["f"])
            if not np.all(np.isfinite(w_new)):
                return w, f, NOT_FINITE, iteration, lam_w, lam_g
            if (np.array_equal(w_new, w) and np.array_equal(lam_w_new, lam_w)
                    and np.array_equal(lam_g_new, lam_g)):
                return w, f, NO_STEP, iteration, lam_w, lam_g
            w, lam_w, lam_g = w_new, lam_w_new, lam_g_new
        return w, f, "Maximum_Iterations_Exceeded", self.max_iter, lam_w, lam_g


NO_STEP = "no_step_taken"  # the sqpmethod loop's own status: it stopped, solved or not


TINY = 1e-150  # hot-start values below this are zero: they would turn denormal


def flush_tiny(values: np.ndarray) -> np.ndarray:
    values[np.abs(values) < TINY] = 0.0
    return values
