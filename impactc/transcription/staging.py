"""Problem (IR 1) -> StageOcp: the problem's terms and constraints placed stage by stage.

Every method differs only in its interval: what ties x_k to x_{k+1}, the local variables it
adds and the equations it imposes on them (an integrator for the shooting methods, the
collocation equations of every finite element for direct collocation). Everything else, the
objective terms, the constraints at t0, tf and on the path, the bounds and the guess, is
placed here the same way for every method.
"""

from __future__ import annotations

from impactc.diagnostics import Diagnostic, Position
from impactc.errors import ProblemError
from impactc.frontend.problem import Method, Problem
from impactc.transcription.intervals import INTERVALS
from impactc.transcription.placement import Placement, Placer
from impactc.transcription.point_functions import make_stage, parameter_layout
from impactc.transcription.stage_classes import ClassBuilder
from impactc.transcription.stage_guess import guess_trajectories, stage_guess
from impactc.transcription.stage_ocp import StageClass, StageOcp


def stage_form(problem: Problem, method: Method) -> StageOcp:
    """The problem in stage form, by the method's interval."""
    if problem.model.unloaded:  # check's stand-in equations: nothing to transcribe
        raise ProblemError([Diagnostic(Position(problem.file, 1, 1), "the model's equations "
                                       f"are native code ({problem.model.unloaded}), which "
                                       "check does not run: nothing to transcribe")])
    N = method.N
    stage = make_stage(problem)
    playout = parameter_layout(problem, N)
    interval = INTERVALS[method.type](stage, method)
    placer = Placer(problem, N)
    builder = ClassBuilder(problem, method, stage, interval, int(playout.stage_index.shape[0]))
    classes: list[StageClass] = []
    seen: dict[Placement, int] = {}
    class_of = []
    for k in range(N + 1):
        place = placer.placement(k)
        if place not in seen:
            seen[place] = len(classes)
            classes.append(builder.build(placer.name(place), place))
        class_of.append(seen[place])
    X, U, Z = guess_trajectories(problem, N)
    guess = tuple(stage_guess(problem, classes[class_of[k]], k, X, U, Z) for k in range(N + 1))
    return StageOcp(problem=problem, method=method, classes=tuple(classes),
                    class_of=tuple(class_of), p_index=playout.index, p_default=playout.default,
                    stage_index=playout.stage_index, guess=guess, guess_X=X, guess_U=U,
                    guess_Z=Z, simulator=interval.simulator)
