"""How fast does a campaign go? Samples per second on the local Dask cluster with 1 and 2
workers, and the cost of a sample against one closed loop run directly in this process (the
overhead: the cluster's start, the transfers, the per-sample plant and reset)."""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MOTOR = str(ROOT / "problems" / "motor.yaml")
SAMPLES, STEPS = 16, 30
VARY = ("b=uniform(207, 253)", "x0[0]=uniform(-0.5, 0.5)")


def main() -> None:
    from impactc.campaign import planning, run
    from impactc.campaign.sample import run_sample
    from impactc.pipeline import load_problem
    campaign = planning.plan(MOTOR, load_problem(MOTOR), SAMPLES, 0, STEPS, VARY, (), None)
    run_sample(campaign, planning.sample(campaign, 0))  # build the controller once
    start = time.perf_counter()
    for i in range(4):
        run_sample(campaign, planning.sample(campaign, i))
    direct = (time.perf_counter() - start) / 4
    print(f"one closed loop of the motor ({STEPS} steps) in this process: {direct:.3f} s")
    for workers in (1, 2):
        start = time.perf_counter()
        outcome = run(campaign, workers=workers)
        wall = time.perf_counter() - start
        assert len(outcome.results) == SAMPLES
        print(f"campaign of {SAMPLES} samples on {workers} local worker(s): {wall:.2f} s, "
              f"{SAMPLES / wall:.2f} samples/s, {wall * workers / SAMPLES / direct:.2f}x a "
              "direct loop per sample and worker (cluster start included)")


if __name__ == "__main__":
    main()
