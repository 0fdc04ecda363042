"""Compiling for a machine other than this one, and running there: Debian's cross toolchains
and QEMU (registries.MACHINES), and what a controller takes on the machine: flash, RAM and the
worst-case stack of a solve.

The stack comes from gcc's own call graph (-fcallgraph-info=su, one .ci file per object, which
the folder's Makefile asks for on the cross targets): the deepest path from <name>_solve,
every frame's static size summed. The solver calls the problem's functions through a struct of
function pointers (glue_*); an indirect call counts as the deepest of those.
"""

from __future__ import annotations

import re
import shutil
import statistics
import tempfile
from dataclasses import dataclass
from pathlib import Path

from impactc.errors import EnvironmentProblem
from impactc.export.toolchain import hello_steps, run
from impactc.registries import MachineInfo

# where QEMU's MPS2 boards take their program: semihosting for the output and the exit code,
# one instruction per nanosecond of the board's time (its timer then counts instructions)
MPS2_RUN = ("-nographic", "-semihosting", "-icount", "shift=0", "-kernel")


def require_toolchain(machine: MachineInfo) -> None:
    """The machine's compiler is installed, or an exit 2 naming the Debian package."""
    if shutil.which(machine.compiler) is None:
        raise EnvironmentProblem(f"--target {machine.name} needs '{machine.compiler}', which "
                                 f"is not installed: apt-get install {machine.package}")


def make_arguments(machine: MachineInfo) -> list[str]:
    """What `make` is given in the folder: the machine, and QEMU's board on bare metal."""
    return [f"TARGET={machine.name}"] + (["BOARD=mps2"] if machine.bare_metal else [])


def qemu_prefix(machine: MachineInfo) -> list[str] | None:
    """The command that runs a program of the machine here (the program appended), or None
    where QEMU is not installed."""
    if not machine.qemu or shutil.which(machine.qemu[0]) is None:
        return None
    return [*machine.qemu, *(MPS2_RUN if machine.bare_metal else ())]


def qemu_package(machine: MachineInfo) -> str:
    return "qemu-system-arm" if machine.bare_metal else "qemu-user"


def instructions(hello_world_output: str) -> tuple[int, int] | None:
    """(the first solve's, the median later solve's) instructions, from a hello world run
    under -icount shift=0 (its microseconds times 1000)."""
    times = [s.microseconds for s in hello_steps(hello_world_output)]
    if not times:
        return None
    later = times[1:] or times
    return round(times[0] * 1000), round(statistics.median(later) * 1000)


@dataclass(frozen=True)
class Footprint:
    """What one controller takes on the machine, in bytes."""
    flash: int  # code and constants (text, rodata) and the initial values of data
    ram: int  # data and bss (on bare metal the controller's struct is in bss)
    controller: int  # sizeof(<name>_struct)
    stack: int  # the worst-case stack of <name>_solve
    stack_path: tuple[str, ...]  # its deepest call chain

    def lines(self, machine: MachineInfo) -> list[str]:
        chain = " > ".join(self.stack_path[:6]) + (" > ..." if len(self.stack_path) > 6 else "")
        return [f"on {machine.name} ({machine.description}):",
                f"  flash (text + rodata + data)    {self.flash:>10,d} bytes",
                f"  RAM (data + bss)                {self.ram:>10,d} bytes",
                f"  the controller's struct         {self.controller:>10,d} bytes",
                f"  stack of a solve, worst case    {self.stack:>10,d} bytes ({chain})"]


def footprint(directory: Path, name: str, machine: MachineInfo) -> Footprint:
    text, data, bss = _library_sizes(directory, name, machine)
    stack, path = worst_stack(directory, f"{name}_solve")
    return Footprint(text + data, data + bss, struct_size(directory, name, machine), stack,
                     tuple(path))


def _tool(machine: MachineInfo, tool: str) -> str:
    return machine.compiler.removesuffix("gcc") + tool if machine.name != "native" else tool


def _library_sizes(directory: Path, name: str, machine: MachineInfo) -> tuple[int, int, int]:
    out = run([_tool(machine, "size"), "-t", f"lib{name}.a"], directory)
    total = [line.split() for line in out.splitlines() if line.rstrip().endswith("(TOTALS)")]
    text, data, bss = (int(v) for v in total[0][:3])
    return text, data, bss


def struct_size(directory: Path, name: str, machine: MachineInfo) -> int:
    """sizeof(<name>_struct) as the machine's compiler has it: an object of that size,
    compiled (not run: it may be another machine's), measured by nm."""
    compiler = machine.compiler if machine.name != "native" else "cc"
    with tempfile.TemporaryDirectory() as scratch:
        probe = Path(scratch) / "probe.c"
        probe.write_text(f'#include "{name}.h"\nchar impactc_probe[sizeof({name}_struct)];\n')
        obj = Path(scratch) / "probe.o"
        run([compiler, *machine.flags, "-std=c99", f"-I{directory}", "-c", "-o", str(obj),
             str(probe)], directory)
        out = run([_tool(machine, "nm"), "-S", str(obj)], directory)
    for line in out.splitlines():
        parts = line.split()
        if parts and parts[-1] == "impactc_probe":
            return int(parts[1], 16)
    raise EnvironmentProblem(f"nm did not list the probe's size: {out.strip()}")


_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*\\n(\d+) bytes')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
INDIRECT = "__indirect_call"


def call_graph(directory: Path) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Every function's frame (bytes) and callees, from the folder's .ci files; a static
    function is named file.c:function there."""
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    for path in sorted(directory.glob("*.ci")):
        text = path.read_text()
        for title, size in _NODE.findall(text):
            frames[title] = int(size)
        for source, target in _EDGE.findall(text):
            calls.setdefault(source, set()).add(target)
    return frames, calls


def worst_stack(directory: Path, root: str) -> tuple[int, list[str]]:
    """The deepest stack from root: (bytes, the call chain); 0 and [] without a call graph."""
    frames, calls = call_graph(directory)
    if root not in frames:
        return 0, []
    through_pointers = sorted(f for f in frames if f.split(":")[-1].startswith("glue_"))
    best: dict[str, tuple[int, list[str]]] = {}

    def deepest(function: str, active: frozenset[str]) -> tuple[int, list[str]]:
        if function in best:
            return best[function]
        if function in active:  # recursion: the runtime has none, and says so in a test
            raise EnvironmentProblem(f"the call graph recurses through {function}")
        callees = set()
        for callee in calls.get(function, ()):
            callees |= set(through_pointers) if callee == INDIRECT else {callee}
        below = [deepest(c, active | {function}) for c in sorted(callees) if c in frames]
        depth, chain = max(below, default=(0, []), key=lambda d: d[0])
        best[function] = (frames[function] + depth, [function.split(":")[-1], *chain])
        return best[function]

    return deepest(root, frozenset())
