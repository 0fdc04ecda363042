"""A campaign's plan (frozen, picklable: what every worker gets) and the values of each sample.

What --vary draws, by its name:
    x0, x0[i]           the initial state, or one entry of it
    a model constant    the plant's (constants: inline), or a model parameter's value: the
                        controller keeps the nominal model, so that the model is wrong
    a parameter         a problem parameter: the controller's run-time value (and the plant's)
What --noise draws at every step: measurement noise on a state (its name), or on every state
(`x`). A sample's values come from the campaign's seed and the sample's index alone (NumPy's
SeedSequence with the index as spawn key), so that they are the same wherever it runs.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from impactc.campaign.distributions import Distribution, parse
from impactc.diagnostics import did_you_mean
from impactc.errors import UsageError

_ENTRY = re.compile(r"^x0\[(\d+)\]$")
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class Varied:
    name: str  # as given: x0, x0[1], a constant's or a parameter's name
    kind: str  # x0 | constant | model_parameter | parameter
    entry: int | None  # x0[i]: i
    size: int  # how many values it draws
    distribution: Distribution


@dataclass(frozen=True)
class Noise:
    states: tuple[int, ...]  # which entries of x
    distribution: Distribution
    name: str


@dataclass(frozen=True)
class Campaign:
    file: str
    file_sha256: str
    samples: int
    seed: int
    steps: int
    vary: tuple[Varied, ...]
    noise: tuple[Noise, ...]
    compiled: str | None  # an exported folder: the deployed solver is what runs
    overrides: tuple[tuple[str, Any], ...] = ()  # the command's --solver, --N, ... (by name)

    def describe(self) -> dict[str, Any]:
        return {"file": self.file, "file_sha256": self.file_sha256, "samples": self.samples,
                "seed": self.seed, "steps": self.steps, "compiled": self.compiled,
                "vary": {v.name: v.distribution.text for v in self.vary},
                "noise": {n.name: n.distribution.text for n in self.noise}}


@dataclass(frozen=True)
class Sample:
    index: int
    values: dict[str, tuple[float, ...]]  # varied name -> its drawn values


def plan(file: str, problem: Any, samples: int, seed: int, steps: int,
         vary: tuple[str, ...], noise: tuple[str, ...], compiled: str | None,
         overrides: tuple[tuple[str, Any], ...] = ()) -> Campaign:
    """The campaign, every name and distribution checked against the problem (IR 1)."""
    if not 1 <= samples <= MAX_SAMPLES:
        raise UsageError(f"--samples must be from 1 to {MAX_SAMPLES:,d}, not {samples}")
    if steps < 1:
        raise UsageError(f"--steps must be at least 1, not {steps}")
    if not problem.x_current:
        raise UsageError("the problem has no x_current parameter (an 'at: t0' constraint "
                         "x == parameter): a closed loop cannot give it the measured state")
    varied = tuple(_varied(item, problem) for item in vary)
    names = [v.name for v in varied]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise UsageError(f"--vary {repeated[0]} is given twice")
    digest = hashlib.sha256(Path(file).read_bytes()).hexdigest()
    return Campaign(file, digest, samples, seed, steps, varied,
                    tuple(_noise(item, problem) for item in noise), compiled, overrides)


def _split(item: str, option: str) -> tuple[str, str]:
    name, sep, text = item.partition("=")
    if not sep or not name.strip():
        raise UsageError(f"{option} takes NAME=DISTRIBUTION, not '{item}'")
    return name.strip(), text


def _varied(item: str, problem: Any) -> Varied:
    name, text = _split(item, "--vary")
    what = f"--vary {name}"
    distribution = parse(text, what)
    nx = problem.model.nx
    entry = _ENTRY.match(name)
    if name == "x0" or entry:
        index = int(entry[1]) if entry else None
        if index is not None and index >= nx:
            raise UsageError(f"{what}: the state has {nx} entries (x0[0] to x0[{nx - 1}])")
        size = 1 if index is not None else nx
        return Varied(name, "x0", index, _fits(distribution, size, what), distribution)
    constants = dict(problem.model.constants)
    model_parameters = {p.name: p for p in problem.model.parameters}
    parameters = {p.name: p for p in problem.parameters}
    if name in constants:
        value = constants[name]
        size = int(value.numel()) if hasattr(value, "numel") else int(np.size(value))
        return Varied(name, "constant", None, _fits(distribution, size, what), distribution)
    if name in model_parameters:
        size = int(np.size(model_parameters[name].value))
        return Varied(name, "model_parameter", None, _fits(distribution, size, what),
                      distribution)
    if name in parameters and name != problem.x_current:
        size = parameters[name].size
        return Varied(name, "parameter", None, _fits(distribution, size, what), distribution)
    known = ["x0"] + list(constants) + list(model_parameters) + \
        [p for p in parameters if p != problem.x_current]
    raise UsageError(f"{what}: no initial state, model constant or parameter '{name}'"
                     f"{did_you_mean(name, known)}; known: {', '.join(known)}")


def _fits(distribution: Distribution, size: int, what: str) -> int:
    if distribution.size not in (1, size):
        raise UsageError(f"{what}: it has {size} entries, and '{distribution.text}' gives "
                         f"{distribution.size}")
    return size


def _noise(item: str, problem: Any) -> Noise:
    name, text = _split(item, "--noise")
    distribution = parse(text, f"--noise {name}")
    states = [v.name for v in problem.model.states]
    if name == "x":
        return Noise(tuple(range(len(states))), _sized(distribution, len(states), name), name)
    if name not in states:
        raise UsageError(f"--noise {name}: no state '{name}'{did_you_mean(name, states)}; "
                         f"states: {', '.join(states)} (or x: all of them)")
    return Noise((states.index(name),), _sized(distribution, 1, name), name)


def _sized(distribution: Distribution, size: int, name: str) -> Distribution:
    _fits(distribution, size, f"--noise {name}")
    return distribution


def sample(campaign: Campaign, index: int) -> Sample:
    """Sample ``index``'s drawn values: the same for the same seed, wherever it is drawn."""
    rng = np.random.default_rng(np.random.SeedSequence(campaign.seed, spawn_key=(index, 0)))
    values = {v.name: tuple(float(x) for x in v.distribution.draw(rng, v.size))
              for v in campaign.vary}
    return Sample(index, values)


def noise_generator(campaign: Campaign, index: int) -> np.random.Generator:
    """The stream of sample ``index``'s measurement noise (apart from its drawn values)."""
    return np.random.default_rng(np.random.SeedSequence(campaign.seed, spawn_key=(index, 1)))
