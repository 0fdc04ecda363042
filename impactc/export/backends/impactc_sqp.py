"""The impactc_sqp backend: impactc's own SQP (export/runtime/, copied as is), over the stage
form. CasADi generates, once per stage class, the class's functions and their derivatives:

    eval_<f>   (x, u, ps) -> (F, l, g)                                   the line search
    jac_<f>    (x, u, ps) -> (F, dF/dx, dF/du, l, dl/dx, dl/du, g, dg/dx, dg/du), and the
               Gauss-Newton Hessian at sigma 1 where computing it with them saves work
               (_with_gauss_newton: the glue keeps it for the next iteration at that point)
    hess_<f>   (x, u, ps, lam, mu, sigma) -> the Hessian of sigma l + lam'F + mu'g (xx, ux, uu),
               or with `hessian: gauss_newton` of sigma l alone (the Gauss-Newton Hessian
               of an objective that is a sum of squares of x and u, as in tracking MPC);
               with `hessian: auto` (the default) both, where the problem is a least-squares
               one (see least_squares), the Gauss-Newton one for a hot solve's first iteration
    bounds_<f> (ps) -> (lbx, ubx, lbu, ubu, lg, ug)

so that the generated code does not grow with N. Classes whose functions are the same (the
first stage often differs from the middle ones by its bounds only) share them. The
derivatives keep their sparsity: the C writes their nonzeros alone, and the glue scatters
them into the QP's dense blocks by tables generated here (a collocation stage's blocks are
mostly zeros: written one by one, they made a C file that took minutes to compile).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from impactc.export.backends import Backend, CFunction
from impactc.export.backends.step_hessian import composed_hessian
from impactc.export.c_literals import c_ints, c_numbers, c_option
from impactc.export.codegen import GeneratedCode, dense_where_full, renamed
from impactc.frontend.problem import Problem
from impactc.transcription.nlp import Nlp
from impactc.transcription.stage_ocp import StageClass, StageOcp

RUNTIME = ("impactc_runtime.h", "impactc_shared.h", "impactc_float_math.h", "impactc_dense.c",
           "impactc_riccati.c", "impactc_qp.c", "impactc_sqp.c")

# the options of impactc_sqp (solver: {name: impactc_sqp, options: {...}}) and their defaults
OPTIONS: dict[str, Any] = {
    "max_iter": 50, "max_time": 0.0, "tol_stationarity": 1e-8, "tol_feasibility": 1e-8,
    "tol_complementarity": 1e-8, "hessian": "auto", "rti": False, "shift": False,
    "qp_max_iter": 50, "qp_tol": 1e-10, "print_level": 0,
}


# what each status of the exported solve means (the header and the README list them)
STATUSES = (
    ("IMPACT_SUCCESS", 0, "solved: converged, its KKT residuals (in the solver's variables and "
     "in physical units) within the tolerances"),
    ("IMPACT_MAX_ITER", 1, "stopped after max_iter iterations without converging"),
    ("IMPACT_NOT_FINITE", 2, "a parameter, the start or an iterate became NaN or infinite"),
    ("IMPACT_SOLVER_ERROR", 3, "a generated function failed, or no QP could be solved"),
    ("IMPACT_INFEASIBLE", 4, "locally infeasible: the feasibility restoration ended at a point "
     "whose violations it could not decrease, the dynamics holding"),
    ("IMPACT_LINE_SEARCH", 5, "no step was acceptable from a feasible point"),
    ("IMPACT_TIME_LIMIT", 6, "the time budget (max_time) ran out"),
    ("IMPACT_RTI_STEP", 7, "one real-time iteration was taken (not a claim of convergence)"),
)


# in single precision (float's epsilon is 1.2e-7) the residuals cannot reach double's
# tolerances: the defaults are the runtime's for floats (impactc_runtime.h), stationarity at
# about 3 sqrt(eps), where a float solve's dual residual stalls
SINGLE_PRECISION_OPTIONS: dict[str, Any] = {
    "tol_stationarity": 1e-3, "tol_feasibility": 1e-4, "tol_complementarity": 1e-4,
    "qp_tol": 1e-6,
}


def options_of(nlp: Nlp) -> dict[str, Any]:
    given = nlp.problem.solver.options if nlp.problem.solver.name == "impactc_sqp" else {}
    single = SINGLE_PRECISION_OPTIONS if nlp.problem.precision == "single" else {}
    return {**OPTIONS, **single, **given}


# the runtime's options.hessian for each mode: the glue's hess is the Gauss-Newton one (0) or
# the exact one (1); 2: both, the Gauss-Newton one for a hot solve's first iteration
HESSIAN_MODES = {"gauss_newton": 0, "exact": 1, "auto": 2}


def hessian_mode(nlp: Nlp) -> str:
    """exact, gauss_newton, or auto where the file leaves it to impactc and the problem is a
    least-squares one (exact where it is not)."""
    mode = options_of(nlp)["hessian"]
    if mode != "auto":
        return mode
    return "auto" if least_squares(nlp.problem) else "exact"


def least_squares(problem: Problem) -> bool:
    """Is every objective term a quadratic of the model's variables (its Hessian in x, z, u
    constant) and every constraint affine in them? Then Gauss-Newton drops only the dynamics'
    curvature, small where the multipliers are: the problems of tracking MPC."""
    m = problem.model
    v = ca.vertcat(m.x, m.z, m.u)
    if problem.previous is not None:
        v = ca.vertcat(v, problem.previous)
    if not v.shape[0]:
        return True
    quadratic = all(not ca.depends_on(ca.hessian(t.expr, v)[0], v) for t in problem.objective)
    affine = all(not ca.depends_on(ca.jacobian(c.expr, v), v) for c in problem.constraints)
    return quadratic and affine


def fits(nlp: Nlp) -> list[str]:
    reasons = []
    if nlp.method.type == "single_shooting":
        reasons.append("single shooting keeps only x_0 of the states, so the stages have no "
                       "state to work with; use multiple_shooting or direct_collocation")
    if nlp.stages is None:
        reasons.append("a scenario tree is not one chain of stages; export it with sqpmethod")
    return reasons


def _symbols(c: StageClass) -> tuple[Any, ...]:
    sym = ca.SX if c.cost.is_a("SXFunction") else ca.MX
    return (sym, sym.sym("x", c.nx), sym.sym("u", c.nu), sym.sym("ps", c.bounds.size1_in(0)),
            sym.sym("lam", c.nx_next), sym.sym("mu", c.ng), sym.sym("sigma"))


# CasADi's common-subexpression elimination: the derivatives of an integrator repeat whole
# subtrees (RK4's stages in its Hessian), which it computes once
CSE = {"cse": True}

# the outputs of a jac function, and of one that gives the Gauss-Newton Hessian too
JAC_OUTPUTS = ["F", "A", "B", "l", "lx", "lu", "g", "Gx", "Gu"]
GN_OUTPUTS = ["Hxx", "Hux", "Huu"]


def class_functions(c: StageClass, mode: str = "exact") -> dict[str, ca.Function]:
    """The class's eval, jac, hess (and in the auto mode hess_gn) and bounds functions (named
    generically: renamed when placed). jac and hess are apart so that a convergence test
    needs no Hessian."""
    sym, x, u, ps, lam, mu, sigma = _symbols(c)
    F = c.dynamics(x, u, ps) if c.dynamics is not None else sym(0, 1)
    cost, g = c.cost(x, u, ps), c.constraints(x, u, ps)
    v = ca.vertcat(x, u)
    nx = c.nx

    def blocks(H: Any) -> ca.Function:
        return ca.Function("hessian", [x, u, ps, lam, mu, sigma],
                           [H[:nx, :nx], H[nx:, :nx], H[nx:, nx:]],
                           ["x", "u", "ps", "lam", "mu", "sigma"], ["Hxx", "Hux", "Huu"], CSE)

    def hessian(exact: bool) -> ca.Function:
        # Gauss-Newton drops the constraints' curvature: for an objective that is a sum of
        # squares of x and u the objective's own Hessian is then J'J, positive semidefinite
        if exact and c.composition is not None:  # through the integrator's steps
            return blocks(composed_hessian(c.composition, x, u, ps, lam, mu, sigma))
        lagrangian = sigma * cost + (ca.dot(lam, F) + ca.dot(mu, g) if exact else 0)
        own = blocks(ca.hessian(lagrangian, v)[0] if v.shape[0] else sym(0, 0))
        if exact or c.gauss_newton is None:
            return own
        # an integral's: J'HJ by Simpson's rule over the integrator's steps drops its states'
        # curvature too, and is the cheaper (the cart pendulum's 1,405 instructions against
        # 4,472, the chain's 20,155 against 31,568; J'HJ at RK4's eight nodes cost the chain
        # 47,637); the fewer wins. (The cost's own Hessian keeps the curvature of the states
        # that its gradient weighs: the chain's transient converged in one iteration where
        # Gauss-Newton's takes two, steps 23 to 45 of its loop; at rest, most of an MPC
        # loop, the two are one.)
        nodes = blocks(sigma * c.gauss_newton()(x, u, ps))
        return nodes if nodes.n_instructions() < own.n_instructions() else own

    jac = [F, ca.jacobian(F, x), ca.jacobian(F, u), cost, ca.gradient(cost, x),
           ca.gradient(cost, u), g, ca.jacobian(g, x), ca.jacobian(g, u)]
    out = {
        "eval": ca.Function("eval", [x, u, ps], [F, cost, g], ["x", "u", "ps"],
                            ["F", "l", "g"], CSE),
        "jac": ca.Function("jacobians", [x, u, ps], jac, ["x", "u", "ps"], JAC_OUTPUTS, CSE),
        "hess": hessian(mode != "gauss_newton"),
        "bounds": c.bounds,
    }
    if mode == "auto":
        out["hess_gn"] = hessian(False)
    if mode != "exact":
        out["jac"] = _with_gauss_newton(out["jac"], out["hess_gn" if mode == "auto" else "hess"],
                                        x, u, ps, jac)
    return out


def _with_gauss_newton(plain: ca.Function, gauss_newton: ca.Function, x: Any, u: Any,
                       ps: Any, jac: list[Any]) -> ca.Function:
    """The Jacobians with the Gauss-Newton Hessian at sigma 1 (Hxx, Hux, Huu) in one
    function, where that saves GN_SAVING instructions a call or more: the two share the
    integrator's sensitivities. The glue keeps the Hessian for the SQP's next Gauss-Newton
    iteration at that point, in an MPC loop the next solve's first (an iteration after it
    takes the exact Hessian: a cold solve of many iterations computes it in vain)."""
    lam, mu = ca.DM.zeros(gauss_newton.size1_in(3)), ca.DM.zeros(gauss_newton.size1_in(4))
    blocks = gauss_newton(x, u, ps, lam, mu, 1)
    both = ca.Function("jacobians", [x, u, ps], [*jac, *blocks], ["x", "u", "ps"],
                       JAC_OUTPUTS + GN_OUTPUTS, CSE)
    saved = plain.n_instructions() + gauss_newton.n_instructions() - both.n_instructions()
    return both if saved >= GN_SAVING else plain


# below this saving the copies of the kept Hessian and the larger outputs cost what it saves
# (callgrind, warm 300-step loops: the motor's +4.9 % with 176 instructions saved a call, the
# cart pendulum's -2.4 % with 1,162, the chain's -6.6 % with 11,158)
GN_SAVING = 1000


# an export asks twice, for the generated code and for the template's view: the last answer
# is kept (with its stage form, so that the identity test cannot match a new one at the same
# address), as building the classes' derivatives is most of an export's Python time
_last_shared: list[tuple[StageOcp, str, Any]] = []


def _shared(ocp: StageOcp, mode: str) -> tuple[list[dict[str, ca.Function]],
                                               list[dict[str, int]]]:
    """The distinct functions of every kind, and for each class which one it uses (hess_gn:
    which of the hess functions, -1 for none)."""
    if _last_shared and _last_shared[0][0] is ocp and _last_shared[0][1] == mode:
        return _last_shared[0][2]
    result = _distinct(ocp, mode)
    _last_shared[:] = [(ocp, mode, result)]
    return result


def _distinct(ocp: StageOcp, mode: str) -> tuple[list[dict[str, ca.Function]],
                                                 list[dict[str, int]]]:
    distinct: dict[str, list[tuple[str, ca.Function]]] = {
        "eval": [], "jac": [], "hess": [], "bounds": []}
    uses = []
    # a class made of what an earlier one is takes that one's picks, its bounds apart
    made: dict[tuple[str | None, ...], dict[str, int]] = {}

    def pick(kind: str, f: ca.Function) -> int:
        pool = distinct["hess" if kind == "hess_gn" else kind]
        key = renamed(f, "f").serialize()
        known = [i for i, (k, _) in enumerate(pool) if k == key]
        if not known:
            pool.append((key, f if kind == "bounds" else dense_where_full(f, CSE)))
        return known[0] if known else len(pool) - 1

    for c in ocp.classes:
        made_of = _class_key(c, mode)
        if made_of not in made:
            made[made_of] = {"hess_gn": -1, **{kind: pick(kind, f) for kind, f in
                                               _needed(class_functions(c, mode)).items()}}
        uses.append({**made[made_of], "bounds": pick("bounds", c.bounds)})
    return [{kind: [f for _, f in fs] for kind, fs in distinct.items()}], uses


def _needed(functions: dict[str, ca.Function]) -> dict[str, ca.Function]:
    """The functions a class's code calls: not its bounds (placed apart), nor a Gauss-Newton
    Hessian that its jac function gives (hess_gn -1: where the kept one is not at the point,
    the glue calls jac for it; the chain's 20,155 instructions of C fewer)."""
    keeps = functions["jac"].n_out() == len(JAC_OUTPUTS) + len(GN_OUTPUTS)
    return {kind: f for kind, f in functions.items()
            if kind != "bounds" and not (kind == "hess_gn" and keeps)}


def _class_key(c: StageClass, mode: str) -> tuple[str | None, ...]:
    """What a class's eval, jac and hess functions are made of: classes that differ in their
    bounds alone (the first stage's x_current, a path constraint's include_first) share
    them, built once (the chain's derivatives took 1.4 s to build a second time)."""
    parts = [c.dynamics, c.cost, c.constraints]
    if c.composition is not None:
        parts += [c.composition.inputs, c.composition.cut]
    if mode != "exact" and c.gauss_newton is not None:
        parts.append(c.gauss_newton())
    return tuple(None if f is None else renamed(f, "f").serialize() for f in parts)


# the kinds whose outputs keep their sparsity (the bounds are dense: few, and all there), and
# each kind's most outputs
SPARSE_KINDS = ("eval", "jac", "hess")
PATTERN_WIDTH = {"eval": 3, "jac": len(JAC_OUTPUTS) + len(GN_OUTPUTS), "hess": 3}


def functions(nlp: Nlp) -> dict[str, ca.Function]:
    prefix, ocp = nlp.problem.name, nlp.stages
    (distinct,), _ = _shared(ocp, hessian_mode(nlp))
    out = {f"{kind}_{i}": renamed(f, f"{prefix}_cg_{kind}_{i}", dense=kind not in SPARSE_KINDS)
           for kind, fs in distinct.items() for i, f in enumerate(fs)}
    return out


def _offset(c: StageClass, kind: str) -> int:
    b = c.block(kind)
    return b.offset if b is not None else -1


def _count(c: StageClass, kind: str) -> int:
    b = c.block(kind)
    return b.size if b is not None else 0


def _patterns(distinct: dict[str, list[ca.Function]]) -> dict[str, Any]:
    """For every sparse kind, function and output: (offset, nonzeros, dense size), the offset
    into one table of each nonzero's place in the output's dense column-major array; and the
    room the nonzeros of one call need."""
    index: list[int] = []
    tables, room = {}, 1
    for kind in SPARSE_KINDS:
        rows = []
        for f in distinct[kind]:
            entries, needed = [], 0
            for o in range(f.n_out()):
                sp = f.sparsity_out(o)
                size = sp.size1() * sp.size2()
                entries.append(f"{{ {len(index)}, {sp.nnz()}, {size} }}")
                if sp.nnz() != size:
                    r, c = sp.get_triplet()
                    index += [int(i + j * sp.size1()) for i, j in zip(r, c, strict=True)]
                    needed += sp.nnz()
            # a jac without the Gauss-Newton blocks has their rows empty (one table width)
            entries += ["{ 0, 0, 0 }"] * (PATTERN_WIDTH[kind] - f.n_out())
            rows.append("{ " + ", ".join(entries) + " }")
            room = max(room, needed)
        tables[f"{kind}_patterns"] = ",\n  ".join(rows)
    return {**tables, "scatter_index": c_ints(index), "scatter_size": max(1, len(index)),
            "nonzeros": room}


def _reads(reads: list[list[int]]) -> dict[str, Any]:
    """The tables of the entries of ps (its input 2) that each jac function's outputs depend on:
    a hot solve compares those alone (a stage's ps stacks every parameter, x_current too)."""
    index: list[int] = []
    rows = []
    for read in reads:
        rows.append(f"{{ {len(index)}, {len(read)} }}")
        index += read
    return {"jac_reads": ",\n  ".join(rows), "reads_index": c_ints(index),
            "reads_size": max(1, len(index))}


def _read(f: ca.Function) -> list[int]:
    """The entries of ps (input 2) that f's outputs depend on."""
    return sorted({int(c) for o in range(f.n_out()) for c in f.jac_sparsity(o, 2)
                   .get_triplet()[1]})


def _kept_gauss_newton(ocp: StageOcp, distinct: dict[str, list[ca.Function]],
                       uses: list[dict[str, int]], reads: list[list[int]]) -> dict[str, Any]:
    """Which jac functions give the Gauss-Newton Hessian too, and the room each stage of
    theirs needs to keep it (Q, S, R) and the point it is at (x, u and the entries of ps
    that the function reads)."""
    gives = [int(f.n_out() > len(JAC_OUTPUTS)) for f in distinct["jac"]]
    hessians, points = [0], [0]
    for k in range(ocp.N + 1):
        c = ocp.stage(k)
        f = uses[ocp.class_of[k]]["jac"]
        keeps = gives[f]
        hessians.append(hessians[-1] + keeps * (c.nx * c.nx + c.nu * c.nx + c.nu * c.nu))
        points.append(points[-1] + keeps * (c.nx + c.nu + len(reads[f])))
    return {"jac_gn": c_ints(gives), "keeps_gn": any(gives), "gn_offset": c_ints(hessians[:-1]),
            "gn_total": max(1, hessians[-1]), "gn_point_offset": c_ints(points[:-1]),
            "gn_point_total": max(1, points[-1])}


def _fixed_nx(stage_dims: list[tuple[int, ...]]) -> int | None:
    """The one number of states of every stage, if there is one: the runtime is then compiled
    for it (IC_FIXED_NX), its loops over the states of known length."""
    sizes = {d[0] for d in stage_dims}
    return sizes.pop() if len(sizes) == 1 and min(sizes) > 0 else None


def view(nlp: Nlp, code: GeneratedCode) -> dict[str, Any]:
    ocp, N = nlp.stages, nlp.N
    mode = hessian_mode(nlp)  # once: it differentiates every objective term
    (distinct,), uses = _shared(ocp, mode)
    reads = [_read(f) for f in distinct["jac"]]
    options = options_of(nlp)
    classes, unit_x, unit_u = [], [], []
    for c, picks in zip(ocp.classes, uses, strict=True):
        unit_offsets = {"unit_x": len(unit_x), "unit_u": len(unit_u)}
        unit_x += list(c.x_scale)
        unit_u += list(c.u_scale)
        classes.append({
            "nx": c.nx, "nu": c.nu, "ng": c.ng, "nxn": c.nx_next,
            "nps": int(c.bounds.size1_in(0)), "eval": picks["eval"], "jac": picks["jac"],
            "hess": picks["hess"], "hess_gn": picks["hess_gn"], "bounds": picks["bounds"],
            "T": _offset(c, "T"), "u": _offset(c, "u"),
            "z": _offset(c, "z"), "z_next": _offset(c, "z_next"), "xc": _offset(c, "xc"),
            "n_xc": _count(c, "xc"), "xe": _offset(c, "xe"), "n_xe": _count(c, "xe"),
            "zc": _offset(c, "zc"), "n_zc": _count(c, "zc"), "points": len(c.points),
            **unit_offsets})
    stage_dims = [(ocp.stage(k).nx, ocp.stage(k).nu, ocp.stage(k).ng,
                   ocp.stage(k).nx_next, int(ocp.stage(k).bounds.size1_in(0)))
                  for k in range(N + 1)]
    L = max(1, max(nx + nu + ng for nx, nu, ng, _, _ in stage_dims))
    nps_max = max(1, max(d[4] for d in stage_dims))  # every stage gets room for the most
    groups: dict[tuple[int, ...], int] = {}
    for dims in stage_dims:
        groups[dims[:4]] = groups.get(dims[:4], 0) + 1
    nx_max = max(d[0] for d in stage_dims)
    nu_max = max(d[1] for d in stage_dims)
    doubles = " + ".join(f"{n} * IC_STAGE_DOUBLES({a}, {b}, {g}, {nn}, {nps_max}, {L})"
                         for (a, b, g, nn), n in groups.items())
    ints = " + ".join(f"{n} * IC_STAGE_INTS({a}, {b}, {g}, {nn}, {L})"
                      for (a, b, g, nn), n in groups.items())
    ps_index = [ocp.stage_parameter_index(k) for k in range(N + 1)]
    ps_offset = np.concatenate([[0], np.cumsum([len(i) for i in ps_index])]).astype(int)
    x_nominal = np.concatenate([x for x, _ in ocp.guess])
    u_nominal = np.concatenate([u for _, u in ocp.guess] + [np.zeros(0)])
    x_offset = np.concatenate([[0], np.cumsum([x.size for x, _ in ocp.guess])]).astype(int)
    u_offset = np.concatenate([[0], np.cumsum([u.size for _, u in ocp.guess])]).astype(int)
    jacs = max(picks["jac"] for picks in uses) + 1
    hesses = max(picks["hess"] for picks in uses) + 1
    evals = max(picks["eval"] for picks in uses) + 1
    bounds = max(picks["bounds"] for picks in uses) + 1
    return {
        "solver_doc": "impactc_sqp: impactc's structure-exploiting SQP (a Riccati-based QP "
                      "per iteration), hand-written C99, libm only",
        "classes": classes, "class_of": c_ints(ocp.class_of), "n_classes": len(classes),
        "unit_x": c_numbers(unit_x), "unit_x_size": max(1, len(unit_x)),
        "unit_u": c_numbers(unit_u), "unit_u_size": max(1, len(unit_u)),
        "n_jac": jacs, "n_hess": hesses, "n_eval": evals, "n_bounds": bounds,
        "stage_nx": c_ints([d[0] for d in stage_dims]),
        "stage_nu": c_ints([d[1] for d in stage_dims]),
        "stage_ng": c_ints([d[2] for d in stage_dims]),
        "nps_max": nps_max,
        "nx_max": max(1, nx_max), "nu_max": max(1, nu_max),
        "fixed_nx": _fixed_nx(stage_dims),
        "memory_doubles": f"{doubles} + IC_GLOBAL_DOUBLES({nx_max}, {nu_max}, {L})",
        "memory_ints": f"{ints} + IC_GLOBAL_INTS({nx_max}, {nu_max}, {L})",
        "ps_index": c_ints(np.concatenate(ps_index) if ps_index else []),
        "ps_offset": c_ints(ps_offset), "ps_total": max(1, int(ps_offset[-1])),
        "x_nominal": c_numbers(x_nominal), "u_nominal": c_numbers(u_nominal),
        "x_offset": c_ints(x_offset), "u_offset": c_ints(u_offset),
        "x_total": max(1, x_nominal.size), "u_total": max(1, u_nominal.size),
        "multiplier_total": max(1, sum(d[3] + d[0] + d[1] + d[2] for d in stage_dims)),
        "options": {k: c_option(v) for k, v in options.items()},
        "hessian_mode": HESSIAN_MODES[mode],
        "max_iter": int(options["max_iter"]),
        **_patterns(distinct), **_reads(reads), **_kept_gauss_newton(ocp, distinct, uses, reads),
        "runtime_files": list(RUNTIME),
        "solver_manifest": {"name": "impactc_sqp", "options": options, "hessian": mode},
        "statuses": STATUSES,
    }


_STRUCT, _DOUBLES = "_P", "_D"
BACKEND = Backend(
    name="impactc_sqp", solvers=("impactc_sqp",), stands_in=1, fits=fits, functions=functions,
    view=view, runtime=RUNTIME, slots=frozenset({"api.h", "bindings"}),
    units=tuple((f"c/backends/impactc_sqp_{u}.c.j2", f"{{name}}_{u}.c") for u in ("qp", "sqp")),
    c_api=(CFunction("prepare", "ctypes.c_int", (_STRUCT,)),
           CFunction("feedback", "ctypes.c_int", (_STRUCT,)),
           CFunction("get_stages", "ctypes.c_int", (_STRUCT, _DOUBLES)),
           CFunction("set_stages", "ctypes.c_int", (_STRUCT, _DOUBLES)),
           CFunction("set_option", "ctypes.c_int", (_STRUCT, "_S", "_REAL")),
           CFunction("get_multipliers", "ctypes.c_int", (_STRUCT, _DOUBLES))))
