"""Nlp of one scenario -> Nlp of a scenario tree (robust multi-stage MPC, as do-mpc has it).

Every scenario (leaf) is a whole copy of the problem's NLP, its own chain of stages, with the
uncertain parameters at the values of its branches; the copies share what the tree shares
through non-anticipativity rows: the controls of a node at stage k < robust_horizon are those
of the first scenario through that node. (Their states there follow: the initial state is
fixed and the dynamics and values up to the node are the same.) do-mpc shares the variables
instead; the optimum is the same, and a chain per scenario is what a structure-exploiting
solver can later take branch by branch. The objective is the mean of the scenarios'
objectives, which is do-mpc's weighting of its tree's nodes; do-mpc leaves the soft
constraints' penalties out of it (each scenario's slacks count whole).

The tree's trajectories (X, U, Z, T and the indices into w) are the first scenario's, the
nominal one when the first candidate values are the nominal ones: its u_0 is the control
every scenario applies.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from impactc.diagnostics import Diagnostic
from impactc.errors import ProblemError
from impactc.transcription.nlp import Nlp


def scenario_tree(nlp: Nlp) -> Nlp:
    tree = nlp.problem.uncertainty
    assert tree is not None
    _require_fixed_start(nlp)
    scenarios = tree.scenarios()
    S, nw = len(scenarios), nlp.nw
    w = ca.MX.sym("w", S * nw)
    parts = [w[s * nw: (s + 1) * nw] for s in range(S)]
    one = ca.Function("scenario", [nlp.w, nlp.p], [nlp.f, nlp.g])
    bounds = ca.Function("bounds", [nlp.p], [nlp.lbg, nlp.ubg, nlp.lbw, nlp.ubw])
    values = [_scenario_parameters(nlp, path) for path in scenarios]
    evaluated = [(*one(parts[s], p_s), *bounds(p_s)) for s, p_s in enumerate(values)]
    shared = _non_anticipativity(nlp, scenarios, parts)
    zeros = ca.DM.zeros(shared.shape[0])
    trajectories = ca.Function("trajectories", [nlp.w, nlp.p], [nlp.X, nlp.U, nlp.Z, nlp.T])
    X, U, Z, T = trajectories(parts[0], values[0])  # (single shooting integrates X by them)
    return replace(
        nlp, w=w, f=sum((e[0] for e in evaluated), ca.MX(0)) / S,
        g=ca.vertcat(*(e[1] for e in evaluated), shared),
        lbg=ca.vertcat(*(e[2] for e in evaluated), zeros),
        ubg=ca.vertcat(*(e[3] for e in evaluated), zeros),
        lbw=ca.vertcat(*(e[4] for e in evaluated)), ubw=ca.vertcat(*(e[5] for e in evaluated)),
        w0=np.tile(nlp.w0, S), X=X, U=U, Z=Z, T=T,
        g_equality=tuple(nlp.g_equality) * S + (True,) * shared.shape[0],
        stages=None, w_from_stages=np.zeros(0, dtype=int),
        w_scale=np.tile(nlp.w_scale, S),
        g_scale=np.concatenate([np.tile(nlp.g_scale, S), np.ones(shared.shape[0])]),
        lam_w_from_stages=np.zeros(0, dtype=int), lam_g_from_stages=np.zeros(0, dtype=int),
        lam_g_sign=np.zeros(0))


def _scenario_parameters(nlp: Nlp, path: tuple[int, ...]) -> Any:
    """p with the uncertain parameters at the scenario's values: copy k of a parameter with
    grid takes the branch of stage min(k, robust_horizon - 1)."""
    tree = nlp.problem.uncertainty
    combinations = tree.combinations()
    keep, values = np.ones(nlp.p_default.size), np.zeros(nlp.p_default.size)
    for j, (name, _) in enumerate(tree.parameters):
        index = nlp.p_index[name][:, 0]
        for k, entry in enumerate(index):
            keep[entry] = 0.0
            values[entry] = combinations[path[min(k, len(path) - 1)]][j]
    return keep * nlp.p + values


def _non_anticipativity(nlp: Nlp, scenarios: list[tuple[int, ...]], parts: list[Any]) -> Any:
    """u_k of every scenario minus that of the first scenario through the same node, for
    the nodes at stages k < robust_horizon (the root's u_0 is everyone's)."""
    rows = []
    for k in range(min(nlp.problem.uncertainty.robust_horizon, nlp.N)):
        controls = nlp.u_index[k].tolist()
        for _, group in itertools.groupby(range(len(scenarios)),
                                          key=lambda s: scenarios[s][:k]):
            first, *others = list(group)
            rows += [parts[s][controls] - parts[first][controls] for s in others]
    return ca.vertcat(ca.MX(0, 1), *rows)


def _require_fixed_start(nlp: Nlp) -> None:
    """The scenarios share their states at the shared nodes only when x_0 is fixed (an
    `at: t0` equality x == parameter becomes equal bounds of x_0)."""
    start = nlp.x_index[0].tolist()
    gap = ca.Function("gap", [nlp.p], [nlp.lbw[start] - nlp.ubw[start]])
    rng = np.random.default_rng(0)
    probes = [nlp.p_default, nlp.p_default + rng.standard_normal(nlp.p_default.size)]
    if any(np.any(np.asarray(gap(p)) != 0) for p in probes) or min(start, default=0) < 0:
        problem = nlp.problem
        raise ProblemError([Diagnostic(problem.uncertainty.position, "a scenario tree needs "
                                       "the initial state fixed, as MPC has it: add {at: t0, "
                                       "expr: x == x0} with a parameter x0")])
