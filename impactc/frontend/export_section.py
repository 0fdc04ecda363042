"""The export section of a problem file: the targets, the precision and the machine, and what
a choice among them leaves out (said as a warning) or cannot hold (an error)."""

from __future__ import annotations

from typing import Any

from impactc.errors import Collector
from impactc.frontend.source import Source
from impactc.registries import DEFAULT_TARGETS, MACHINES, SINGLE_PRECISION_TARGETS, default_solver


def export_section(src: Source, data: dict, errors: Collector) -> dict[str, Any]:
    """The export section: a list of targets, or a mapping of targets, precision, target."""
    spec = data.get("export", list(DEFAULT_TARGETS))
    if isinstance(spec, list):
        spec = {"targets": spec}
    targets = tuple(spec.get("targets", DEFAULT_TARGETS))
    precision = spec.get("precision", "double")
    if precision == "single":
        solver = (data.get("solver") or {}).get("name") or \
            default_solver((data.get("method") or {}).get("type"))
        if solver != "impactc_sqp":
            errors.error(src.pos(("export", "precision")), f"single precision is impactc_sqp's "
                         f"(its runtime is written for it); the solver here is {solver}")
        doubles = [t for t in targets if t not in SINGLE_PRECISION_TARGETS]
        if doubles:
            errors.warning(src.pos(("export", "precision")), f"single precision: "
                           f"{', '.join(doubles)} left out (they pass doubles); it exports "
                           f"{' and '.join(SINGLE_PRECISION_TARGETS)}")
            targets = tuple(t for t in targets if t in SINGLE_PRECISION_TARGETS)
    machine = spec.get("target", "native")
    if machine != "native":
        # an FMU runs in a simulation tool on this machine; a bare-metal one has no Python
        hosted = [t for t in targets if t in ("fmu", "fmu2") or
                  (t == "python" and MACHINES[machine].bare_metal)]
        if hosted:
            errors.warning(src.pos(("export",)), f"target {machine}: {', '.join(hosted)} "
                           "left out (made for a machine with an operating system and Python)")
            targets = tuple(t for t in targets if t not in hosted)
    return {"export": targets, "precision": precision, "machine": machine}
