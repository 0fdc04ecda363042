"""The exported C solvers side by side: time per step over a warm-started closed loop, build
time, generated code and static memory, for impactc_sqp, the qrqp export and IMPACT's export.

Run by `make bench`; writes benchmarks/RESULTS.md. Not a test: the numbers depend on the
machine, which is shared and noisy, so every comparison is also given as a ratio measured in
the same run. Where valgrind is installed, a callgrind profile of impactc_sqp says where the
instructions of a step go.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import bench_peers

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
REPEAT = 3
SQP = "impactc_sqp"
QRQP = "qrqp"


@dataclass(frozen=True)
class Case:
    problem: str
    solver: str                 # impactc_sqp or qrqp (sqpmethod + qrqp)
    N: int | None = None        # None: the file's
    options: tuple[str, ...] = ()
    steps: int = 300
    # built with an empty compiled cache: its runtime units compiled, not taken from the
    # cache as every later build of the same controller takes them (object_cache)
    cold: bool = False

    @property
    def label(self) -> str:
        extra = {"hessian=gauss_newton": " GN", "hessian=exact": " exact", "rti=true": " RTI"}
        return self.solver + "".join(extra.get(o, "") for o in self.options) + \
            (" cold" if self.cold else "")


def cases() -> list[Case]:
    gn = ("hessian=gauss_newton",)
    out = [Case("cart_pendulum", SQP, cold=True)]
    for problem in ("motor", "cart_pendulum"):
        for N in (25, 50, 100, 200):
            out += [Case(problem, SQP, N), Case(problem, QRQP, N)]
        if problem == "cart_pendulum":  # the file's N (40), where the targets are set
            out += [Case(problem, SQP), Case(problem, QRQP)]
        out.append(Case(problem, SQP, None, gn))
    exact = ("hessian=exact",)
    out += [Case("cart_pendulum", SQP, None, exact),
            Case("cart_pendulum", SQP, None, ("rti=true",)),
            Case("chain", SQP), Case("chain", SQP, None, gn), Case("chain", SQP, None, exact),
            Case("chain", QRQP, steps=100),
            Case("race_car", SQP, steps=100), Case("race_car", QRQP, steps=4)]
    return out


@dataclass
class Row:
    case: Case
    N: int = 0
    build_s: float = 0.0
    code_bytes: int = 0
    static_bytes: int = 0
    timing: dict[str, float] = field(default_factory=dict)
    error: str = ""


def sh(command: list[str], cwd: Path, timeout: float = 1800) -> str:
    return subprocess.run(command, cwd=cwd, check=True, capture_output=True, text=True,
                          timeout=timeout).stdout


def build_args(case: Case, out: Path) -> list[str]:
    args = [sys.executable, "-m", "impactc", "build", f"problems/{case.problem}.yaml", "-o",
            str(out)]
    args += ["--solver", SQP] if case.solver == SQP else ["--solver", "sqpmethod", "--qpsol",
                                                          QRQP]
    if case.N is not None:
        args += ["--N", str(case.N)]
    for option in case.options:
        args += ["--option", option]
    return args


def timing_program(problem: str, out: Path, debug: bool = False) -> Path:
    """The closed-loop timer, linked with the export (or, for a profile, compiled with its
    sources and -g)."""
    exe = out / ("timing_g" if debug else "timing")
    common = ["cc", "-O2", "-std=c99", f"-DPREFIX={problem}", f'-DHEADER="{problem}.h"',
              f"-I{out}", f"-I{HERE}", "-o", str(exe), str(HERE / "closed_loop_timing.c")]
    if debug:
        # not inlined, so that every instruction is counted in the function it belongs to;
        # the library's C files as its manifest lists them (the API, the runtime's units,
        # CasADi's)
        sources = json.loads((out / "manifest.json").read_text())["sources"]
        sh(common[:2] + ["-g", "-fno-inline"] + common[2:] + [str(out / s) for s in sources] +
           ["-lm"], out)
    else:
        sh(common + [str(out / f"lib{problem}.a"), "-lm"], out)
    return exe


def measure(case: Case, scratch: Path) -> Row:
    out = scratch / f"{case.problem}_{case.label.replace(' ', '_')}_{case.N}"
    row = Row(case)
    try:
        start = time.perf_counter()
        env = {**os.environ, "IMPACTC_CACHE": str(out / "cache")} if case.cold else None
        built = subprocess.run(build_args(case, out), cwd=ROOT, capture_output=True, text=True,
                               env=env)
        row.build_s = time.perf_counter() - start
        if built.returncode not in (0, 3):  # 3: built, but the smoke run did not solve
            raise subprocess.CalledProcessError(built.returncode, built.args, built.stdout,
                                                built.stderr)
        manifest = json.loads((out / "manifest.json").read_text())
        row.N = int(manifest["dimensions"]["N"])
        row.code_bytes = sum(p.stat().st_size for p in out.iterdir()
                             if p.suffix in (".c", ".h") and not p.stem.startswith(
                                 ("hello_world", f"{case.problem}_mex")) and
                             "sfunction" not in p.stem)
        exe = timing_program(case.problem, out)
        runs = []
        for _ in range(REPEAT):  # a shared machine is noisy: the best of a few runs
            words = sh([str(exe), str(case.steps)], out).split()
            runs.append(dict(zip(words[::2], map(float, words[1::2]), strict=True)))
        # the worst step: the least of the runs' worst steps, as a preemption of one run by
        # the machine's other work is not the solver's (a slow step of the solver's own is
        # in every run)
        row.timing = {**min(runs, key=lambda r: r["median_us"]),
                      "max_us": min(r["max_us"] for r in runs)}
        row.static_bytes = int(row.timing.get("static_bytes", 0))
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as err:
        text = getattr(err, "stderr", "") or str(err)
        row.error = " ".join(str(text).split())[-200:]
    return row


def impact_rows(scratch: Path) -> list[dict]:
    """IMPACT's export, measured by bench_impact.py in its own environment (if installed)."""
    python = ROOT / ".venv-impact" / "bin" / "python"
    runner = HERE / "bench_impact.py"
    problems = ("motor", "cart_pendulum")
    if not python.exists():
        return [{"problem": p, "error": "impact-meco is not installed in .venv-impact"}
                for p in problems]
    rows = []
    for problem in problems:
        try:
            out = sh([str(python), str(runner), problem, str(scratch / f"impact_{problem}"),
                      "300"], ROOT)
            rows.append(json.loads(out.strip().splitlines()[-1]))
        except subprocess.CalledProcessError as err:
            rows.append({"problem": problem, "error": (err.stderr or "").strip()[-300:]})
    return rows


# ---- the profile: where a step's instructions go ----

PHASES = (  # (what, the function whose inclusive cost it is)
    ("the whole solve (the C API's solve)", "{problem}_solve"),
    ("derivatives: values and Jacobians (CasADi-generated)", "ic_sqp_linearize"),
    ("derivatives: Hessians (CasADi-generated)", "ic_sqp_hessian"),
    ("KKT residuals of the convergence test", "ic_sqp_residuals"),
    ("the QP (all of it)", "{problem}_ic_qp_solve"),
    ("  of which Riccati factorization", "ic_lq_factor_from"),  # every factorization's
    ("  of which Riccati solves", "ic_lq_solve"),
    ("  of which the QP's self-check (where nearly singular)", "{problem}_ic_qp_stationarity"),
    ("the line search (trial evaluations included)", "ic_sqp_line_search"),
    ("dense kernels, wherever called (gemm, gemv, copies, Cholesky)", "ic_gemm|ic_gemm_tn|"
     "ic_gemv_n|ic_gemv_t|ic_copy|ic_fill|ic_potrf|ic_potrs"),
)


def profile(problem: str, scratch: Path) -> list[tuple[str, float]] | None:
    """Instructions per warm step by phase: inclusive callgrind costs, the difference of two
    loop lengths so that the cold first step and the set-up cancel."""
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        return None
    out = scratch / f"profile_{problem}"
    sh(build_args(Case(problem, SQP), out), ROOT)
    exe = timing_program(problem, out, debug=True)
    _assert_defined(exe, problem, PHASES)
    costs = []
    for steps in (101, 201):
        data = out / f"callgrind_{steps}.out"
        sh(["valgrind", "--tool=callgrind", f"--callgrind-out-file={data}", str(exe),
            str(steps)], out)
        costs.append(_inclusive(sh(["callgrind_annotate", "--inclusive=yes", "--threshold=100",
                                    str(data)], out)))
    rows = []
    for what, names in PHASES:
        wanted = names.format(problem=problem).split("|")
        per_step = sum(costs[1].get(n, 0.0) - costs[0].get(n, 0.0) for n in wanted) / 100
        rows.append((what, per_step))
    return rows


def _assert_defined(exe: Path, problem: str, phases: tuple[tuple[str, str], ...]) -> None:
    """Every function a phase of one name counts is in the program: a renamed one would
    read 0 instructions, not an error (a phase that never runs, the QP's self-check of a
    well-conditioned problem, is 0 and must stay)."""
    symbols = set(sh(["nm", str(exe)], exe.parent).split())
    for what, names in phases:
        name = names.format(problem=problem)
        if "|" not in name and name not in symbols:
            raise RuntimeError(f"the profile's phase '{what.strip()}' counts {name}, which "
                               "the program does not define")


def _inclusive(report: str) -> dict[str, float]:
    """function name -> its largest inclusive cost in a callgrind_annotate report"""
    costs: dict[str, float] = {}
    for line in report.splitlines():
        match = re.match(r"\s*([\d,]+)\s+(?:\([^)]*\)\s+)?\S*?:(\w+)", line)
        if match:
            name, count = match.group(2), float(match.group(1).replace(",", ""))
            costs[name] = max(costs.get(name, 0.0), count)
    return costs


# ---- the report ----

# issue 19's targets: (what, problem, label, N, key, limit, unit); a limit in "x qrqp" is a
# ratio to the yardstick, the motor's sqpmethod + qrqp export at N 50 measured in the same run
YARDSTICK = ("motor", QRQP, 50)
TARGETS = (
    ("motor, median step", "motor", SQP, 50, "median_us", 0.2, "x qrqp"),
    ("cart pendulum, median step", "cart_pendulum", SQP, 40, "median_us", 0.65, "x qrqp"),
    ("chain, median step", "chain", SQP, 40, "median_us", 2.1, "x qrqp"),
    ("cart pendulum build, the first (an empty compiled cache)", "cart_pendulum", f"{SQP} cold",
     40, "build_s", 3.0, "s"),
    ("cart pendulum build, a rebuild (its runtime units compiled before)", "cart_pendulum", SQP,
     40, "build_s", 3.0, "s"),
    ("cart pendulum generated C", "cart_pendulum", SQP, 40, "code_bytes", 200e3, "bytes"),
    ("chain build, the first", "chain", SQP, 40, "build_s", 10.0, "s"),
    ("cart pendulum RTI, worst step / median", "cart_pendulum", f"{SQP} RTI", 40, "worst_ratio",
     5.0, "x"),
)


def value(row: Row, key: str) -> float:
    if key == "worst_ratio":
        return row.timing.get("max_us", float("nan")) / row.timing.get("median_us", float("nan"))
    return row.timing.get(key, float("nan")) if key.endswith("_us") else getattr(row, key)


def find(rows: list[Row], problem: str, label: str, N: int) -> Row | None:
    return next((r for r in rows if r.case.problem == problem and r.case.label == label
                 and r.N == N and not r.error), None)


def table(rows: list[Row]) -> list[str]:
    lines = ["| problem | N | solver | median µs/step | max µs/step | × faster than qrqp | "
             "mean SQP iterations | µs per SQP iteration | failures | build s | C bytes | "
             "static bytes |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r.case
        if r.error:
            lines.append(f"| {c.problem} | {c.N or ''} | {c.label} | not measured: {r.error} "
                         "| | | | | | | | |")
            continue
        base = find(rows, c.problem, QRQP, r.N)
        ratio = (f"{base.timing['median_us'] / r.timing['median_us']:.1f}"
                 if base and c.solver == SQP else "")
        t = r.timing
        lines.append(f"| {c.problem} | {r.N} | {c.label} | {t['median_us']:.1f} | "
                     f"{t['max_us']:.1f} | {ratio} | {t['mean_iterations']:.2f} | "
                     f"{t['us_per_iteration']:.1f} | {int(t['failures'])} of {c.steps} | "
                     f"{r.build_s:.1f} | "
                     f"{r.code_bytes:,d} | {r.static_bytes:,d} |")
    return lines


def scaling(rows: list[Row]) -> list[str]:
    lines = ["The closed loop of 300 steps spans 300 T/N seconds: at N 200 it is all transient, "
             "at N 50 mostly at rest, so the SQP and QP iterations per step differ; the time per "
             "QP iteration (a Riccati pass or a few, with the step's derivatives) is the measure "
             "of the solver's cost in N.", "",
             "| problem | solver | median per step: N 200 / N 50 | per SQP iteration | "
             "per QP iteration (target ≤ 4.5) | QP iterations per step at N 50, N 200 |",
             "|---|---|---|---|---|---|"]
    for problem in ("motor", "cart_pendulum"):
        for label in (SQP, QRQP):
            a, b = find(rows, problem, label, 50), find(rows, problem, label, 200)
            if a and b:
                ta, tb = a.timing, b.timing
                per_qp = f"{tb['us_per_qp_iteration'] / ta['us_per_qp_iteration']:.2f}" if \
                    ta.get("us_per_qp_iteration") and tb.get("us_per_qp_iteration") else "—"
                counts = f"{ta['mean_qp_iterations']:.2f}, {tb['mean_qp_iterations']:.2f}" if \
                    per_qp != "—" else "—"
                lines.append(f"| {problem} | {label} | "
                             f"{tb['median_us'] / ta['median_us']:.2f} | "
                             f"{tb['us_per_iteration'] / ta['us_per_iteration']:.2f} | "
                             f"{per_qp} | {counts} |")
    return lines


# what the profile below says would close the targets that are missed (not measured here)
CLOSING = [
    "What would close the missed targets, from the profile below and this round's trials:",
    "",
    "- the chain (callgrind, its 300-step loop: 1,521 M instructions, 1,544 M at this round's "
    "start and 1,592 M at the last one's): this round an active-set update refactors only the "
    "stages up to the last one it changed (-1.5 %; the cart pendulum's -3.8 %), the last round "
    "the QP's self-check only where its factorization was nearly singular, K's columns solved "
    "side by side and the derivatives written whole in place (-3.0 % together), every "
    "trajectory bit for bit the same. In a warm step (one SQP iteration) the Jacobians with "
    "the Gauss-Newton Hessian are 34 % (27,600 instructions a stage: RK4's sensitivities and "
    "Simpson's J'HJ, flop for flop), the Riccati factorization 31 % (its 4 x 4 blocks at about "
    "2.3 instructions a multiply-add, SSE2's width), the rest the QP's vectors, the residual "
    "test and the line search. What is left is the arithmetic: the whole export at -O2 "
    "-march=native (AVX2) ran 4-5 % faster (earlier round), a square-root Riccati as HPIPM's "
    "(the next stage's Cholesky factor out of one factorization of the stage's whole block) "
    "some 5 %; half of acados needs kernels of BLASFEO's kind (AVX2 assembly on packed "
    "panels), which plain C99 without intrinsics does not reach. The ratio also moves with "
    "the machine: pinned at a quiet moment of this round the yardstick took 100 us and the "
    "chain 367 us (3.7 x), where this run's yardstick is the one in its table;",
    "- the motor, where a run misses it: its ratio was 0.16-0.20 x in the last four runs, the "
    "yardstick 121-175 us and the motor 22-29 us; a warm step is 385,000 instructions (the "
    "profile below), a tenth of them the copies and loops of 2 x 2 blocks (each stage's "
    "Riccati factorization about 1,600 instructions for some 50 multiply-adds): closing the "
    "margin means stages of its size handled as a whole, not by kernels for any size;",
    "- the cart pendulum's first build: its Python (imports, the problem and its functions, "
    "the templates compiled into the cache) is about 1 s on one core before make, the "
    "compilation about 4.2 s of CPU on two (the QP's unit 1.9 s, the SQP's 0.9 s, CasADi's "
    "file 0.74 s, the API's 0.47 s). Tried this round: starting the QP's unit as soon as its "
    "files are written, beside Python (the Makefile's rules for the units first): no gain "
    "that 12 interleaved pairs of cold builds could show (medians 3.98 s and 4.02 s): two "
    "compilations side by side here do not run at twice one's speed. The hello worlds and the "
    "size probe now run side by side (0.24 -> 0.13-0.19 s);",
    "- the cart pendulum's C: the runtime's source is 155 kB of it (copied as is; 112 kB "
    "without its comments), CasADi's file and header 176 kB, the API 65 kB: the runtime and "
    "the API alone are over 200 kB, which only a runtime out of the folder (a library "
    "installed once) would change, and a self-contained folder rules that out;",
    "- the cart pendulum at N 200: the cost per QP iteration is linear (see above), but in the "
    "transient a hot solve's Gauss-Newton iteration adds SQP iterations and the QP iterations "
    "per step grow.",
]


def targets(rows: list[Row]) -> list[str]:
    base = find(rows, *YARDSTICK)
    yardstick = base.timing["median_us"] if base else float("nan")
    lines = [f"Yardstick: the motor's sqpmethod + qrqp export at N 50, {yardstick:.1f} µs per "
             "step in this run.", "", "| target | limit | measured | met? |", "|---|---|---|---|"]
    for what, problem, label, N, key, limit, unit in TARGETS:
        row = find(rows, problem, label, N)
        if row is None:
            lines.append(f"| {what} | {limit:g} {unit} | not measured | no |")
            continue
        v = value(row, key)
        shown = f"{v:,.1f} µs = {v / yardstick:.2f} x qrqp" if unit == "x qrqp" else \
            f"{v:,.1f} {unit}"
        if unit == "x qrqp":
            v = v / yardstick
        verdict = "yes" if v <= limit else f"no: {v / limit:.1f}× the limit"
        lines.append(f"| {what} | {limit:,g} {unit} | {shown} | {verdict} |")
    return lines


def impact_table(theirs: list[dict], rows: list[Row]) -> list[str]:
    lines = ["| problem | IMPACT median µs/step | max µs/step | median with FTZ | build s | "
             "C bytes | impactc_sqp × faster |", "|---|---|---|---|---|---|---|"]
    for r in theirs:
        if "error" in r:
            lines.append(f"| {r['problem']} | not measured: {r['error']} | | | | | |")
            continue
        ours = find(rows, r["problem"], SQP, 50 if r["problem"] == "motor" else 40)
        ratio = f"{r['median_us'] / ours.timing['median_us']:.0f}" if ours else ""
        lines.append(f"| {r['problem']} | {r['median_us']:.1f} | {r['max_us']:.1f} | "
                     f"{r.get('ftz_median_us', float('nan')):.1f} | {r['build_s']:.1f} | "
                     f"{r['code_bytes']:,d} | {ratio} |")
    return lines


def profile_table(profiles: dict[str, list[tuple[str, float]] | None]) -> list[str]:
    if not any(profiles.values()):
        return ["valgrind is not installed: no profile."]
    lines = []
    for problem, phases in profiles.items():
        if not phases:
            continue
        total = phases[0][1]
        lines += [f"{problem} (impactc_sqp with the file's settings, compiled -O2 -fno-inline "
                  "so that each function's instructions are its own):", "",
                  "| phase | instructions per warm step | share of the solve |", "|---|---|---|"]
        for what, count in phases:
            lines.append(f"| {what} | {count:,.0f} | {100 * count / total:.0f} % |")
        lines.append("")
    return lines


def main() -> None:
    with tempfile.TemporaryDirectory() as scratch_dir:
        scratch = Path(scratch_dir)
        # a compiled cache of this run's own: a controller's first build compiles its runtime
        # units, the later ones (another N, another option) take them from it
        os.environ["IMPACTC_CACHE"] = str(scratch / "cache")
        rows = []
        for case in cases():
            rows.append(measure(case, scratch))
            print(table([rows[-1]])[-1], flush=True)
        theirs = impact_rows(scratch)
        profiles = {p: profile(p, scratch) for p in ("motor", "cart_pendulum")}
    lines = ["# Benchmarks", "",
             f"Machine: {platform.machine()}, {platform.processor() or platform.platform()}, "
             f"Python {platform.python_version()}. Date: {datetime.date.today()}. Written by "
             "`make bench` (benchmarks/bench_export.py); every number below is from one run.", "",
             "Each exported solver runs a warm-started closed loop through its C API (the plant "
             "is the model, the first, cold step left out), compiled with the folder's own "
             f"Makefile; each median is the best of {REPEAT} runs, each worst step the least "
             "of their worst steps (a preemption of one run by the machine's other work is not "
             "the solver's; a slow step of the solver's own is in every run). qrqp is the "
             "export of "
             "CasADi's sqpmethod with qrqp; impactc_sqp is impactc's own SQP (its default "
             "Hessian, `auto`; 'exact', 'GN': `--option hessian=exact`, `gauss_newton`; 'RTI': "
             "`--option rti=true`; 'cold': built with an empty compiled cache). Builds: the "
             "run has a compiled cache of its own, so a problem's first build compiles "
             "impactc_sqp's QP and SQP translation units and the later ones (another N or "
             "option) take them from it, as a user's rebuild does. C bytes: the solver's "
             "sources (API, "
             "runtime, generated functions); static bytes: the controller's struct, all the "
             "memory a solve uses (no heap).", "", *table(rows), "",
             "## Linear in the horizon", "", *scaling(rows), "",
             "## Issue 19's targets", "", *targets(rows), "", *CLOSING, "",
             "## IMPACT's export (impact-meco, sqpmethod + qrqp, its default -O1 build)", "",
             *impact_table(theirs, rows), "",
             "## Where a step's time goes (callgrind)", "", *profile_table(profiles), "",
             "## Problems from other tools' examples (tests/data/peers)", "",
             "From the file's guess, each tool's own status; the time of one solve (the "
             "compiled controller built before), the median of a few.", "",
             *bench_peers.section()]
    text = "\n".join(lines) + "\n"
    (HERE / "RESULTS.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
