"""`impactc check --format`: the diagnostics in the formats CI systems annotate from.

    json    impactc's own: per file its diagnostics and, when valid, its summary
    github  workflow commands (::error file=F,line=L,col=C::message), one per diagnostic
    sarif   SARIF 2.1.0, one run, one result per diagnostic (GitHub code scanning, GitLab)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any
from urllib.parse import quote

from impactc import __version__
from impactc.frontend.checking import CheckResult

SARIF_SCHEMA = "https://json.schemastore.org/sarif-2.1.0.json"
RULES = {"error": "impactc.input-error", "warning": "impactc.input-warning"}


def render(results: list[CheckResult], output_format: str) -> str:
    if output_format == "json":
        return json.dumps([r.to_json() for r in results], indent=2)
    if output_format == "github":
        return github(results)
    return json.dumps(sarif(results), indent=2)


def _escape_data(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _escape_property(text: str) -> str:
    return _escape_data(text).replace(":", "%3A").replace(",", "%2C")


def artifact_uri(file: str) -> str:
    """A SARIF artifact's location: a percent-encoded URI relative to the working folder
    where the file is inside it (the repository's root in CI), else a file:// URI."""
    path = Path(file)
    try:
        relative = path.resolve().relative_to(Path.cwd().resolve()) if path.is_absolute() \
            else path
    except ValueError:
        return path.resolve().as_uri()
    return quote(relative.as_posix(), safe="/")


def github(results: list[CheckResult]) -> str:
    lines = []
    for result in results:
        for d in result.diagnostics:
            p = d.position
            lines.append(f"::{d.severity} file={_escape_property(p.file)},line={p.line},"
                         f"col={p.col},title=impactc check::{_escape_data(d.message)}")
        if result.ok:  # a file's name can hold a newline: never a line of its own
            lines.append(_escape_data(result.summary_line()))
    return "\n".join(lines)


def sarif(results: list[CheckResult]) -> dict[str, Any]:
    findings = []
    for result in results:
        for d in result.diagnostics:
            p = d.position
            findings.append({
                "ruleId": RULES[d.severity], "level": d.severity,
                "message": {"text": d.message},
                "locations": [{"physicalLocation": {
                    "artifactLocation": {"uri": artifact_uri(p.file)},
                    "region": {"startLine": p.line, "startColumn": p.col}}}]})
    rules = [{"id": rule, "name": "InputError" if severity == "error" else "InputWarning",
              "shortDescription": {"text": f"a problem file's {severity}"},
              "defaultConfiguration": {"level": severity}}
             for severity, rule in RULES.items()]
    return {"$schema": SARIF_SCHEMA, "version": "2.1.0",
            "runs": [{"tool": {"driver": {"name": "impactc", "version": __version__,
                                          "informationUri": "https://pypi.org/project/impactc/",
                                          "rules": rules}},
                      "results": findings}]}
