"""StageOcp -> Nlp: the stages laid out in one decision vector, for the solvers that take a
flat nonlinear program (ipopt, fatrop, sqpmethod, the QP solvers).

Multiple shooting keeps every stage's x_k and u_k in w, stage by stage, and adds the gaps
x_{k+1} - F_k(x_k, u_k) = 0 ahead of each stage's constraints, the order that hpipm and fatrop
detect. Single shooting keeps x_0 and the u_k only: the states follow from the dynamics, and
their bounds become constraint rows. A free end time, a state of every stage in the stage form,
is one variable here, the last of w: its zero dynamics would only add N rows T_{k+1} = T_k
(and an active-set QP solver such as qrqp is sensitive to where it sits).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from impactc.transcription.nlp import Nlp
from impactc.transcription.point_functions import over_grid
from impactc.transcription.stage_ocp import StageClass, StageOcp


def _stage_groups(ocp: StageOcp) -> list[tuple[int, list[int]]]:
    """(class, stages) for every class, its stages in order."""
    groups: dict[int, list[int]] = {}
    for k, c in enumerate(ocp.class_of):
        groups.setdefault(c, []).append(k)
    return sorted(groups.items())


def _evaluate(ocp: StageOcp, function_of: Any, X: list[Any], U: list[Any],
              PS: list[Any], stages: list[int] | None = None) -> dict[int, Any]:
    """A class function at each stage (mapped over a class's stages where that is safe)."""
    out: dict[int, Any] = {}
    symbolic = ocp.problem.model.symbolic
    for c, ks in _stage_groups(ocp):
        ks = [k for k in ks if stages is None or k in stages]
        function = function_of(ocp.classes[c])
        if function is None or not ks:
            continue
        mapped = over_grid(function, len(ks), symbolic)
        result = mapped(ca.horzcat(*[X[k] for k in ks]), ca.horzcat(*[U[k] for k in ks]),
                        ca.horzcat(*[PS[k] for k in ks]))
        result = result[0] if isinstance(result, (list, tuple)) else result
        for j, k in enumerate(ks):
            out[k] = result[:, j]
    return out


def _infinite_bounds(c: StageClass) -> np.ndarray:
    """Which entries of x have no bound at all (both sides constant and infinite)."""
    ps = ca.SX.sym("ps", c.bounds.size1_in(0))
    lbx, ubx = (c.bounds.call([ps])[i] if c.bounds.is_a("SXFunction") else None
                for i in (0, 1))
    if lbx is None:
        return np.zeros(c.nx, dtype=bool)
    return np.array([lbx[i].is_constant() and ubx[i].is_constant() and
                     float(ca.evalf(lbx[i])) == -np.inf and float(ca.evalf(ubx[i])) == np.inf
                     for i in range(c.nx)], dtype=bool)


def flatten(ocp: StageOcp, single: bool = False) -> Nlp:
    problem, N = ocp.problem, ocp.N
    shared_T = problem.horizon.kind == "free"  # T is the last entry of every x_k
    sizes_x = [ocp.stage(k).nx for k in range(N + 1)]
    sizes_u = [ocp.stage(k).nu for k in range(N + 1)]
    own_x = [sizes_x[k] - (1 if shared_T else 0) for k in range(N + 1)]
    x_offset, u_offset, n = [-1] * (N + 1), [0] * (N + 1), 0
    for k in range(N + 1):
        if k == 0 or not single:
            x_offset[k], n = n, n + own_x[k]
        u_offset[k], n = n, n + sizes_u[k]
    T_index = n if shared_T else -1
    w, p = ca.MX.sym("w", n + (1 if shared_T else 0)), ca.MX.sym("p", ocp.p_default.size)
    PS = [ocp.stage_parameters(k, p) for k in range(N + 1)]
    U = [w[u_offset[k]: u_offset[k] + sizes_u[k]] for k in range(N + 1)]
    T_shared = w[T_index] if shared_T else None
    X: list[Any] = [_with_T(w[x_offset[0]: x_offset[0] + own_x[0]], T_shared)]
    if single:
        for k in range(N):
            (x_next,) = ocp.stage(k).dynamics.call([X[k], U[k], PS[k]])
            X.append(x_next)
        F = {}
    else:
        X += [_with_T(w[x_offset[k]: x_offset[k] + own_x[k]], T_shared)
              for k in range(1, N + 1)]
        F = _evaluate(ocp, lambda c: c.dynamics, X, U, PS)
    cost = _evaluate(ocp, lambda c: c.cost, X, U, PS)
    cons = _evaluate(ocp, lambda c: c.constraints, X, U, PS)
    bounds = {k: ocp.stage(k).bounds.call([PS[k]]) for k in range(N + 1)}
    g, lbg, ubg, equality, lbw, ubw = [], [], [], [], [], []
    g_scale: list[float] = []  # each row's physical unit: a gap's is its state's
    # each row's multiplier among a stage solver's [lam_0 mu_0 lam_1 mu_1 ...] (see
    # stage_multipliers), and its sign: a gap here is x_{k+1} - F, there F - x_{k+1}
    g_from, g_sign, mult_offset = [], [], _multiplier_offsets(ocp)
    for k in range(N + 1):
        c = ocp.stage(k)
        lbx, ubx, lbu, ubu, lg, ug = bounds[k]
        if k in F:
            rows = c.nx_next - (1 if shared_T else 0)
            g.append((X[k + 1] - F[k])[:rows])
            lbg.append(ca.DM.zeros(rows))
            ubg.append(ca.DM.zeros(rows))
            equality += [True] * rows
            g_scale += list(ocp.stage(k + 1).x_scale[:rows])
            g_from += [mult_offset[k] + i for i in range(rows)]
            g_sign += [-1.0] * rows
        if single and k > 0:
            rows = np.flatnonzero(~_infinite_bounds(c)).tolist()
            if rows:
                g.append(X[k][rows])
                lbg.append(lbx[rows])
                ubg.append(ubx[rows])
                equality += [False] * len(rows)
                g_scale += [c.x_scale[i] for i in rows]
                g_from += [-1] * len(rows)  # no stage solver takes single shooting
                g_sign += [0.0] * len(rows)
        if c.ng:
            g.append(cons[k])
            lbg.append(lg)
            ubg.append(ug)
            equality += list(c.equality)
            g_scale += [1.0] * c.ng
            rows_at = mult_offset[k] + c.nx_next + c.nu + c.nx
            g_from += [rows_at + i for i in range(c.ng)]
            g_sign += [1.0] * c.ng
        if x_offset[k] >= 0:
            lbw.append(lbx[:own_x[k]])
            ubw.append(ubx[:own_x[k]])
        lbw.append(lbu)
        ubw.append(ubu)
    if shared_T:  # T's bounds are stage 0's
        lbw.append(bounds[0][0][-1])
        ubw.append(bounds[0][1][-1])
    empty = ca.MX(0, 1)
    trajectories = _trajectories(ocp, X, U, w, p, x_offset, u_offset, T_index)
    trajectories["slacks"] = _slack_index(ocp, u_offset)
    trajectories["w_from_stages"] = _w_from_stages(ocp, x_offset, u_offset, own_x, T_index,
                                                   int(w.shape[0]))
    stage_scales = np.concatenate([np.concatenate([ocp.stage(k).x_scale, ocp.stage(k).u_scale])
                                   for k in range(N + 1)])
    trajectories["w_scale"] = stage_scales[trajectories["w_from_stages"]]
    trajectories["g_scale"] = np.array(g_scale, dtype=float)
    trajectories["lam_w_from_stages"] = _bound_multipliers(ocp, mult_offset)[
        trajectories["w_from_stages"]]
    trajectories["lam_g_from_stages"] = np.array(g_from, dtype=int)
    trajectories["lam_g_sign"] = np.array(g_sign, dtype=float)
    return Nlp(problem=problem, method=ocp.method, w=w, p=p,
               f=sum((cost[k] for k in sorted(cost)), ca.MX(0)),
               g=ca.vertcat(empty, *g), lbg=ca.vertcat(empty, *lbg),
               ubg=ca.vertcat(empty, *ubg), lbw=ca.vertcat(empty, *lbw),
               ubw=ca.vertcat(empty, *ubw), w0=_guess(ocp, single), p_index=ocp.p_index,
               p_default=ocp.p_default, g_equality=tuple(equality), simulator=ocp.simulator,
               stage_index=ocp.stage_index, guess_X=ocp.guess_X, guess_U=ocp.guess_U,
               guess_Z=ocp.guess_Z, stages=ocp, **trajectories)


def _w_from_stages(ocp: StageOcp, x_offset: list[int], u_offset: list[int], own_x: list[int],
                   T_index: int, nw: int) -> np.ndarray:
    """For every entry of w, its place in the stage vectors [x_0 u_0 x_1 u_1 ... x_N u_N]."""
    where = np.zeros(nw, dtype=int)
    position = 0
    for k in range(ocp.N + 1):
        c = ocp.stage(k)
        if x_offset[k] >= 0:
            where[x_offset[k]: x_offset[k] + own_x[k]] = position + np.arange(own_x[k])
        if k == 0 and T_index >= 0:
            where[T_index] = position + c.nx - 1
        position += c.nx
        where[u_offset[k]: u_offset[k] + c.nu] = position + np.arange(c.nu)
        position += c.nu
    return where


def _multiplier_offsets(ocp: StageOcp) -> list[int]:
    """Where stage k's multipliers start in [lam_0 mu_0 lam_1 mu_1 ...]: lam_k those of its
    dynamics (nx_next), mu_k those of its entries (u's bounds, x's, then its rows)."""
    offsets, n = [], 0
    for k in range(ocp.N + 1):
        c = ocp.stage(k)
        offsets.append(n)
        n += c.nx_next + c.nu + c.nx + c.ng
    return offsets


def _bound_multipliers(ocp: StageOcp, offsets: list[int]) -> np.ndarray:
    """For every entry of the stage vectors [x_0 u_0 ... x_N u_N], where its bound's multiplier
    sits among the stage multipliers."""
    where = []
    for k in range(ocp.N + 1):
        c = ocp.stage(k)
        mu = offsets[k] + c.nx_next
        where += [mu + c.nu + i for i in range(c.nx)] + [mu + i for i in range(c.nu)]
    return np.array(where, dtype=int)


def _slack_index(ocp: StageOcp, u_offset: list[int]) -> tuple[tuple[int, int, int, str, int],
                                                                ...]:
    """Every soft constraint's slack: (constraint, grid point, entry, side, index in w)."""
    found = []
    for k in range(ocp.N + 1):
        c = ocp.stage(k)
        block = c.block("s")
        for n, (i, j, side, at_N) in enumerate(c.slacks):
            assert block is not None
            found.append((i, ocp.N if at_N else k, j, side, u_offset[k] + block.offset + n))
    return tuple(found)


def _with_T(x: Any, T: Any) -> Any:
    return x if T is None else ca.vertcat(x, T)


def _guess(ocp: StageOcp, single: bool) -> np.ndarray:
    parts = []
    shared_T = ocp.problem.horizon.kind == "free"
    for k, (x, u) in enumerate(ocp.guess):
        if k == 0 or not single:
            parts.append(x[:-1] if shared_T else x)
        parts.append(u)
    if shared_T:
        parts.append(np.array([ocp.problem.horizon.guess]))
    return np.concatenate(parts) if parts else np.zeros(0)


def _trajectories(ocp: StageOcp, X: list[Any], U: list[Any], w: Any, p: Any,
                  x_offset: list[int], u_offset: list[int], T_index: int) -> dict[str, Any]:
    """The model's trajectories as expressions of w and p, and where they sit in w."""
    problem, N, m = ocp.problem, ocp.N, ocp.problem.model

    def part(vector: Any, c: StageClass, kind: str, n: int) -> Any:
        """A block in physical units: the stage vector's entries times their scale."""
        b = c.block(kind)
        if b is None:
            return ca.MX(n, 1)
        scales = c.x_scale if b in c.x_blocks else c.u_scale
        scale = np.array(scales[b.offset: b.offset + b.size]).reshape(-1, 1)
        return vector[b.offset: b.offset + b.size] * ca.DM(scale)

    def where(offset: int, c: StageClass, kind: str, n: int) -> np.ndarray:
        b = c.block(kind)
        if b is None or offset < 0:
            return np.full(n, -1)
        return offset + b.indices().ravel(order="F")

    states = [part(X[k], ocp.stage(k), "x", m.nx) for k in range(N + 1)]
    controls = [part(U[k], ocp.stage(k), "u", m.nu) for k in range(N)]
    last = ocp.stage(N - 1)
    algebraic = [part(U[k], ocp.stage(k), "z", m.nz) for k in range(N)] + \
        [part(U[N - 1], last, "z_next", m.nz)]
    x_index = np.array([where(x_offset[k], ocp.stage(k), "x", m.nx) for k in range(N + 1)])
    u_index = np.array([where(u_offset[k], ocp.stage(k), "u", m.nu) for k in range(N)])
    z_index = np.array([where(u_offset[k], ocp.stage(k), "z", m.nz) for k in range(N)] +
                       [where(u_offset[N - 1], last, "z_next", m.nz)])
    points = []
    for k in range(N):
        c = ocp.stage(k)
        blocks = [b for b in (c.block("xc"), c.block("xe")) if b is not None]
        points.append(np.hstack([u_offset[k] + b.indices() for b in blocks]) if blocks
                      else np.zeros((m.nx, 0), dtype=int))
    xc_index = np.array(points, dtype=int) if points and points[0].size else \
        np.zeros((0, 0, 0), dtype=int)
    h = problem.horizon
    if h.kind == "free":
        T = w[T_index]
    elif h.kind == "fixed":
        T = ca.MX(h.value)
    else:
        T = h.of_parameters(lambda name: p[int(ocp.p_index[name][0, 0])])
    return {"X": ca.horzcat(*states), "U": ca.horzcat(*controls),
            "Z": ca.horzcat(*algebraic) if m.nz else ca.MX(0, N + 1), "T": T,
            "x_index": x_index.reshape(N + 1, m.nx), "u_index": u_index.reshape(N, m.nu),
            "z_index": z_index.reshape(N + 1, m.nz), "xc_index": xc_index, "T_index": T_index}
