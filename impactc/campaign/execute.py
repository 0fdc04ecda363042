"""The samples on Dask: a LocalCluster of worker processes on this machine by default, or the
workers of a running cluster (`dask scheduler`, `dask worker`) at --scheduler's address.
Dask schedules, retries the tasks of a lost worker and reports progress; this module only
submits one task per sample and collects them, keeping what is done when Ctrl-C stops it."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from impactc.campaign.planning import Campaign, sample
from impactc.campaign.sample import SampleResult, run_sample
from impactc.errors import EnvironmentProblem

CONNECT_TIMEOUT = "5s"  # an unreachable scheduler is reported within seconds


@dataclass
class Outcome:
    results: list[SampleResult] = field(default_factory=list)  # by sample index
    interrupted: bool = False
    workers: list[str] = field(default_factory=list)


def _task(campaign: Campaign, index: int) -> SampleResult:
    return run_sample(campaign, sample(campaign, index))


@contextlib.contextmanager
def client(scheduler: str | None, workers: int | None = None) -> Iterator[object]:
    """A Dask client: of the scheduler at this address, or of a LocalCluster of processes
    (one per core, single-threaded: CasADi's solvers are not shared between threads)."""
    import dask
    from distributed import Client, LocalCluster
    with dask.config.set({"distributed.comm.timeouts.connect": CONNECT_TIMEOUT,
                          "distributed.worker.daemon": False}):
        if scheduler:
            try:
                c = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError) as err:
                raise EnvironmentProblem(f"--scheduler {scheduler}: no Dask scheduler "
                                         f"answers there ({err})") from None
            with c:
                yield c
            return
        count = workers or max(1, min(os.cpu_count() or 1, 8))
        with LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                          dashboard_address=":0", silence_logs=50) as cluster, \
                Client(cluster) as c:
            yield c


def run(campaign: Campaign, scheduler: str | None = None, workers: int | None = None,
        progress: Callable[[int], None] | None = None) -> Outcome:
    """Every sample once, on the cluster; stopped by Ctrl-C with the finished ones kept."""
    from distributed import as_completed
    outcome = Outcome()
    with client(scheduler, workers) as c:
        outcome.workers = sorted(str(w.get("name", a)) for a, w in
                                 c.scheduler_info()["workers"].items())  # type: ignore[attr-defined]
        futures = c.map(_task, [campaign] * campaign.samples,  # type: ignore[attr-defined]
                        range(campaign.samples), pure=False, retries=2)
        try:
            for future in as_completed(futures):
                outcome.results.append(future.result())
                if progress:
                    progress(1)
        except KeyboardInterrupt:
            outcome.interrupted = True
            c.cancel(futures)  # type: ignore[attr-defined]
    outcome.results.sort(key=lambda r: r.index)
    return outcome
