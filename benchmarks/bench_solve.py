"""How quick is the Python path? `impactc solve problems/motor.yaml`, process start to exit."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def wall_time(args: list[str], repeat: int = 5) -> list[float]:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "impactc", *args], cwd=ROOT, check=True,
                       capture_output=True)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    for problem in ("motor", "cart_pendulum"):
        times = wall_time(["solve", f"problems/{problem}.yaml"])
        print(f"impactc solve problems/{problem}.yaml: median {statistics.median(times):.3f} s,"
              f" max {max(times):.3f} s over {len(times)} runs")


if __name__ == "__main__":
    main()
