"""Direct collocation: the states (and algebraic states) at the collocation points of every
interval are decision variables, tied together by the collocation equations."""

from __future__ import annotations

import casadi as ca

from impactc.frontend.problem import Method, Problem
from impactc.transcription import assembly, integrators
from impactc.transcription.integrators import collocation_equations
from impactc.transcription.nlp import Nlp
from impactc.transcription.stages import Stage, make_stage, over_grid


def _interval_function(stage: Stage, method: Method) -> ca.Function:
    """(x_k, Xc, Zc, u_k, ps, t_k, T) -> (collocation residual, x at interval end, quadrature)."""
    d, nx, nz, N = method.degree, stage.nx, stage.nz, method.N
    x0, u, _, ps, t0, T = stage.fresh_inputs()
    Xc = stage.symbolic.sym("Xc", nx, d)
    Zc = stage.symbolic.sym("Zc", nz, d)
    equations = collocation_equations(stage, d, method.scheme)
    residual, x_end, quad = equations(x0, Xc, Zc, u, ps, t0, T, T / N)
    return ca.Function("interval", [x0, Xc, Zc, u, ps, t0, T], [residual, x_end, quad])


def direct_collocation(problem: Problem, method: Method) -> Nlp:
    N, model, d = method.N, problem.model, method.degree
    stage = make_stage(problem)

    def declare(layout: assembly.Layout) -> None:
        for k in range(N + 1):
            layout.add("x", k, (model.nx,))
            layout.add("z", k, (model.nz,))
            if k < N:
                layout.add("u", k, (model.nu,))
                layout.add("xc", k, (model.nx, d))
                layout.add("zc", k, (model.nz, d))

    layout, w, p, playout, T = assembly.start(problem, method, declare)
    X = ca.horzcat(*[layout.take(w, "x", k) for k in range(N + 1)])
    U = ca.horzcat(*[layout.take(w, "u", k) for k in range(N)])
    Z = ca.horzcat(*[layout.take(w, "z", k) for k in range(N + 1)])
    Xc = ca.horzcat(*[layout.take(w, "xc", k) for k in range(N)])
    Zc = ca.horzcat(*[layout.take(w, "zc", k) for k in range(N)])
    grid = assembly.make_grid(X, U, Z, p, playout, T, N, stage.symbolic)
    interval = over_grid(_interval_function(stage, method), N, stage.symbolic)
    residual, x_end, Q = interval(X[:, :N], Xc, Zc, U, grid.PS[:, :N], grid.t[:, :N],
                                  ca.repmat(T, 1, N))
    rows = assembly.Rows(N)
    n_res = (model.nx + model.nz) * d
    for k in range(N):
        rows.add(k, ca.vertcat(X[:, k + 1] - x_end[:, k], residual[:, k]),
                 ca.DM.zeros(model.nx + n_res), ca.DM.zeros(model.nx + n_res), True)
    if model.nz:
        (alg,) = grid.evaluate(stage.function("alg", [model.alg]), list(range(N + 1)))
        for k in range(N + 1):
            rows.add(k, alg[:, k], ca.DM.zeros(model.nz), ca.DM.zeros(model.nz), True)
    assembly.add_constraints(problem, stage, grid, layout, rows)
    f = assembly.objective(problem, stage, grid, Q)
    # the plant for closed loops: the same collocation polynomial, as an integrator
    simulator = integrators.collocation(stage, N, 1, d, method.scheme)
    return assembly.finish(problem, method, layout, w, p, playout, grid, rows, f, simulator)
