"""impactc's errors, one hierarchy. Only the command line turns them into exit codes:

    ProblemError      1   the user's input: every diagnostic, each with its position
    UsageError        2   a malformed command line (an unknown --set name, a bad flag value)
    EnvironmentProblem 2  the machine: no compiler, an unwritable folder
    SolverFailure     3   a solver ran and did not solve the problem
    any other error   70  a bug in impactc
"""

from __future__ import annotations

from collections.abc import Iterable

from impactc.diagnostics import Diagnostic, Position


class ImpactcError(Exception):
    """Root of impactc's errors."""


class ProblemError(ImpactcError):
    """The user's input has one or more problems; carries all of them."""

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics = sorted(diagnostics, key=lambda d: d.position)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


class UsageError(ImpactcError):
    """A malformed or unknown command-line value."""


class EnvironmentProblem(ImpactcError):
    """Something on the machine, not in the input: a missing tool, an unwritable folder."""


class SolverFailure(ImpactcError):
    """A solver ran and did not solve the problem (the exported one in a build's smoke run)."""


class BuildError(ImpactcError):
    """A toolchain command failed: the command, its exit code and its output."""

    def __init__(self, command: list[str], returncode: int, output: str):
        self.command, self.returncode, self.output = command, returncode, output
        tail = "\n".join(output.strip().splitlines()[-30:])
        super().__init__(f"'{' '.join(command)}' failed with exit code {returncode}:\n{tail}")


class Collector:
    """Gathers diagnostics so that independent errors are reported together."""

    def __init__(self) -> None:
        self.items: list[Diagnostic] = []

    def error(self, position: Position, message: str) -> None:
        self.items.append(Diagnostic(position, message))

    def warning(self, position: Position, message: str) -> None:
        self.items.append(Diagnostic(position, message, "warning"))

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.items.extend(diagnostics)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "warning"]

    def raise_if_errors(self) -> None:
        """Raise with every diagnostic (warnings too, so that none is lost) if any is an error."""
        if self.errors:
            raise ProblemError(self.items)
