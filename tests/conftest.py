"""Shared fixtures: the example problems, the CLI, and IMPACT's reference files in ../shared."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = sorted((ROOT / "problems").glob("*.yaml"))
SHARED = ROOT.parent / "shared"
IMPACT_MODELS = SHARED / "reference" / "impact-models"


def run_cli(*args: str, cwd: Path | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
    """Run `python -m impactc ARGS` as a user would, capturing its output."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.pop("IMPACTC_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "impactc", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=env, timeout=timeout)


@pytest.fixture(params=PROBLEMS, ids=[p.stem for p in PROBLEMS])
def problem_file(request: pytest.FixtureRequest) -> Path:
    return request.param


def impact_models() -> Path:
    if not IMPACT_MODELS.is_dir():
        pytest.skip(f"IMPACT's reference model files are not here ({IMPACT_MODELS} is absent)")
    return IMPACT_MODELS
