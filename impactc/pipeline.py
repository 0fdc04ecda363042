"""The pipeline, stage by stage: every command of the command line is one function here, and
each arrow of a stage is one call.

    check     source -> validation -> problem (IR 1)
    solve     ... -> transcription (IR 2: Nlp) -> Python solve -> SolveResult
    build     ... -> transcription -> code generation -> rendering -> compile and smoke-run
    simulate  ... -> transcription -> closed loop against a plant
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from impactc.export.build import BuildReport
from impactc.export.build import build as build_folder
from impactc.frontend.checking import CheckResult, check_one
from impactc.frontend.overrides import Overrides, apply_parameters, apply_to_source
from impactc.frontend.problem import Problem
from impactc.frontend.semantics import build_problem
from impactc.frontend.source import load_source
from impactc.frontend.validation import validate
from impactc.simulate import closed_loop, plants
from impactc.solve.solver import Solver, SolveResult
from impactc.transcription import transcribe
from impactc.transcription.nlp import Nlp
from impactc.transcription.stage_ocp import StageOcp
from impactc.transcription.staging import stage_form


def load_problem(path: str | Path, overrides: Overrides | None = None) -> Problem:
    """source -> validation -> problem (IR 1); raises ProblemError with every diagnostic."""
    overrides = overrides or Overrides()
    source = apply_to_source(load_source(path), overrides)
    validated = apply_parameters(validate(source), overrides.parameters)
    return build_problem(validated)


def check_files(paths: Iterable[str]) -> list[CheckResult]:
    """`impactc check`: every file checked on its own, its diagnostics kept."""
    return [check_one(path) for path in paths]


def stages_of(problem: Problem) -> StageOcp:
    """problem -> transcription's stage form (IR 2a), for `impactc check --dump-stages`."""
    return stage_form(problem, problem.method)


def compile_nlp(path: str | Path, overrides: Overrides | None = None) -> Nlp:
    """source -> validation -> problem -> transcription (IR 2)."""
    return transcribe(load_problem(path, overrides))


def solve(nlp: Nlp) -> SolveResult:
    """`impactc solve`: the problem's solver, once, from the problem file's guess."""
    return Solver(nlp).solve()


def export(nlp: Nlp, output: Path, source_name: str, compile_and_run: bool = True,
           allow_existing: bool = False) -> BuildReport:
    """`impactc build`: code generation -> rendering -> compilation -> smoke runs."""
    return build_folder(nlp, output, source_name, compile_and_run, allow_existing)


def simulate(nlp: Nlp, steps: int, plant_file: str | None, schedule_file: str | None,
             disturbance: Any, compiled: str | None,
             progress: Callable[[int], None] | None = None,
             plant_integrator: str | None = None,
             plant_steps: int | None = None) -> closed_loop.SimulationResult:
    """`impactc simulate`: the MPC at its sample time against a plant (integrated as the
    command line says, else as the plant file's `simulation` key says, else by RK4 x 20)."""
    p = nlp.p_default.copy()
    controller = closed_loop.CompiledController(Path(compiled), nlp, p) if compiled else \
        closed_loop.CasadiController(nlp, p)
    dt = nlp.problem.sample_time
    plant = plants.file_plant(plant_file, nlp, dt, plant_integrator, plant_steps) \
        if plant_file else \
        plants.model_plant(nlp, dt, plant_steps or plants.PLANT_SUBSTEPS,
                           plant_integrator or "rk4")
    events = closed_loop.load_schedule(schedule_file, nlp.problem) if schedule_file else []
    return closed_loop.simulate(nlp, steps, controller, plant, p, events, disturbance,
                                progress=progress)
