"""Stage: the format's features of real problems (constraints between grid points, input rates,
finite elements, guesses, N and dt, discrete models, soft constraints, scaling), each against
an independent reference written directly in CasADi with the same discretization."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import reference_ocp as ref
from test_transcription import assert_same_objective, min_time, motor

from impactc.errors import ProblemError
from impactc.frontend.overrides import Overrides
from impactc.frontend.problem import SolverConfig
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver

from conftest import ROOT, run_cli


def edited(tmp_path: Path, name: str, *replacements: tuple[str, str]) -> Path:
    """problems/NAME.yaml with each (old, new) replaced once; every old must be there."""
    text = (ROOT / "problems" / f"{name}.yaml").read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return path


def solve_file(path: Path, solver: str = "ipopt", **overrides):
    nlp = compile_nlp(path, Overrides(**overrides))
    result = Solver(nlp, SolverConfig(solver)).solve()
    assert result.success, result.status
    return nlp, result


def diagnostics_of(path: Path) -> list[str]:
    with pytest.raises(ProblemError) as err:
        compile_nlp(path, Overrides())
    return [str(d) for d in err.value.diagnostics]


# -- N and dt ----------------------------------------------------------------------------------

@pytest.mark.parametrize("N", [20, 13])
def test_dt_is_the_interval_length_of_a_free_end_time(tmp_path: Path, N: int) -> None:
    path = edited(tmp_path, "min_time", ("  terminal: T", "  terminal: T\n  sum: dt*a**2"))
    _, result = solve_file(path, N=N)
    expected, _, _ = ref.solve(dataclasses.replace(min_time(N), stage_sum_h=lambda x, u, h:
                                                   h * u ** 2))
    assert_same_objective(result.objective, expected)


def test_N_and_dt_in_a_fixed_horizon(tmp_path: Path) -> None:
    path = edited(tmp_path, "motor", ("+ R*(v - u_s)**2", "+ R*(v - u_s)**2*(dt*N/T)"))
    _, result = solve_file(path, N=25)
    expected, _, _ = ref.solve(motor(25))
    assert_same_objective(result.objective, expected)
