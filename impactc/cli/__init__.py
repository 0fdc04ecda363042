"""The command line: the only place that prints and chooses exit codes.

Exit codes: 0 ok, 1 a problem in the user's input, 2 usage or environment, 3 solver failure,
70 internal error (a bug).

    base      the group, the error guard, the shared options
    commands  schema, check, solve, build
    loops     simulate, campaign
"""

from impactc.cli import commands, loops  # noqa: F401  (each registers its commands)
from impactc.cli.base import main

__all__ = ["main"]
