"""Mutants of the example problems, for the fuzz test (test_fuzz.py, a fixed seed) and for
`make fuzz` (python tests/fuzz.py COUNT SEED: more of them, each in a child process with a
time and memory limit).

A mutant is an example changed at one place: a value replaced by one of another type or an
absurd size, a key deleted or misspelt, an expression garbled, a line deleted, duplicated or
cut. `impactc check` must answer every one with exit 0 or 1 and positioned diagnostics.
"""

from __future__ import annotations

import random
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
SEEDS = sorted((ROOT / "problems").glob("*.yaml"))

VALUES: list[Any] = [
    0, -1, 1, 2 ** 31, 2 ** 63, 10 ** 12, 0.5, -0.0, 1e308, -1e308, float("nan"),
    float("inf"), float("-inf"), True, None, "", "x", "1/0", "x/0", "__import__('os')",
    "x**x**x**x", "(((", "sin(", "a" * 300, "x[100]", "vertcat()", "1e999", "lambda: 0",
    "x.__class__", "[1, 2]", "x == x", "-10 <= 10", "\n", "\t", "é", [], [1], [[1, 2], [3]],
    [[[[[]]]]], {}, {"a": 1}, {"file": "missing.yaml"}, {"free": True}, [None] * 50,
    # numbers no double or C int holds, and a model's consent to run native code
    10 ** 400, 3_000_000_000, "Infinity", "1e400", {"native": True},
    {"file": "/proc/self/pagemap"}, {"type": "fmu", "file_name": "x.fmu"},
]
EXPRESSION_EDITS = ["+", "*", "**", "(", ")", "[", "]", ",", ".", "@", "==", "<=", "x", "1e400",
                    "/0", "__", "'", '"', " ", "T", "t", "sumsqr(", "if", "not"]


class _Dumper(yaml.SafeDumper):
    """Writes a repeated value out each time (no '&' and '*', which the loader refuses)."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def _paths(node: Any, path: tuple = ()) -> list[tuple]:
    found = [path]
    if isinstance(node, dict):
        for key, value in node.items():
            found += _paths(value, path + (key,))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            found += _paths(value, path + (i,))
    return found


def _get(node: Any, path: tuple) -> Any:
    for key in path:
        node = node[key]
    return node


def _mutate_data(data: Any, rng: random.Random) -> Any:
    paths = [p for p in _paths(data) if p]
    if not paths:
        return data
    path = rng.choice(paths)
    parent, key = _get(data, path[:-1]), path[-1]
    kind = rng.random()
    if kind < 0.45:
        parent[key] = rng.choice(VALUES)
    elif kind < 0.6 and isinstance(parent, dict):
        del parent[key]
    elif kind < 0.7 and isinstance(parent, dict) and isinstance(key, str) and key:
        i = rng.randrange(len(key))
        parent[key[:i] + key[i + 1:] + rng.choice("abcxyz_")] = parent.pop(key)
    elif isinstance(parent[key], str):
        text, edit = parent[key], rng.choice(EXPRESSION_EDITS)
        i = rng.randrange(len(text) + 1)
        parent[key] = text[:i] + edit + text[i + rng.randrange(3):]
    else:
        parent[key] = [parent[key]] * rng.choice([2, 3, 1000])
    return data


def _mutate_text(text: str, rng: random.Random) -> str:
    lines = text.splitlines(keepends=True)
    kind = rng.random()
    i = rng.randrange(len(lines))
    if kind < 0.3:
        del lines[i]
    elif kind < 0.5:
        lines.insert(i, lines[rng.randrange(len(lines))])
    elif kind < 0.65:
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind < 0.8:
        line = lines[i]
        k = rng.randrange(len(line) + 1)
        lines[i] = line[:k] + rng.choice(":-[]{}&*!|>%@`'\"#\t ,?") + line[k:]
    else:
        return text[:rng.randrange(len(text) + 1)]
    return "".join(lines)


def mutants(count: int, seed: int) -> list[tuple[str, str]]:
    """(name, text) of ``count`` mutants, the same for the same seed."""
    rng = random.Random(seed)
    originals = [(p, p.read_text()) for p in SEEDS]
    out = []
    for n in range(count):
        path, text = rng.choice(originals)
        if rng.random() < 0.6:
            data = yaml.safe_load(text)
            text = yaml.dump(_mutate_data(data, rng), Dumper=_Dumper, sort_keys=False,
                             width=1000, allow_unicode=True)
        else:
            text = _mutate_text(text, rng)
        out.append((f"{path.stem}_{n}", text))
    return out


def main() -> int:
    """make fuzz: each mutant checked by `impactc check` in a child process, 20 s and 2 GB."""
    import resource
    import subprocess
    import tempfile

    count = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    bad = 0
    with tempfile.TemporaryDirectory() as scratch:
        (Path(scratch) / "models").symlink_to(ROOT / "problems" / "models")
        for name, text in mutants(count, seed):
            path = Path(scratch) / f"{name}.yaml"
            path.write_text(text)
            try:
                result = subprocess.run([sys.executable, "-m", "impactc", "check", str(path)],
                                        capture_output=True, text=True, timeout=20,
                                        preexec_fn=limit)
                ok = result.returncode in (0, 1) and "Traceback" not in result.stderr and \
                    "internal error" not in result.stderr
                detail = result.stderr[-400:]
            except subprocess.TimeoutExpired:
                ok, detail = False, "timed out after 20 s"
            if not ok:
                bad += 1
                kept = ROOT / "fuzz-failures" / f"{name}.yaml"
                kept.parent.mkdir(exist_ok=True)
                kept.write_text(text)
                print(f"FAIL {name}: {detail}", flush=True)
    print(f"{count} mutants, seed {seed}: {bad} failures")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
