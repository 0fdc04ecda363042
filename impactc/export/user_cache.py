"""The user's cache folder: the compiled solvers of `impactc solve` (impactc.solve.compiled)
and the export's templates compiled to Python (impactc.export.render)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    configured = os.environ.get("IMPACTC_CACHE")
    if configured:
        return Path(configured)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "impactc"
