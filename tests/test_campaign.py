"""Stage: campaigns. The distributions are parsed, not evaluated; a sample's values depend on
the seed and its index alone; the closed loops run on a local Dask cluster and on a real
scheduler with two workers started here, with the same results; a worker killed mid-campaign
loses no sample; bad input is a message and an exit code within seconds."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from impactc.campaign import planning as plans
from impactc.campaign.distributions import parse
from impactc.campaign.sample import evaluate_loop, run_sample
from impactc.errors import UsageError

from conftest import ROOT, nlp_of, run_cli

MOTOR = str(ROOT / "problems" / "motor.yaml")
VARY = ("b=normal(230, 23)", "x0[0]=uniform(-0.5, 0.5)")
NOISE = ("theta=normal(0, 0.001)",)


def motor_campaign(samples: int = 4, seed: int = 7, steps: int = 8) -> plans.Campaign:
    from impactc.pipeline import load_problem
    return plans.plan(MOTOR, load_problem(MOTOR), samples, seed, steps, VARY, NOISE, None)


# -- without a cluster -------------------------------------------------------------------------

def test_distributions_are_parsed_and_drawn() -> None:
    rng = np.random.default_rng(0)
    d = parse("normal(1, 0.5)", "--vary a")
    draws = np.array([d.draw(rng, 1)[0] for _ in range(4000)])
    assert abs(draws.mean() - 1) < 0.05 and abs(draws.std() - 0.5) < 0.05
    u = parse(" uniform([0, 10], [1, 20]) ", "--vary x0").draw(rng, 2)
    assert 0 <= u[0] <= 1 and 10 <= u[1] <= 20
    assert parse("choice(1, 2.5, -3)", "--vary c").draw(rng, 1)[0] in (1, 2.5, -3)


@pytest.mark.parametrize("text, message", [
    ("gauss(0, 1)", "is not a distribution"), ("normal(0)", "takes 2 arguments"),
    ("normal(0, -1)", "cannot be negative"), ("uniform(2, 1)", "lo <= hi"),
    ("normal(0, __import__('os'))", "is not a number"), ("choice()", "takes one or more"),
    ("normal([1, 2], [1, 2, 3])", "differ in length"), ("normal(0, nan)", "is not a number"),
])
def test_a_malformed_distribution_is_a_usage_error(text: str, message: str) -> None:
    with pytest.raises(UsageError, match=message):
        parse(text, "--vary a")


def test_a_sample_depends_on_the_seed_and_its_index_alone() -> None:
    campaign = motor_campaign(samples=50)
    again = motor_campaign(samples=3)  # fewer samples: the first ones are the same
    assert [plans.sample(campaign, i) for i in range(3)] == \
        [plans.sample(again, i) for i in range(3)]
    other = motor_campaign(seed=8)
    assert plans.sample(campaign, 0) != plans.sample(other, 0)
    drawn = [plans.sample(campaign, i).values["b"][0] for i in range(50)]
    assert len(set(drawn)) == 50 and 180 < np.mean(drawn) < 280


def test_the_closed_loop_cost_and_violations_are_the_problems_own(tmp_path: Path) -> None:
    """Against the motor's objective written out here: the integral of (x - x_s)'Q(x - x_s)
    + R (v - u_s)^2 by the rectangle rule at the sample times, plus the terminal term."""
    nlp = nlp_of("motor")
    rng = np.random.default_rng(1)
    X, U = rng.standard_normal((2, 6)), np.array([[3.0, -14.0, 9.0, 11.5, 0.0]])
    cost, violations = evaluate_loop(nlp, nlp.p_default, X, U)
    problem = nlp.problem
    x_s, Q, R, Qf = (np.asarray(problem.parameter(n).values[0], dtype=float)
                     for n in ("x_s", "Q", "R", "Qf"))
    x_s, Q, Qf = x_s.ravel(), Q.reshape(2, 2, order="F"), Qf.reshape(2, 2, order="F")
    dt = problem.sample_time
    expected = sum(dt * ((X[:, k] - x_s) @ Q @ (X[:, k] - x_s) + R.item() * U[0, k] ** 2)
                   for k in range(5)) + (X[:, 5] - x_s) @ Qf @ (X[:, 5] - x_s)
    assert cost == pytest.approx(expected, rel=1e-12)
    assert violations == {"-10 <= v <= 10": pytest.approx(4.0)}  # -14 is 4 below -10


@pytest.mark.parametrize("arguments, message", [
    (["--vary", "mass=normal(1, 0.1)"], "no initial state, model constant or parameter 'mass'"),
    (["--vary", "b=normal(230)"], "takes 2 arguments"),
    (["--vary", "x0[5]=normal(0, 1)"], "the state has 2 entries"),
    (["--noise", "speed=normal(0, 1)"], "no state 'speed'"),
    (["--samples", "0"], "--samples must be from 1"),
])
def test_bad_campaign_input_is_a_message_and_exit_2(tmp_path: Path, arguments: list[str],
                                                    message: str) -> None:
    result = run_cli("campaign", MOTOR, "-o", str(tmp_path / "out"), *arguments)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_an_unreachable_scheduler_is_exit_2_within_seconds(tmp_path: Path) -> None:
    start = time.monotonic()
    result = run_cli("campaign", MOTOR, "--samples", "2", "--steps", "2", "--scheduler",
                     f"tcp://127.0.0.1:{free_port()}", "-o", str(tmp_path / "out"))
    assert result.returncode == 2 and "no Dask scheduler answers" in result.stderr, \
        result.stderr
    assert time.monotonic() - start < 30


def test_a_folder_of_the_users_is_never_the_output(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    result = run_cli("campaign", MOTOR, "--samples", "1", "-o", str(tmp_path))
    assert result.returncode == 2 and "not a campaign's" in result.stderr
    assert (tmp_path / "notes.txt").read_text() == "mine"


# -- on clusters -------------------------------------------------------------------------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path: Path):
    """A real scheduler and two worker processes on 127.0.0.1, stopped afterwards."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    processes = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1",
                                   "--port", str(port), "--no-dashboard"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    workers = {}
    for name in ("w1", "w2"):
        workers[name] = subprocess.Popen(
            [str(bin_dir / "dask"), "worker", address, "--name", name, "--nthreads", "1",
             "--no-dashboard", "--local-directory", str(tmp_path / name)], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    processes += workers.values()
    try:
        from distributed import Client
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for process in processes:
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


def _by_sample(summary: dict) -> dict[int, dict]:
    return {s["index"]: s for s in summary["samples"]}


@pytest.mark.slow
def test_a_campaign_runs_locally_and_on_a_scheduler_with_the_same_results(
        tmp_path: Path, dask_cluster) -> None:
    address, _ = dask_cluster
    arguments = ["campaign", MOTOR, "--samples", "4", "--seed", "3", "--steps", "8",
                 *[a for v in VARY for a in ("--vary", v)], "--noise", NOISE[0]]
    local = run_cli(*arguments, "--workers", "2", "-o", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    remote = run_cli(*arguments, "--scheduler", address, "--no-plots",
                     "-o", str(tmp_path / "remote"))
    assert remote.returncode == 0, remote.stderr
    a = json.loads((tmp_path / "local" / "summary.json").read_text())
    b = json.loads((tmp_path / "remote" / "summary.json").read_text())
    assert a["completed"] == b["completed"] == 4 and sorted(b["workers"]) == ["w1", "w2"]
    campaign = motor_campaign(samples=4, seed=3, steps=8)
    for index, sample in _by_sample(a).items():
        other = _by_sample(b)[index]
        assert sample["values"] == other["values"] == \
            {k: list(v) for k, v in plans.sample(campaign, index).values.items()}
        assert sample["cost"] == pytest.approx(other["cost"], rel=1e-9, abs=1e-9)
        for name, value in sample["violations"].items():
            assert value == pytest.approx(other["violations"][name], abs=1e-9)
        assert other["worker"] in ("w1", "w2")
    # one sample run here, in this process, gives the same numbers
    here = run_sample(campaign, plans.sample(campaign, 2))
    assert here.cost == pytest.approx(_by_sample(a)[2]["cost"], rel=1e-9)
    assert {p.name for p in (tmp_path / "local").glob("*.png")} >= {"envelope.png",
                                                                     "histograms.png"}
    rows = (tmp_path / "local" / "samples.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("sample,b,x0[0],cost")


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_loses_no_sample(dask_cluster) -> None:
    from impactc.campaign import run
    address, workers = dask_cluster
    campaign = motor_campaign(samples=10, steps=25)
    killed = []

    def progress(_: int) -> None:
        if not killed:
            workers["w1"].send_signal(signal.SIGKILL)
            killed.append(True)

    outcome = run(campaign, scheduler=address, progress=progress)
    assert killed and not outcome.interrupted
    assert [r.index for r in outcome.results] == list(range(10))  # every sample, once
    assert {r.worker for r in outcome.results} <= {"w1", "w2"}


@pytest.mark.c
@pytest.mark.slow
def test_a_campaign_runs_the_exported_controller_when_asked(sqp_folders, tmp_path: Path) -> None:
    """--compiled: the deployed C (impactc_sqp, through its bindings) in every sample; its
    closed-loop costs are the Python controller's, to the solvers' tolerance."""
    from impactc.campaign import run
    folder = sqp_folders["motor"]
    python = run(motor_campaign(samples=3, steps=6), workers=1)
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import load_problem
    # the folder was built with --solver impactc_sqp: the campaign names the same problem
    overrides = (("solver", "impactc_sqp"),)
    compiled = plans.plan(MOTOR, load_problem(MOTOR, Overrides(solver="impactc_sqp")), 3, 7, 6,
                          VARY, NOISE, str(folder), overrides)
    c = run(compiled, workers=1)
    for a, b in zip(python.results, c.results, strict=True):
        assert a.values == b.values
        assert b.cost == pytest.approx(a.cost, rel=1e-6)
