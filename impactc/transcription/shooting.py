"""Multiple and single shooting: an integrator ties x_k to x_{k+1} over each interval.

Multiple shooting keeps every x_k in w and adds the gaps x_{k+1} - F(x_k, u_k) = 0 as
constraints; single shooting keeps only x_0 and the controls, the states following from the
integrator run forward (one loop in generated C: CasADi's mapaccum).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from impactc.frontend.problem import Method, Problem
from impactc.transcription import assembly, integrators
from impactc.transcription.nlp import Nlp
from impactc.transcription.stages import Stage, make_stage, over_grid


def make_integrator(stage: Stage, method: Method) -> ca.Function:
    if method.integrator == "collocation":
        return integrators.collocation(stage, method.N, method.steps, method.degree,
                                       method.scheme)
    return integrators.explicit(stage, method.N, method.steps, method.integrator)


def _declare(problem: Problem, method: Method, single: bool) -> Any:
    m = problem.model

    def declare(layout: assembly.Layout) -> None:
        for k in range(method.N + 1):
            if k == 0 or not single:
                layout.add("x", k, (m.nx,))
            layout.add("z", k, (m.nz,))
            if k < method.N:
                layout.add("u", k, (m.nu,))
    return declare


def transcribe_shooting(problem: Problem, method: Method, single: bool) -> Nlp:
    N, model = method.N, problem.model
    stage = make_stage(problem)
    layout, w, p, playout, T = assembly.start(problem, method, _declare(problem, method, single))
    U = ca.horzcat(*[layout.take(w, "u", k) for k in range(N)])
    Z = ca.horzcat(*[layout.take(w, "z", k) for k in range(N + 1)])
    integrator = make_integrator(stage, method)
    if single:
        X0 = layout.take(w, "x", 0)
        X = ca.MX(model.nx, N + 1)  # filled below from the forward simulation
        grid = assembly.make_grid(ca.repmat(X0, 1, N + 1), U, Z, p, playout, T, N,
                                  stage.symbolic)
        sim = _forward(integrator, N)
        Xs, Q = sim(X0, U, Z[:, :N], grid.PS[:, :N], grid.t[:, :N], ca.repmat(T, 1, N))
        X = ca.horzcat(X0, Xs)
        grid.X = X
    else:
        X = ca.horzcat(*[layout.take(w, "x", k) for k in range(N + 1)])
        grid = assembly.make_grid(X, U, Z, p, playout, T, N, stage.symbolic)
        step = over_grid(integrator, N, stage.symbolic)
        Xnext, Q, _ = step(X[:, :N], U, Z[:, :N], grid.PS[:, :N], grid.t[:, :N],
                           ca.repmat(T, 1, N))
    rows = assembly.Rows(N)
    for k in range(N):
        if not single:
            rows.add(k, X[:, k + 1] - Xnext[:, k], ca.DM.zeros(model.nx),
                     ca.DM.zeros(model.nx), True)
    _algebraic_rows(stage, grid, rows)
    assembly.add_constraints(problem, stage, grid, layout, rows)
    f = assembly.objective(problem, stage, grid, Q)
    return assembly.finish(problem, method, layout, w, p, playout, grid, rows, f, integrator)


def _forward(integrator: ca.Function, N: int) -> ca.Function:
    """x_{k+1} = F(x_k, ...) for k = 0..N-1 as one accumulated map: (x0, U, ...) -> (X, Q)."""
    x0, u, z0, ps, t0, T = (ca.MX.sym(n, integrator.size1_in(i)) for i, n in
                            enumerate(("x0", "u", "z0", "ps", "t0", "T")))
    xf, qf, _ = integrator(x0, u, z0, ps, t0, T)
    step = ca.Function("step", [x0, u, z0, ps, t0, T], [xf, qf])
    return step.mapaccum("forward", N)


def _algebraic_rows(stage: Stage, grid: assembly.Grid, rows: assembly.Rows) -> None:
    """z_k is consistent with x_k and u_k at every grid point: alg(x_k, z_k, u_k) = 0."""
    if stage.nz == 0:
        return
    (alg,) = grid.evaluate(stage.function("alg", [stage.problem.model.alg]),
                           list(range(grid.N + 1)))
    for k in range(grid.N + 1):
        rows.add(k, alg[:, k], ca.DM.zeros(stage.nz), ca.DM.zeros(stage.nz), True)


def multiple_shooting(problem: Problem, method: Method) -> Nlp:
    return transcribe_shooting(problem, method, single=False)


def single_shooting(problem: Problem, method: Method) -> Nlp:
    return transcribe_shooting(problem, method, single=True)
