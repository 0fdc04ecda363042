"""Stage: expressions. Every operator and function against CasADi itself; refusals; safety."""

from __future__ import annotations

import builtins
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from impactc.frontend.expressions import FUNCTIONS, ExprError, parse_expression, parse_relation

a, b = ca.SX.sym("a"), ca.SX.sym("b")
v, w = ca.SX.sym("v", 3), ca.SX.sym("w", 3)
M = ca.SX.sym("M", 3, 3)
SCOPE = {"a": a, "b": b, "v": v, "w": w, "M": M}
SYMBOLS = [a, b, v, w, M]
rng = np.random.default_rng(1)
VALUES = [0.3, 0.7, rng.uniform(0.1, 0.9, 3), rng.uniform(0.1, 0.9, 3),
          rng.uniform(0.1, 0.9, (3, 3))]


def value_of(expr: ca.SX) -> np.ndarray:
    return np.array(ca.Function("f", SYMBOLS, [expr])(*VALUES))


# (impactc text, the same built directly with CasADi)
CASES = [
    ("a + b", a + b), ("a - b", a - b), ("a * b", a * b), ("a / b", a / b),
    ("a ** b", a ** b), ("-a", -a), ("+a", a), ("2*a + 3", 2 * a + 3),
    ("M @ v", ca.mtimes(M, v)), ("v.T @ M @ w", ca.mtimes([v.T, M, w])), ("M.T", M.T),
    ("v * w", v * w), ("v / 2", v / 2), ("a * v", a * v), ("v ** 2", v ** 2),
    ("v[0]", v[0]), ("v[-1]", v[2]), ("v[0:2]", v[0:2]), ("v[1:]", v[1:]), ("M[1, 2]", M[1, 2]),
    ("M[0:2, 1]", M[0:2, 1]), ("M[:, 0]", M[:, 0]), ("1e-3*a", 1e-3 * a), ("5e4", ca.DM(5e4)),
    ("pi*a", np.pi * a),
    ("sin(a)", ca.sin(a)), ("cos(a)", ca.cos(a)), ("tan(a)", ca.tan(a)),
    ("asin(a)", ca.asin(a)), ("acos(a)", ca.acos(a)), ("atan(a)", ca.atan(a)),
    ("atan2(a, b)", ca.atan2(a, b)), ("sinh(a)", ca.sinh(a)), ("cosh(a)", ca.cosh(a)),
    ("tanh(a)", ca.tanh(a)), ("exp(a)", ca.exp(a)), ("log(a)", ca.log(a)),
    ("log10(a)", ca.log10(a)), ("sqrt(a)", ca.sqrt(a)), ("sq(a)", a * a),
    ("abs(a - b)", ca.fabs(a - b)), ("fabs(a - b)", ca.fabs(a - b)),
    ("fmin(a, b)", ca.fmin(a, b)), ("fmax(a, b)", ca.fmax(a, b)),
    ("floor(10*a)", ca.floor(10 * a)), ("ceil(10*a)", ca.ceil(10 * a)),
    ("sign(a - b)", ca.sign(a - b)), ("if_else(a >= b, a, b)", ca.if_else(a >= b, a, b)),
    ("if_else(a < b, 1, 2)", ca.if_else(a < b, 1, 2)),
    ("if_else(a == a, 1, 2)", ca.DM(1)),
    ("sumsqr(v)", ca.sumsqr(v)), ("dot(v, w)", ca.dot(v, w)), ("norm_2(v)", ca.norm_2(v)),
    ("norm_1(v)", ca.norm_1(v)), ("norm_inf(v)", ca.norm_inf(v)),
    ("vertcat(a, b, v)", ca.vertcat(a, b, v)), ("horzcat(v, w)", ca.horzcat(v, w)),
    ("diag(v)", ca.diag(v)), ("diag(M)", ca.diag(M)), ("sum(v)", ca.sum1(v)),
    ("sum(M)", ca.sum1(ca.sum2(M))), ("transpose(v)", v.T),
]


@pytest.mark.parametrize("text, reference", CASES, ids=[c[0] for c in CASES])
def test_expression_equals_casadi(text: str, reference: ca.SX) -> None:
    got = parse_expression(text, SCOPE)
    assert got.shape == reference.shape
    np.testing.assert_allclose(value_of(got), value_of(ca.SX(reference)), rtol=1e-14)


def test_every_function_of_the_language_is_tested() -> None:
    tested = {text.split("(")[0] for text, _ in CASES if "(" in text}
    assert set(FUNCTIONS) <= tested


def test_relations() -> None:
    r = parse_relation("-10 <= a <= 10", SCOPE)
    assert r.ops == ("<=", "<=") and float(r.operands[0]) == -10
    assert parse_relation("v == w", SCOPE).ops == ("==",)
    assert parse_relation("10 >= a >= b", SCOPE).ops == (">=", ">=")
    assert parse_relation("a <= 1", SCOPE).offsets == (0, 5)


@pytest.mark.parametrize("text, offset, fragment", [
    ("a + c", 4, "unknown name 'c'"),
    ("sine(a)", 0, "unknown function 'sine' (did you mean 'sin'?)"),
    ("a.shape", 0, "attribute access '.shape'"),
    ("a.__class__", 0, "attribute access '.__class__'"),
    ("__builtins__", 0, "names starting with '__'"),
    ("lambda: a", 0, "a lambda"),
    ("[x for x in v]", 0, "a comprehension"),
    ("a if b else 1", 0, "a conditional expression"),
    ("a and b", 0, "'and'/'or'"),
    ("sin(a)[0]", 0, "indexing the result of a call"),
    ("v[a]", 2, "an index must be a whole number"),
    ("v[3]", 2, "index 3 is out of range"),
    ("v[::2]", 2, "not allowed"),
    ("'text'", 0, "a string is not allowed"),
    ("a // b", 2, "this operator is not allowed"),
    ("a % b", 2, "this operator is not allowed"),
    ("sin(a, b)", 0, "sin() takes 1 argument, got 2"),
    ("sin(x=a)", 0, "no keyword arguments"),
    ("vertcat()", 0, "at least one argument"),
    ("v + M", 2, "shape mismatch in '+': 3x1 and 3x3"),
    ("v @ w", 2, "shape mismatch in '@': 3x1 @ 3x1"),
    ("(a := 3)", 1, "an assignment"),
    ("[a, b]", 0, "a list literal"),
    ("{a: b}", 0, "a dict literal"),
    ("f'{a}'", 0, "a string"),
    ("sin", 0, "'sin' is a function"),
    ("a +", 3, "does not parse"),
    ("a == b", 0, "a comparison is only allowed in a constraint"),
    ("True", 0, "is not a number"),
    ("a, b", 0, "not allowed"),
])
def test_refused(text: str, offset: int, fragment: str) -> None:
    with pytest.raises(ExprError) as err:
        parse_expression(text, SCOPE)
    messages = [err.value.message] + [o.message for o in getattr(err.value, "others", [])]
    assert any(fragment in m for m in messages), messages
    assert err.value.offset == offset


@pytest.mark.parametrize("text, fragment", [
    ("a < 1", "strict inequality"), ("a > 1", "strict inequality"),
    ("a + 1", "must be a comparison"), ("0 <= a >= 1", "lo <= expr <= hi"),
    ("a == b == 1", "lo <= expr <= hi"), ("v == M", "shape mismatch in the comparison"),
])
def test_refused_relations(text: str, fragment: str) -> None:
    with pytest.raises(ExprError) as err:
        parse_relation(text, SCOPE)
    assert fragment in err.value.message


def test_nothing_is_evaluated_as_python(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An injection attempt is refused and runs nothing: eval/exec/__import__ are never called."""
    marker = tmp_path / "ran"
    calls: list[str] = []
    for name in ("eval", "exec", "__import__", "compile"):
        original = getattr(builtins, name)

        def spy(*args, _name=name, _original=original, **kwargs):
            if _name != "__import__" or args[0] == "os":
                calls.append(_name)
            return _original(*args, **kwargs)
        monkeypatch.setattr(builtins, name, spy)
    attacks = [f"__import__('os').system('touch {marker}')",
               "().__class__.__bases__[0].__subclasses__()",
               f"eval(\"__import__('os').system('touch {marker}')\")",
               f"exec('open(\"{marker}\", \"w\")')", "open('x')", "globals()"]
    for attack in attacks:
        with pytest.raises(ExprError):
            parse_expression(attack, SCOPE)
    monkeypatch.undo()
    assert not marker.exists()
    assert "eval" not in calls and "exec" not in calls and "__import__" not in calls
