"""The exported C solver: time per step over a warm-started closed loop, build time, code size.

Run by `make bench`; writes benchmarks/RESULTS.md (with IMPACT's export of the same problems
side by side when bench_impact.py can run it). Not a test: numbers depend on the machine.
"""

from __future__ import annotations

import datetime
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
PROBLEMS = ("motor", "cart_pendulum")
STEPS = 300
REPEAT = 5


def sh(command: list[str], cwd: Path) -> str:
    return subprocess.run(command, cwd=cwd, check=True, capture_output=True, text=True).stdout


def build(problem: str, qpsol: str, out: Path) -> dict:
    start = time.perf_counter()
    sh([sys.executable, "-m", "impactc", "build", f"problems/{problem}.yaml", "-o", str(out),
        "--qpsol", qpsol], ROOT)
    build_time = time.perf_counter() - start
    code = sum((out / f).stat().st_size for f in (f"{problem}.c", f"{problem}_casadi.c"))
    exe = out / "timing"
    sh(["cc", "-O2", "-std=c99", f"-DPREFIX={problem}", f'-DHEADER="{problem}.h"', f"-I{out}",
        f"-I{HERE}", "-o", str(exe), str(HERE / "closed_loop_timing.c"),
        str(out / f"lib{problem}.a"),
        "-lm"], out)
    timing = {}
    for mode in ("", "ftz"):
        runs = []
        for _ in range(REPEAT):  # a shared machine is noisy: the best of a few runs
            words = sh([str(exe), str(STEPS), mode], out).split()
            runs.append(dict(zip(words[::2], map(float, words[1::2]), strict=True)))
        timing[mode or "plain"] = min(runs, key=lambda r: r["median_us"])
    return {"problem": problem, "qpsol": qpsol, "build_s": build_time, "code_bytes": code,
            **timing}


def impact_rows(scratch: Path) -> list[dict]:
    """IMPACT's export, measured by bench_impact.py in its own environment (if installed)."""
    python = ROOT / ".venv-impact" / "bin" / "python"
    runner = HERE / "bench_impact.py"
    if not python.exists():
        return [{"problem": p, "error": "impact-meco is not installed in .venv-impact"}
                for p in PROBLEMS]
    rows = []
    for problem in PROBLEMS:
        try:
            out = sh([str(python), str(runner), problem, str(scratch / f"impact_{problem}"),
                      str(STEPS)], ROOT)
            rows.append(json.loads(out.strip().splitlines()[-1]))
        except subprocess.CalledProcessError as err:
            rows.append({"problem": problem, "error": (err.stderr or "").strip()[-300:]})
    return rows


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch_dir:
        scratch = Path(scratch_dir)
        ours = [build(p, "qrqp", scratch / p) for p in PROBLEMS]
        theirs = impact_rows(scratch)
    lines = ["# Benchmarks", "",
             f"Machine: {platform.machine()}, {platform.processor() or platform.platform()}, "
             f"Python {platform.python_version()}. Date: {datetime.date.today()}.", "",
             f"Exported C solver, warm-started closed loop of {STEPS} steps (the plant is the "
             "model; the first, cold step is left out), -O2; each number is the best median of "
             f"{REPEAT} runs (this shared 2-core machine varies by up to 30% from run to run). "
             "IMPACT's export is built as IMPACT ships it (its 'standard' mode, -O1); 'FTZ' runs "
             "with denormals flushed to zero by the processor.", "",
             "| tool | problem | qpsol | median µs/step | max µs/step | median with FTZ | "
             "mean iterations | build s | C code bytes |", "|---|---|---|---|---|---|---|---|---|"]
    for r in ours:
        lines.append(f"| impactc | {r['problem']} | {r['qpsol']} | {r['plain']['median_us']:.1f} "
                     f"| {r['plain']['max_us']:.1f} | {r['ftz']['median_us']:.1f} | "
                     f"{r['plain']['mean_iterations']:.2f} | {r['build_s']:.1f} | "
                     f"{r['code_bytes']:,d} |")
    for r in theirs:
        if "error" in r:
            lines.append(f"| IMPACT | {r['problem']} | qrqp | not measured: {r['error']} "
                         "| | | | | |")
        else:
            lines.append(f"| IMPACT | {r['problem']} | qrqp | {r['median_us']:.1f} | "
                         f"{r['max_us']:.1f} | {r.get('ftz_median_us', float('nan')):.1f} | "
                         f"{r['mean_iterations']:.2f} | {r['build_s']:.1f} | "
                         f"{r['code_bytes']:,d} |")
    lines += ["", "Denormal numbers: a warm-started active-set solve lets multipliers and states "
              "decay from step to step; once denormal they slow every operation on them. "
              "impactc's export flushes hot-start values below 1e-150 to zero (in C and in the "
              "Python path alike), so its FTZ column equals its plain one; IMPACT's export is "
              "slowed by the difference between its two columns.",
              "", "The exported solver loops one generated sqpmethod iteration per call (that is "
              "how it knows its status and iterations); the motor, small, is generated as one "
              "expanded graph, the cart pendulum with its stage functions mapped (generated once, "
              "called in a loop)."]
    text = "\n".join(lines) + "\n"
    (HERE / "RESULTS.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
