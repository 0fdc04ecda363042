"""Native code in a model file, found without running it.

An FMU is a shared library; a serialized CasADi Function can hold one too (an External, a
JIT-compiled part, an FMU function). Loading either runs its code, so `impactc check` never
loads them, and `solve`, `build` and `simulate` only when the user asks: `native: true` in the
model's `equations.external`, or `--native` on the command line.

What check needs of an FMU it reads from its modelDescription.xml (the variables' names and
roles), parsed as data with lxml; of a serialized Function, only whether it is native: its
text (CasADi writes bytes as pairs of letters) is scanned for the class names that load code.
"""

from __future__ import annotations

import contextvars
import zipfile
from dataclasses import dataclass
from pathlib import Path

from lxml import etree

# the names in a serialized Function's bytes that say loading it runs native code
MARKERS = (b"External", b"FmuFunction", b"Importer", b"compiler", b"clang")
MAX_MODEL_DESCRIPTION = 16_000_000  # bytes of an FMU's modelDescription.xml we read

# when native code may run: "never" (impactc check), "asked" (the model file's `native: true`
# consents; the default of solve, build, simulate and the Python API), "yes" (--native)
NEVER, ASKED, YES = "never", "asked", "yes"
POLICY: contextvars.ContextVar[str] = contextvars.ContextVar("native_policy", default=ASKED)


def consented(external: dict) -> bool:
    policy = POLICY.get()
    return policy == YES or (policy == ASKED and external.get("native") is True)


def _decoded(text: bytes) -> bytes:
    """CasADi's serialization: each byte as two letters a-p (low nibble first)."""
    letters = text.strip()
    if len(letters) % 2 or not all(97 <= c <= 112 for c in letters):
        return letters
    return bytes((letters[i] - 97) | ((letters[i + 1] - 97) << 4)
                 for i in range(0, len(letters), 2))


def native_code(kind: str, path: Path) -> str:
    """What native code loading the model file would run, or '' (a plain SX/MX Function)."""
    if kind == "fmu":
        return f"the FMU {path.name}'s binary"
    data = _decoded(path.read_bytes())
    found = sorted({m.decode() for m in MARKERS if m in data})
    if found:
        return (f"{path.name}, a serialized Function with native parts "
                f"({', '.join(found)})")
    return ""


def _nth(entries: list, index: str | None):
    """The entry at a 1-based index, or None."""
    try:
        i = int(index or "0")
    except ValueError:
        return None
    return entries[i - 1] if 1 <= i <= len(entries) else None


@dataclass(frozen=True)
class FmuVariables:
    x: tuple[str, ...]  # states (their derivatives in ModelStructure)
    u: tuple[str, ...]  # inputs
    p: tuple[str, ...]  # parameters
    y: tuple[str, ...]  # outputs


def fmu_variables(path: Path) -> FmuVariables:
    """The FMU's variables by role, from its modelDescription.xml (FMI 2 or 3), read as data:
    no entity resolution, no network, bounded size. Raises ValueError if unreadable."""
    try:
        with zipfile.ZipFile(path) as archive:
            info = archive.getinfo("modelDescription.xml")
            if info.file_size > MAX_MODEL_DESCRIPTION:
                raise ValueError("its modelDescription.xml is too large")
            text = archive.read(info)
    except (OSError, KeyError, zipfile.BadZipFile) as err:
        raise ValueError(f"not an FMU with a modelDescription.xml ({err})") from None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    try:
        root = etree.fromstring(text, parser)
    except etree.XMLSyntaxError as err:
        raise ValueError(f"its modelDescription.xml is not XML ({err})") from None
    variables = root.find("ModelVariables")
    if variables is None:
        raise ValueError("its modelDescription.xml has no ModelVariables")
    fmi2 = str(root.get("fmiVersion", "")).startswith("2")
    entries = list(variables)
    by_reference = {v.get("valueReference"): v for v in entries}

    def named(role: str) -> tuple[str, ...]:
        return tuple(v.get("name", "") for v in entries if v.get("causality") == role)

    structure = root.find("ModelStructure")
    states = []
    if structure is not None and fmi2:  # Derivatives/Unknown: the derivative's 1-based index
        derivatives = structure.find("Derivatives")
        for unknown in derivatives if derivatives is not None else ():
            variable = _nth(entries, unknown.get("index"))
            real = variable.find("Real") if variable is not None else None
            state = _nth(entries, real.get("derivative") if real is not None else None)
            if state is not None:
                states.append(state.get("name", ""))
    elif structure is not None:  # FMI 3: the derivative's value reference
        for derivative in structure.iter("ContinuousStateDerivative"):
            variable = by_reference.get(derivative.get("valueReference"))
            state = by_reference.get(variable.get("derivative")) if variable is not None \
                else None
            if state is not None:
                states.append(state.get("name", ""))
    # an output that is a state too is a state (as DaeBuilder has it)
    outputs = tuple(n for n in named("output") if n not in states)
    return FmuVariables(tuple(states), named("input"), named("parameter"), outputs)
