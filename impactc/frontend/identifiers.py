"""The identifier rule: a name in a problem file must work in every output impactc writes.

A problem's name prefixes C symbols (motor_solve), names a Python module and class and a MATLAB
function; variable and parameter names become struct fields, Python keywords and MATLAB fields.
So a name is refused here, with its position, rather than breaking a build later.
"""

from __future__ import annotations

import keyword
import re

C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while _Bool _Complex _Imaginary".split())
CPP_KEYWORDS = frozenset(
    "alignas alignof and and_eq asm bitand bitor bool catch char16_t char32_t char8_t class "
    "compl concept consteval constexpr constinit const_cast co_await co_return co_yield "
    "decltype delete dynamic_cast explicit export false friend mutable namespace new noexcept "
    "not not_eq nullptr operator or or_eq private protected public reinterpret_cast requires "
    "static_assert static_cast template this thread_local throw true try typeid typename using "
    "virtual wchar_t xor xor_eq".split())
MATLAB_KEYWORDS = frozenset(
    "break case catch classdef continue else elseif end for function global if otherwise "
    "parfor persistent return spmd switch try while".split())
PYTHON_KEYWORDS = frozenset(keyword.kwlist)
# what the runtime and the exported headers define; a name equal to one would clash
RESERVED = frozenset("NULL EOF errno main printf malloc free exit abs sin cos".split())

MAX_LENGTH = 63          # C99's significant characters of an internal identifier
MAX_PREFIX_LENGTH = 40   # a problem's name: <name>_get_stats and its kin stay unique in 63

_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def identifier_problem(name: object, prefix: bool = False) -> str | None:
    """Why ``name`` cannot be used, or None. ``prefix``: the problem's name (prefixes C)."""
    if not isinstance(name, str) or not _PATTERN.fullmatch(name):
        return (f"{name!r} is not a valid name: a letter, then letters, digits and '_' "
                "(no spaces, no line breaks)")
    limit = MAX_PREFIX_LENGTH if prefix else MAX_LENGTH
    if len(name) > limit:
        return f"the name '{name}' is {len(name)} characters long; at most {limit}"
    if "__" in name:
        return f"the name '{name}' contains '__', which C++ reserves"
    if name.endswith("_"):
        return f"the name '{name}' ends with '_' (it would join the next part of a " \
               "generated name into '__', which C++ reserves)"
    for words, language in ((C_KEYWORDS, "C"), (CPP_KEYWORDS, "C++"),
                            (PYTHON_KEYWORDS, "Python"), (MATLAB_KEYWORDS, "MATLAB")):
        if name in words:
            return f"'{name}' is a {language} keyword and cannot name anything impactc exports"
    if name in RESERVED:
        return f"'{name}' is reserved in the C that impactc exports"
    return None
