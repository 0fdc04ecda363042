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

QPSOLS: dict[str, QpsolInfo] = {
    "qrqp": QpsolInfo("qrqp", True, {"print_iter": False, "print_header": False,
                                     "error_on_fail": False}),
    "osqp": QpsolInfo("osqp", True, {"error_on_fail": False,
                                     "osqp": {"verbose": False, "eps_abs": 1e-9,
                                              "eps_rel": 1e-9, "polish": True,
                                              "max_iter": 100000}}),
    "hpipm": QpsolInfo("hpipm", True, {"error_on_fail": False}),
    "daqp": QpsolInfo("daqp", True, {"error_on_fail": False}),
    "piqp": QpsolInfo("piqp", False, {"error_on_fail": False}),
    "proxqp": QpsolInfo("proxqp", False, {"error_on_fail": False}),
    "ipqp": QpsolInfo("ipqp", True, {"error_on_fail": False, "print_iter": False,
                                     "print_header": False}),
}

DEFAULT_QPSOL = "qrqp"
