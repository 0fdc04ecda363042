"""`impactc check`: every file checked, results kept per file."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from impactc.diagnostics import Diagnostic
from impactc.errors import ProblemError
from impactc.frontend.native import NEVER, POLICY
from impactc.frontend.problem import Problem
from impactc.frontend.semantics import build_problem
from impactc.frontend.source import load_source
from impactc.frontend.validation import validate


@dataclass
class CheckResult:
    file: str
    problem: Problem | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.problem is not None

    def summary_line(self) -> str:
        assert self.problem is not None
        s = self.problem.summary()
        return (f"{s['file']}: ok: {s['name']}: nx={s['nx']} nu={s['nu']} nz={s['nz']} "
                f"np={s['np']} N={s['N']} method={s['method']} solver={s['solver']}")

    def to_json(self) -> dict[str, Any]:
        result: dict[str, Any] = {"file": self.file, "ok": self.ok,
                                  "diagnostics": [d.to_json() for d in self.diagnostics]}
        if self.problem is not None:
            result["summary"] = self.problem.summary()
        return result


def check_one(path: str) -> CheckResult:
    """One file checked; native code in its model is never run (native.py)."""
    result = CheckResult(path)
    token = POLICY.set(NEVER)
    try:
        result.problem = build_problem(validate(load_source(path)))
        result.diagnostics.extend(result.problem.warnings)
    except ProblemError as err:
        result.diagnostics.extend(err.diagnostics)
    finally:
        POLICY.reset(token)
    return result
