"""The solver registry: what each solver accepts, its defaults, and whether it exports to C."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class SolverInfo:
    name: str
    accepts: str  # "nlp" | "qp"
    codegen: bool  # CasADi can generate it as self-contained C
    backend: str  # "nlpsol" | "conic" | "clarabel" | "piqp"
    options: dict[str, Any] = field(default_factory=dict)
    note: str = ""


@dataclass(frozen=True)
class QpsolInfo:
    name: str
    codegen: bool
    options: dict[str, Any] = field(default_factory=dict)
    sqp_options: dict[str, Any] = field(default_factory=dict)  # what sqpmethod needs with it
    note: str = ""


_QUIET_SQP = {"print_header": False, "print_iteration": False, "print_time": False,
              "print_status": False, "error_on_fail": False}

SOLVERS: dict[str, SolverInfo] = {
    "sqpmethod": SolverInfo("sqpmethod", "nlp", True, "nlpsol", _QUIET_SQP),
    "ipopt": SolverInfo("ipopt", "nlp", False, "nlpsol",
                        {"print_time": False, "error_on_fail": False,
                         "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}}),
    "fatrop": SolverInfo("fatrop", "nlp", False, "nlpsol",
                         {"print_time": False, "error_on_fail": False,
                          "structure_detection": "auto", "fatrop": {"print_level": 0}}),
    "qrqp": SolverInfo("qrqp", "qp", True, "conic",
                       {"print_iter": False, "print_header": False, "error_on_fail": False}),
    "osqp": SolverInfo("osqp", "qp", True, "conic",
                       {"error_on_fail": False,
                        "osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10,
                                 "polish": True, "max_iter": 100000}}),
    "clarabel": SolverInfo("clarabel", "qp", False, "clarabel"),
    "piqp": SolverInfo("piqp", "qp", False, "piqp"),
}

_QUIET_QP = {"error_on_fail": False}
QPSOLS: dict[str, QpsolInfo] = {
    "qrqp": QpsolInfo("qrqp", True, {**_QUIET_QP, "print_iter": False, "print_header": False}),
    "osqp": QpsolInfo("osqp", False, {**_QUIET_QP, "osqp": {
        "verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "polish": True,
        "max_iter": 100000}}, note="needs convex QP subproblems (a convex objective and "
        "linear constraints); it fails on an indefinite Hessian"),
    # hpipm finds the stage structure itself in our stage-wise ordering of w and g
    "hpipm": QpsolInfo("hpipm", False, _QUIET_QP),
    # daqp is a dual active-set method: it needs a positive definite Hessian
    "daqp": QpsolInfo("daqp", False, _QUIET_QP,
                      {"convexify_strategy": "eigen-clip", "convexify_margin": 1e-4},
                      note="the Hessian is convexified (eigenvalues clipped at 1e-4), which "
                      "slows convergence on nonconvex problems"),
    "piqp": QpsolInfo("piqp", False, _QUIET_QP),
    "proxqp": QpsolInfo("proxqp", False, {**_QUIET_QP, "proxqp": {"eps_abs": 1e-9}},
                        note="slow on some nonlinear problems"),
    # ipqp's default LDL factorization breaks down on the KKT systems of nonconvex steps
    "ipqp": QpsolInfo("ipqp", False, {**_QUIET_QP, "print_iter": False, "print_header": False,
                                     "print_info": False, "linear_solver": "qr"}),
}

DEFAULT_QPSOL = "qrqp"


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Nested dictionaries merged: the user's options win, plugin sub-dicts are combined."""
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def solver_options(config: Any, nlp: Any) -> dict[str, Any]:
    """The options the solver is created with: our defaults, then the file's options."""
    info = SOLVERS[config.name]
    options = _merge(info.options, config.options)
    if config.name == "fatrop":
        options = _merge({"equality": list(nlp.g_equality)}, options)
    if config.name == "sqpmethod":
        qp = QPSOLS[config.qpsol or DEFAULT_QPSOL]
        options = _merge({"qpsol": qp.name, **qp.sqp_options,
                          "qpsol_options": _merge(qp.options, config.qpsol_options)}, options)
    return options


def qp_backends() -> dict[str, Any]:
    from impactc.qp_backends import ClarabelBackend, PiqpBackend
    return {"clarabel": ClarabelBackend, "piqp": PiqpBackend}
