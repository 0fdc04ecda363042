"""The vocabularies of impactc, one registry each: methods, integrators, solvers, QP solvers,
export targets and the C API's pools.

Plain data at the bottom of the package: the front end checks names against them, the command
line offers their names as choices, the transcription, the solvers and the exporter map the
same names to their implementations, and a test checks that the JSON Schema's enums agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class SolverInfo:
    name: str
    accepts: str  # "nlp" | "qp"
    codegen: bool  # CasADi can generate it as self-contained C
    backend: str  # "nlpsol" | "conic" | "clarabel" | "piqp" | "compiled" (the exported C)
    options: dict[str, Any] = field(default_factory=dict)
    note: str = ""
    # the solver's own statuses of success; any other is a failure, whatever the residuals
    success: tuple[str, ...] = ()
    takes_qpsol: bool = False  # an SQP over a QP solver of QPSOLS (qpsol, qpsol_options)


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
    # impactc's own SQP: exported as C; in Python it runs that C (compiled once per problem)
    "impactc_sqp": SolverInfo("impactc_sqp", "nlp", True, "compiled",
                              note="impactc's structure-exploiting SQP, a Riccati-based QP",
                              success=("solved",)),
    # impactc's loop of single sqpmethod steps ends when a step changes nothing
    "sqpmethod": SolverInfo("sqpmethod", "nlp", True, "nlpsol", _QUIET_SQP,
                            success=("no_step_taken",), takes_qpsol=True),
    "ipopt": SolverInfo("ipopt", "nlp", False, "nlpsol",
                        {"print_time": False, "error_on_fail": False,
                         # bounds held exactly (ipopt relaxes them by 1e-8 relative else,
                         # and a control at 10 would come back as 10.0000001)
                         "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10,
                                   "bound_relax_factor": 0}},
                        success=("Solve_Succeeded", "Solved_To_Acceptable_Level")),
    "fatrop": SolverInfo("fatrop", "nlp", False, "nlpsol",
                         {"print_time": False, "error_on_fail": False,
                          "structure_detection": "auto", "fatrop": {"print_level": 0}},
                         success=("0",)),
    "qrqp": SolverInfo("qrqp", "qp", True, "conic",
                       {"print_iter": False, "print_header": False, "error_on_fail": False},
                       success=("success",)),
    "osqp": SolverInfo("osqp", "qp", True, "conic",
                       {"error_on_fail": False,
                        "osqp": {"verbose": False, "eps_abs": 1e-10, "eps_rel": 1e-10,
                                 "polish": True, "max_iter": 100000}},
                       success=("solved",)),
    "clarabel": SolverInfo("clarabel", "qp", False, "clarabel", success=("Solved",)),
    "piqp": SolverInfo("piqp", "qp", False, "piqp", success=("PIQP_SOLVED",)),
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


def default_solver(method: str | None) -> str:
    """The solver of a file that names none: impactc's own SQP, the one that is exported; it
    needs stage states, which single shooting does not keep."""
    return "sqpmethod" if method == "single_shooting" else "impactc_sqp"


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
    if info.takes_qpsol:
        qp = QPSOLS[config.qpsol or DEFAULT_QPSOL]
        options = _merge({"qpsol": qp.name, **qp.sqp_options,
                          "qpsol_options": _merge(qp.options, config.qpsol_options)}, options)
    return options


@dataclass(frozen=True)
class MethodInfo:
    name: str
    uses: tuple[str, ...]  # the method keys besides type and N that it reads
    description: str


METHODS: dict[str, MethodInfo] = {
    "multiple_shooting": MethodInfo("multiple_shooting", ("integrator", "steps", "degree",
                                                          "scheme"),
                                    "x_k, z_k, u_k per stage; gaps x_{k+1} - F(x_k, u_k) = 0"),
    "single_shooting": MethodInfo("single_shooting", ("integrator", "steps", "degree", "scheme"),
                                  "x_0, z_k, u_k; the states follow by integration"),
    "direct_collocation": MethodInfo("direct_collocation", ("degree", "scheme"),
                                     "also the states at the collocation points"),
}

INTEGRATORS: dict[str, str] = {
    "rk4": "the classic Runge-Kutta method of order 4",
    "euler": "explicit Euler",
    "collocation": "an implicit collocation step solved by Newton (needed for algebraic states)",
}

COLLOCATION_SCHEMES = ("radau", "legendre")


@dataclass(frozen=True)
class TargetInfo:
    name: str
    templates: tuple[tuple[str, str], ...]  # (template, output file); {name}, {class_name}
    extras: tuple[str, ...] = ()  # files written by code rather than a template
    after_compile: tuple[str, ...] = ()  # steps run once the folder is compiled


TARGETS: dict[str, TargetInfo] = {
    "c": TargetInfo("c", (("c/config.h.j2", "{name}_config.h"),
                          ("c/api.h.j2", "{name}.h"), ("c/api.c.j2", "{name}.c"),
                          ("c/hello_world.c.j2", "hello_world_{name}.c"),
                          ("c/Makefile.j2", "Makefile"), ("c/CMakeLists.txt.j2", "CMakeLists.txt"),
                          ("docs/README.md.j2", "README.md")),
                    after_compile=("hello_world_c",)),
    "python": TargetInfo("python", (("python/bindings.py.j2", "{name}.py"),
                                    ("python/hello_world.py.j2", "hello_world_{name}.py")),
                         after_compile=("hello_world_python",)),
    "simulink": TargetInfo("simulink", (
        ("simulink/mpc_sfunction.c.j2", "{name}_sfunction.c"),
        ("simulink/plant_sfunction.c.j2", "{name}_plant_sfunction.c"),
        ("simulink/cost_sfunction.c.j2", "{name}_cost_sfunction.c"),
        ("simulink/build_sfunction.m.j2", "build_{name}_sfunction.m")), extras=("slx",)),
    "matlab": TargetInfo("matlab", (("matlab/mex.c.j2", "{name}_mex.c"),
                                    ("matlab/class.m.j2", "{class_name}.m"),
                                    ("matlab/build_mex.m.j2", "build_{name}_mex.m"),
                                    ("matlab/hello_world.m.j2", "hello_world_{name}.m"))),
    # FMI co-simulation units of the controller: packed once the folder is compiled (build.py)
    "fmu": TargetInfo("fmu", (("fmu/fmi3.c.j2", "{name}_fmi3.c"),)),
    "fmu2": TargetInfo("fmu2", (("fmu/fmi2.c.j2", "{name}_fmi2.c"),)),
}
# what a problem file that names no export gets: the FMUs are asked for
DEFAULT_TARGETS = ("c", "python", "simulink", "matlab")
# the targets whose code follows the controller's real type (the others pass doubles)
SINGLE_PRECISION_TARGETS = ("c", "python")
PRECISIONS = ("double", "single")


@dataclass(frozen=True)
class MachineInfo:
    """A machine the exported C is compiled for, with Debian's cross toolchain."""
    name: str
    compiler: str  # the C compiler's command
    package: str  # the Debian package(s) that install it
    flags: tuple[str, ...]  # what the compiler needs for the machine
    bare_metal: bool  # no OS: newlib, semihosting, the package's startup and linker script
    qemu: tuple[str, ...]  # the command that runs a program of it (the program appended)
    description: str


_CORTEX_M = ("-mthumb", "-mfloat-abi=hard")
MACHINES: dict[str, MachineInfo] = {
    "native": MachineInfo("native", "cc", "gcc", (), False, (), "this machine"),
    "armhf": MachineInfo("armhf", "arm-linux-gnueabihf-gcc",
                         "gcc-arm-linux-gnueabihf libc6-dev-armhf-cross",
                         (), False, ("qemu-arm", "-L", "/usr/arm-linux-gnueabihf"),
                         "ARM Linux, hard float (a Raspberry Pi, a BeagleBone)"),
    "cortex-m7": MachineInfo("cortex-m7", "arm-none-eabi-gcc",
                             "gcc-arm-none-eabi libnewlib-arm-none-eabi",
                             ("-mcpu=cortex-m7", "-mfpu=fpv5-d16", *_CORTEX_M), True,
                             ("qemu-system-arm", "-M", "mps2-an500"),
                             "Cortex-M7 with a double-precision FPU (QEMU's MPS2 AN500)"),
    "cortex-m4f": MachineInfo("cortex-m4f", "arm-none-eabi-gcc",
                              "gcc-arm-none-eabi libnewlib-arm-none-eabi",
                              ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", *_CORTEX_M), True,
                              ("qemu-system-arm", "-M", "mps2-an386"),
                              "Cortex-M4F, a single-precision FPU (QEMU's MPS2 AN386)"),
}


@dataclass(frozen=True)
class PoolInfo:
    name: str
    writable: bool
    description: str


POOLS: dict[str, PoolInfo] = {p.name: p for p in (
    PoolInfo("p", True, "all parameters; id picks one parameter by name"),
    PoolInfo("x_current", True, "the measured state"),
    PoolInfo("x_initial_guess", True, "the states' start for the next cold start"),
    PoolInfo("u_initial_guess", True, "the controls' start for the next cold start"),
    PoolInfo("z_initial_guess", True, "the algebraic states' start"),
    PoolInfo("x_opt", False, "the states of the last solution"),
    PoolInfo("u_opt", False, "the controls of the last solution"),
    PoolInfo("z_opt", False, "the algebraic states of the last solution"),
    PoolInfo("T", True, "the horizon length"),
)}
