"""The README's "Coming from IMPACT": the paper's own section-3.4 code, run by IMPACT, and
problems/pendulum.yaml, its translation, solved by impactc, reach the same optimum.

IMPACT (impact-meco) pins its own CasADi and Rockit, so it lives in .venv-impact, which
`make bench` installs; without it the test skips, saying so."""

from __future__ import annotations

import json
import subprocess

import pytest
import yaml

from impactc.frontend.overrides import Overrides
from impactc.pipeline import compile_nlp
from impactc.solve.solver import Solver

from conftest import ROOT

IMPACT_PYTHON = ROOT / ".venv-impact" / "bin" / "python"


@pytest.mark.skipif(not IMPACT_PYTHON.exists(),
                    reason="IMPACT is not installed in .venv-impact (make bench installs it)")
def test_the_papers_pendulum_in_impact_and_in_impactc(tmp_path) -> None:
    problem = yaml.safe_load((ROOT / "problems" / "pendulum.yaml").read_text())
    # the problem file's model section is IMPACT's model format, as IMPACT reads it
    (tmp_path / "pendulum.yaml").write_text(yaml.safe_dump(problem["model"]))
    out = subprocess.run([str(IMPACT_PYTHON), str(ROOT / "tests" / "impact" / "paper_pendulum.py"),
                          str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    theirs = json.loads(out.stdout.strip().splitlines()[-1])["objective"]
    ours = Solver(compile_nlp(ROOT / "problems" / "pendulum.yaml",
                              Overrides(solver="ipopt"))).solve()
    assert ours.success
    assert ours.objective == pytest.approx(theirs, rel=1e-8)
