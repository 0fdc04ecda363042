"""`impactc build`: the exported folder, written in a temporary folder and moved into place only
when everything (generation, compilation, the hello worlds) succeeded."""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from impactc.export import codegen, toolchain
from impactc.export.render import manifest, render_targets, view
from impactc.registries import TARGETS
from impactc.transcription.nlp import Nlp


@dataclass
class BuildReport:
    directory: Path
    files: dict[str, int] = field(default_factory=dict)  # name -> bytes
    generate_time: float = 0.0
    compile_time: float = 0.0
    static_memory: int = 0  # bytes of one controller's struct
    hello_world: dict[str, str] = field(default_factory=dict)

    def summary(self) -> str:
        lines = [f"built {self.directory}"]
        for name, size in sorted(self.files.items()):
            lines.append(f"  {name:32s} {size:>10,d} bytes")
        lines.append(f"generated in {self.generate_time:.2f} s"
                     + (f", compiled in {self.compile_time:.2f} s" if self.compile_time else
                        " (not compiled: --no-compile)"))
        lines.append(f"static memory of one controller: {self.static_memory:,d} bytes")
        lines.append("self-contained: yes (a C compiler and libm only)")
        return "\n".join(lines)


def build(nlp: Nlp, output: Path, source_name: str, compile_and_run: bool = True) -> BuildReport:
    codegen.exportable(nlp)  # refuse before anything is written
    output = output.resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{output.name}.", dir=output.parent))
    try:
        report = _build_into(nlp, staging, source_name, compile_and_run)
        _replace(staging, output)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    report.directory = output
    return report


def _build_into(nlp: Nlp, directory: Path, source_name: str,
                compile_and_run: bool) -> BuildReport:
    start = time.perf_counter()
    code = codegen.generate(nlp, directory)
    view_ = view(nlp, code, source_name)
    targets = [t for t in TARGETS if t == "c" or t in nlp.problem.export]
    render_targets(view_, targets, directory)
    (directory / "manifest.json").write_text(
        json.dumps(manifest(nlp, code, view_), indent=2, sort_keys=True) + "\n")
    report = BuildReport(directory, generate_time=time.perf_counter() - start)
    if compile_and_run:
        start = time.perf_counter()
        toolchain.make(directory)
        report.compile_time = time.perf_counter() - start
        for target in targets:
            for step in TARGETS[target].after_compile:
                language, output_text = AFTER_COMPILE[step](directory, nlp.problem.name)
                report.hello_world[language] = output_text
        report.static_memory = toolchain.sizeof_struct(directory, nlp.problem.name)
    report.files = {p.name: p.stat().st_size for p in sorted(directory.iterdir())
                    if p.is_file() and p.suffix != ".o"}
    return report


# the steps a target runs once the folder is compiled: (folder, name) -> (label, output)
AFTER_COMPILE = {
    "hello_world_c": lambda directory, name: ("c", toolchain.run_hello_world_c(directory, name)),
    "hello_world_python": lambda directory, name: (
        "python", toolchain.run_hello_world_python(directory, name)),
}


def _replace(staging: Path, output: Path) -> None:
    """Move the finished folder into place; an earlier output is replaced only now."""
    if output.exists():
        backup = output.with_name(f".{output.name}.old")
        shutil.rmtree(backup, ignore_errors=True)
        output.rename(backup)
        staging.rename(output)
        shutil.rmtree(backup, ignore_errors=True)
    else:
        staging.rename(output)
