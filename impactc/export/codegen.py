"""CasADi code generation: every Function a backend needs, in one C file, or two where they
are large (a make -j2 then compiles the halves side by side).

The functions are named with the problem's prefix, and each file's generator has its own
prefix for its helpers, so that two exported controllers (and two files of one) link into one
program without clashing symbols.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca

# generated functions of more instructions than this in all go to two files: the chain's
# (96,000) compile in 30 s and 13 s side by side instead of 39 s in one; a C compiler's time
# grows faster than a function's size, so the largest function alone sets the pace
SPLIT_ABOVE = 40_000


@dataclass(frozen=True)
class GeneratedCode:
    sources: tuple[str, ...]  # file names of the C files, in the output folder
    headers: tuple[str, ...]
    functions: dict[str, ca.Function]  # role -> Function (named <prefix>_cg_<role>)

    def work_sizes(self) -> dict[str, int]:
        """The largest work arrays any generated function needs."""
        return {kind: max(int(getattr(f, f"sz_{kind}")()) for f in self.functions.values())
                for kind in ("arg", "res", "iw", "w")}


def expanded(function: ca.Function) -> ca.Function:
    try:
        return function.expand()
    except RuntimeError:  # an implicit integrator (rootfinder) does not expand
        return function


def renamed(function: ca.Function, name: str, dense: bool | Sequence[bool] = True,
            options: dict[str, Any] | None = None) -> ca.Function:
    """The same function under the exported name, with dense outputs (the C side copies
    whole arrays), or with its outputs' own sparsity (the C side scatters the nonzeros), or
    one flag per output; options: the new function's (CasADi's)."""
    inputs = function.sx_in() if function.is_a("SXFunction") else function.mx_in()
    outputs = function.call(inputs)
    flags = [dense] * len(outputs) if isinstance(dense, bool) else list(dense)
    outputs = [ca.densify(o) if d else o for o, d in zip(outputs, flags, strict=True)]
    return ca.Function(name, inputs, outputs, function.name_in(), function.name_out(),
                       options or {})


def dense_where_full(function: ca.Function, options: dict[str, Any]) -> ca.Function:
    """The function with its outputs that are half full or more made dense: the C writes those
    whole, in place, where the glue would scatter their nonzeros (scattering the motor's 2 x 2
    blocks was 1.5 % of its loop's instructions). Mostly empty ones (a collocation stage's)
    keep their sparsity; an MX function (a Hessian composed of the steps') stays as it is, as
    a wrapper would call it and copy its outputs."""
    sparsity = [function.sparsity_out(o) for o in range(function.n_out())]
    dense = [2 * sp.nnz() >= sp.numel() and not sp.is_dense() for sp in sparsity]
    if not any(dense) or not function.is_a("SXFunction"):
        return function
    return renamed(function, function.name(), dense, options)


def part_name(prefix: str, part: int) -> str:
    """The generated file's name (without .c/.h) of part 0, 1, ..."""
    return f"{prefix}_casadi" + (f"_{part}" if part else "")


def generated_stems(prefix: str, directory: Path) -> list[str]:
    """The generated files' stems in an exported folder: part 0, then 1, ... while there."""
    stems = [part_name(prefix, 0)]
    while (directory / f"{part_name(prefix, len(stems))}.c").exists():
        stems.append(part_name(prefix, len(stems)))
    return stems


def _instructions(function: ca.Function) -> int:
    """An SX or MX function's instructions, with those of the functions it calls (a composed
    Hessian's step derivatives: their code is in its file); 0 for another (an nlpsol's,
    whose generated code CasADi lays out itself: it stays in the first file)."""
    if function.is_a("SXFunction") or function.is_a("MXFunction"):
        # find_functions: every function it calls, however deep, each once
        return int(function.n_instructions()) + sum(
            int(f.n_instructions()) for f in function.find_functions()
            if f.is_a("SXFunction") or f.is_a("MXFunction"))
    return 0


def parts(functions: dict[str, ca.Function]) -> list[list[str]]:
    """The functions' roles in one part, or in two of about equal instructions where they
    have more than SPLIT_ABOVE in all (the largest first, each to the lighter part)."""
    weight = {role: _instructions(f) for role, f in functions.items()}
    if sum(weight.values()) <= SPLIT_ABOVE or len(weight) < 2:
        return [list(functions)]
    groups: list[list[str]] = [[], []]
    loads = [0, 0]
    for role in sorted(weight, key=lambda r: -weight[r]):
        lighter = loads.index(min(loads))
        groups[lighter].append(role)
        loads[lighter] += weight[role]
    order = list(functions)
    return [sorted(g, key=order.index) for g in groups]


def generate(prefix: str, functions: dict[str, ca.Function], directory: Path,
             real: str = "double") -> GeneratedCode:
    """Write <prefix>_casadi.c and .h (and <prefix>_casadi_1.c and .h where the functions are
    large, see parts) into ``directory`` (no chdir, no moving files). The backend names every
    function <prefix>_cg_<role>."""
    names = []
    for part, roles in enumerate(parts(functions)):
        name = part_name(prefix, part)
        generator = ca.CodeGenerator(f"{name}.c", {
            "with_header": True, "prefix": f"{prefix}_cg{part or ''}_", "casadi_real": real,
            "casadi_int": "long long int", "verbose": False, "cpp": False})
        for role in roles:
            generator.add(functions[role])
        generator.generate(str(directory) + "/")
        names.append(name)
    return GeneratedCode(tuple(f"{n}.c" for n in names), tuple(f"{n}.h" for n in names),
                         dict(functions))
