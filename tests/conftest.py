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
    env.pop("IMPACTC_NO_LIMITS", None)
    return subprocess.run([sys.executable, "-m", "impactc", *args], capture_output=True,
                          text=True, cwd=cwd or ROOT, env=env, timeout=timeout)


@pytest.fixture(params=PROBLEMS, ids=[p.stem for p in PROBLEMS])
def problem_file(request: pytest.FixtureRequest) -> Path:
    return request.param


def impact_models() -> Path:
    if not IMPACT_MODELS.is_dir():
        pytest.skip(f"IMPACT's reference model files are not here ({IMPACT_MODELS} is absent)")
    return IMPACT_MODELS


# every example, with sqpmethod + qrqp where the file names a solver that cannot be generated
GENERABLE = {"motor": {}, "pendulum": {}, "cart_pendulum": {},
             "tracking": {"solver": "sqpmethod"}, "min_time": {"solver": "sqpmethod"},
             "cart_pendulum_dae": {"solver": "sqpmethod"}}


def nlp_of(name: str):
    from impactc.frontend.overrides import Overrides
    from impactc.pipeline import compile_nlp
    return compile_nlp(ROOT / "problems" / f"{name}.yaml", Overrides(**GENERABLE[name]))


@pytest.fixture(scope="session")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every generable example, built (compiled, hello worlds run) once per test session."""
    import shutil

    from impactc.export.build import build
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("exported")
    return {name: build(nlp_of(name), root / name, f"{name}.yaml").directory
            for name in GENERABLE}


def require_tool(name: str) -> str:
    """The tool's path; skip (saying so) where it is absent, fail in CI where it must run."""
    import shutil
    path = shutil.which(name)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed: .ci/run must install it")
        pytest.skip(f"{name} is not installed")
    return path
