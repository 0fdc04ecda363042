"""Problems from other tools' examples (tests/data/peers): impactc_sqp against ipopt from the
file's guess, iterations and time per solve (the compiled controller's build not counted: it
is built once first), and the collocation problem's build. Run by `make bench`, its table in
benchmarks/RESULTS.md."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver

ROOT = Path(__file__).resolve().parent.parent
PEERS = ROOT / "tests" / "data" / "peers"
REPEAT = 3


def solve_times(path: Path, solver: str) -> tuple[bool, float, int, float]:
    """(success, objective, iterations, median seconds per solve)"""
    nlp = compile_nlp(path, Overrides(solver=solver))
    engine = Solver(nlp)
    result = engine.solve()  # impactc_sqp: builds (or loads) the compiled controller here
    times = []
    for _ in range(REPEAT):
        start = time.perf_counter()
        engine.solve()
        times.append(time.perf_counter() - start)
    return result.success, result.objective, result.iterations, statistics.median(times)


def section() -> list[str]:
    lines = ["| problem | ipopt iterations | ipopt ms | impactc_sqp iterations | "
             "impactc_sqp ms | objectives agree (1e-6) | both solved |",
             "|---|---|---|---|---|---|---|"]
    for path in sorted(PEERS.glob("*.yaml")):
        ok_i, f_i, it_i, t_i = solve_times(path, "ipopt")
        ok_s, f_s, it_s, t_s = solve_times(path, "impactc_sqp")
        agree = abs(f_i - f_s) <= 1e-6 * max(1.0, abs(f_i))
        lines.append(f"| {path.stem} | {it_i} | {1e3 * t_i:.1f} | {it_s} | {1e3 * t_s:.1f} | "
                     f"{'yes' if agree else 'no'} | {'yes' if ok_i and ok_s else 'no'} |")
    return lines


if __name__ == "__main__":
    print("\n".join(section()))
