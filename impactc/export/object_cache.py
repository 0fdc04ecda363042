"""The solver's own translation units, compiled once: their objects kept in the user's cache.

A backend's units (impactc_sqp's QP and SQP, `Backend.units`) depend on the runtime, the
controller's name and configuration, never on its problem: a rebuild after a change of the
model, the weights or N compiles them exactly as before (the cart pendulum's QP and SQP are
two thirds of its compilation). So an object is kept under a key of everything that makes it
(the compile command as the folder's Makefile gives it, the compiler's version, the unit's
source and every file of the folder it includes) and, where the key matches, copied into the
next folder before make runs, newer than its sources, so that make takes it as built. The
folder stays self-contained: `make clean && make` compiles the same object from its sources.
Only builds for this machine use it; a unit whose command names a header of the user's
(IMPACTC_USER_CONFIG), whose contents the key would not see, is always compiled."""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import tempfile
from pathlib import Path

from impactc.export.user_cache import cache_root

# the objects kept: a few per controller (its QP and SQP, per precision); the oldest go first
KEPT = 128
# what a unit's source includes from its folder, besides itself: the configuration and the
# runtime (impactc_*), copied as is
_INCLUDED = ("{name}_config.h", "impactc_*.[ch]")


def _folder() -> Path:
    return cache_root() / "objects"


def _output(command: list[str], directory: Path | None = None) -> str | None:
    """A command's output; None where it is not there or fails (then nothing is cached, and
    make reports what is missing)."""
    try:
        result = subprocess.run(command, cwd=directory, capture_output=True, text=True,
                                timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return result.stdout if result.returncode == 0 else None


def _commands(directory: Path, objects: list[str]) -> dict[str, str]:
    """Each object's compile command, as `make` would run it in the folder (-n: nothing runs)."""
    output = _output(["make", "-n", "-B", *objects], directory)
    if output is None:
        return {}
    commands = {}
    for line in output.splitlines():
        for obj in objects:
            if re.search(rf"-o {re.escape(obj)}(\s|$)", line):
                commands[obj] = line.strip()
    return commands


def _compiler_version(command: str) -> str:
    """What the command's compiler says of its version: every word before the first flag
    (so that a wrapper's compiler is asked, `ccache gcc --version`)."""
    words = command.split()
    compiler = words[:next((i for i, w in enumerate(words) if w.startswith("-")), len(words))]
    return (_output([*compiler, "--version"]) or "") if compiler else ""


def _keys(directory: Path, name: str, units: list[str]) -> dict[str, str]:
    """unit object -> its key; a unit that cannot be keyed is left out (always compiled)."""
    objects = [f"{Path(u).stem}.o" for u in units]
    commands = _commands(directory, objects)
    if not commands:
        return {}
    version = _compiler_version(next(iter(commands.values())))
    if not version:
        return {}
    included = sorted({p for pattern in _INCLUDED
                       for p in directory.glob(pattern.format(name=name))})
    common = hashlib.sha256(version.encode())
    for path in included:
        common.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    keys = {}
    for unit, obj in zip(units, objects, strict=True):
        command = commands.get(obj)
        if command is None or "IMPACTC_USER_CONFIG" in command:
            continue
        key = common.copy()
        key.update(command.encode() + b"\0" + (directory / unit).read_bytes())
        keys[obj] = key.hexdigest()
    return keys


def restore(directory: Path, name: str, units: list[str]) -> tuple[dict[str, str], list[str]]:
    """Copy the kept objects of ``units`` (C files in ``directory``) into it: every keyed
    unit object's key (for store), and the objects copied in (make will not compile them)."""
    keys, reused = _keys(directory, name, units), []
    for obj, key in keys.items():
        kept = _folder() / f"{key}.o"
        try:
            data = kept.read_bytes()
        except OSError:
            continue
        (directory / obj).write_bytes(data)  # now: newer than the sources just written
        os.utime(kept)  # used: the last to go
        reused.append(obj)
    return keys, reused


def store(directory: Path, keys: dict[str, str]) -> None:
    """Keep the objects make compiled; where the cache cannot be written, nothing is kept."""
    folder = _folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for obj, key in keys.items():
            kept = folder / f"{key}.o"
            if kept.exists() or not (directory / obj).exists():
                continue
            # written whole, then renamed: a build beside this one never reads half a file
            with tempfile.NamedTemporaryFile(dir=folder, delete=False) as part:
                part.write((directory / obj).read_bytes())
            os.replace(part.name, kept)
        _prune(folder)
    except OSError:
        return


def _prune(folder: Path) -> None:
    objects = sorted(folder.glob("*.o"), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in objects[KEPT:]:
        old.unlink(missing_ok=True)
