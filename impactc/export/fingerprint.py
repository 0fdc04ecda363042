"""What a build depends on, for up-to-date builds and make's dependency files.

A build's fingerprint hashes everything that shapes the exported folder: impactc's version and
its own code (templates, runtime), the problem as checked (overrides included), the content of
every file it was read from, whether it is compiled, and the compiler that compiles it."""

from __future__ import annotations

import functools
import hashlib
import os
import subprocess
from pathlib import Path

from impactc import __version__
from impactc.frontend.problem import Problem


@functools.cache
def code_hash() -> str:
    """impactc's own code that shapes an export: a changed template or runtime file changes it,
    even within one version."""
    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.suffix in (".py", ".j2", ".c", ".h") and path.is_file():
            digest.update(path.relative_to(package).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.cache
def compiler_identity() -> str:
    compiler = os.environ.get("CC") or "cc"
    try:
        version = subprocess.run([*compiler.split(), "--version"], capture_output=True,
                                 text=True, timeout=30).stdout.splitlines()[:1]
    except (OSError, subprocess.TimeoutExpired):
        version = ["none"]
    return f"{compiler} {os.environ.get('CFLAGS', '')} {' '.join(version)}"


def fingerprint(problem: Problem, compiled: bool) -> str:
    digest = hashlib.sha256()
    for part in (__version__, code_hash(), problem.source_hash, repr(problem.method),
                 repr(problem.solver), repr(problem.export), problem.precision, problem.machine,
                 str(compiled),
                 compiler_identity() if compiled else ""):
        digest.update(part.encode())
    for name in problem.inputs:
        digest.update(name.encode())
        try:
            digest.update(Path(name).read_bytes())
        except OSError:
            digest.update(b"(unreadable)")
    return digest.hexdigest()


# characters make cannot hold in a file name of a rule, whatever the escaping
UNMAKEABLE = ("\n", "\r", "\t", ";", "=", "\\")


def unmakeable(names: tuple[str, ...]) -> list[str]:
    """The names a make rule cannot name."""
    return [n for n in names if any(c in n for c in UNMAKEABLE)]


def depfile_text(target: str, inputs: tuple[str, ...]) -> str:
    """A make rule in gcc's -MD -MP form: the target on its inputs, and an empty rule per
    input, so that a deleted input does not stop make. Spaces, '#', ':' are escaped, '$'
    doubled, and '%' escaped where a name is a target (a pattern there); the names make
    cannot hold (unmakeable) are the caller's to refuse."""
    def escape(name: str, is_target: bool = False) -> str:
        text = name.replace("$", "$$").replace(" ", "\\ ").replace("#", "\\#") \
            .replace(":", "\\:")
        return text.replace("%", "\\%") if is_target else text
    lines = [f"{escape(target, True)}: {' '.join(escape(i) for i in inputs)}", ""]
    lines += [f"{escape(i, True)}:" for i in inputs] + [""]
    return "\n".join(lines)
