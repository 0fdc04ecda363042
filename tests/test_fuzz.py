"""Fuzz: mutants of the examples (tests/fuzz.py, a fixed seed) all get an answer from
`impactc check` — a result or positioned diagnostics — and never an exception. `make fuzz`
runs many more, each in its own process under a time and memory limit."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from fuzz import mutants

from impactc.errors import ImpactcError
from impactc.frontend.checking import check_one
from impactc.transcription import transcribe

from conftest import ROOT

COUNT = int(os.environ.get("IMPACTC_FUZZ_COUNT", "300"))
# in chunks, so that both cores share them (make test; make test-fast has the corpus of
# tests/invalid and the hostile inputs instead)
CHUNKS = 12


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("fuzz")
    (folder / "models").symlink_to(ROOT / "problems" / "models")
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS))
def test_every_mutant_is_answered_with_diagnostics(scratch: Path, chunk: int) -> None:
    failures = []
    for name, text in mutants(COUNT, seed=20261214)[chunk::CHUNKS]:
        path = scratch / f"{name}.yaml"
        path.write_text(text)
        start = time.monotonic()
        try:
            result = check_one(str(path))
        except Exception as err:  # noqa: BLE001 - any escape is the finding
            failures.append(f"{name}: {type(err).__name__}: {err}"[:300])
            continue
        if time.monotonic() - start > 20:  # a hang, not a speed test
            failures.append(f"{name}: took {time.monotonic() - start:.0f} s")
        if not result.ok and not any(d.severity == "error" for d in result.diagnostics):
            failures.append(f"{name}: refused without an error")
        if any(d.position.line < 1 or d.position.col < 1 for d in result.diagnostics):
            failures.append(f"{name}: a diagnostic without a position")
        if result.ok:  # what check accepts, the transcription must take (or explain)
            try:
                transcribe(result.problem)
            except ImpactcError:
                pass
            except Exception as err:  # noqa: BLE001
                failures.append(f"{name}: transcription: {type(err).__name__}: {err}"[:300])
    assert not failures, "\n".join(failures[:20])


def test_mutants_are_reproducible() -> None:
    assert mutants(5, seed=7) == mutants(5, seed=7)
    assert mutants(5, seed=7) != mutants(5, seed=8)
