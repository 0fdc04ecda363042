"""impactc's expression language: strings parsed by our own whitelisted walker into CasADi.

Python's ``ast`` module only tokenizes and parses the text; nothing is ever evaluated as Python.
Each node type, name and function is checked against a whitelist and translated to CasADi.
"""

from __future__ import annotations

import ast
import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca

from impactc.diagnostics import did_you_mean

# the longest expression impactc reads (a bound on the work of one string: 10,000 terms fit)
MAX_EXPRESSION_LENGTH = 1_000_000


class ExprError(Exception):
    """An error at a character offset of the expression string."""

    def __init__(self, offset: int, message: str):
        super().__init__(message)
        self.offset = offset
        self.message = message


@dataclass(frozen=True)
class Relation:
    """A top-level comparison chain: operands[0] ops[0] operands[1] ops[1] ..."""

    operands: tuple[Any, ...]
    ops: tuple[str, ...]
    offsets: tuple[int, ...]


def _sum(e: Any) -> Any:
    return ca.sum1(ca.sum2(e))


def _diag(e: Any) -> Any:
    return ca.diag(e)


# name -> (casadi implementation, number of arguments or None for any number >= 1)
FUNCTIONS: dict[str, tuple[Callable[..., Any], int | None]] = {
    "sin": (ca.sin, 1), "cos": (ca.cos, 1), "tan": (ca.tan, 1),
    "asin": (ca.asin, 1), "acos": (ca.acos, 1), "atan": (ca.atan, 1), "atan2": (ca.atan2, 2),
    "sinh": (ca.sinh, 1), "cosh": (ca.cosh, 1), "tanh": (ca.tanh, 1),
    "exp": (ca.exp, 1), "log": (ca.log, 1), "log10": (ca.log10, 1), "sqrt": (ca.sqrt, 1),
    "sq": (lambda a: a * a, 1), "abs": (ca.fabs, 1), "fabs": (ca.fabs, 1),
    "fmin": (ca.fmin, 2), "fmax": (ca.fmax, 2), "floor": (ca.floor, 1), "ceil": (ca.ceil, 1),
    "sign": (ca.sign, 1), "if_else": (ca.if_else, 3), "sumsqr": (ca.sumsqr, 1),
    "dot": (ca.dot, 2), "norm_2": (ca.norm_2, 1), "norm_1": (ca.norm_1, 1),
    "norm_inf": (ca.norm_inf, 1), "vertcat": (ca.vertcat, None), "horzcat": (ca.horzcat, None),
    "diag": (_diag, 1), "sum": (_sum, 1), "transpose": (ca.transpose, 1),
}

CONSTANTS: dict[str, float] = {"pi": math.pi, "inf": math.inf}

# previous(NAME): a control on the previous interval. A scope that allows it maps this key (no
# identifier can be it) to {control name or "u": its previous value}.
PREVIOUS = "previous()"
PREVIOUS_WHERE = "previous() is allowed in sum terms and path constraints only"

_BINOPS: dict[type, tuple[str, Callable[[Any, Any], Any]]] = {
    ast.Add: ("+", lambda a, b: a + b), ast.Sub: ("-", lambda a, b: a - b),
    ast.Mult: ("*", lambda a, b: a * b), ast.Div: ("/", lambda a, b: a / b),
    ast.Pow: ("**", lambda a, b: a ** b), ast.MatMult: ("@", lambda a, b: ca.mtimes(a, b)),
}
_CMPOPS: dict[type, tuple[str, Callable[[Any, Any], Any]]] = {
    ast.Eq: ("==", lambda a, b: a == b), ast.LtE: ("<=", lambda a, b: a <= b),
    ast.GtE: (">=", lambda a, b: a >= b), ast.Lt: ("<", lambda a, b: a < b),
    ast.Gt: (">", lambda a, b: a > b),
}
_OTHER_OPERATORS: dict[type, str] = {
    ast.FloorDiv: "//", ast.Mod: "%", ast.LShift: "<<", ast.RShift: ">>", ast.BitOr: "|",
    ast.BitXor: "^", ast.BitAnd: "&",
}
_REFUSED: dict[type, str] = {
    ast.Lambda: "a lambda", ast.ListComp: "a comprehension", ast.SetComp: "a comprehension",
    ast.DictComp: "a comprehension", ast.GeneratorExp: "a comprehension",
    ast.IfExp: "a conditional expression (use if_else)", ast.BoolOp: "'and'/'or' (use if_else)",
    ast.NamedExpr: "an assignment", ast.Await: "'await'", ast.Yield: "'yield'",
    ast.List: "a list literal (use vertcat or horzcat)", ast.Dict: "a dict literal",
    ast.Set: "a set literal", ast.JoinedStr: "a string", ast.Starred: "a starred argument",
}


def shape_of(value: Any) -> tuple[int, int]:
    if isinstance(value, (int, float)):
        return (1, 1)
    return (int(value.shape[0]), int(value.shape[1]))


def _shape_text(value: Any) -> str:
    rows, cols = shape_of(value)
    return f"{rows}x{cols}"


class _Parser:
    def __init__(self, text: str, scope: Mapping[str, Any]):
        self.text = text
        self.scope = scope
        self._wrapped_lines = ("(" + text + "\n)").split("\n")
        self._line_starts = [0]
        for i, ch in enumerate(text):
            if ch == "\n":
                self._line_starts.append(i + 1)

    def offset(self, node: ast.AST) -> int:
        """The character offset of ``node`` in the user's text (we parsed it inside '(...)')."""
        lineno = min(node.lineno, len(self._wrapped_lines))
        line = self._wrapped_lines[lineno - 1].encode("utf-8")
        chars = len(line[: node.col_offset].decode("utf-8", "replace"))
        if lineno == 1:
            return max(chars - 1, 0)
        return min(self._line_starts[min(lineno, len(self._line_starts)) - 1] + chars,
                   len(self.text))

    def operator_offset(self, node: ast.BinOp, symbol: str) -> int:
        """Where the operator of ``node`` is written: after the left operand ends."""
        end = ast.Name(lineno=node.left.end_lineno, col_offset=node.left.end_col_offset)
        found = self.text.find(symbol, self.offset(end))
        return found if found >= 0 else self.offset(node)

    def parse(self) -> ast.expr:
        if len(self.text) > MAX_EXPRESSION_LENGTH:
            raise ExprError(0, f"the expression is {len(self.text):,d} characters long; the "
                            f"most impactc reads is {MAX_EXPRESSION_LENGTH:,d}")
        limit = sys.getrecursionlimit()
        try:
            # Python builds the tree of a long sum recursively: room for 10,000s of terms
            sys.setrecursionlimit(max(limit, 100_000))
            tree = ast.parse("(" + self.text + "\n)", mode="eval")
        except RecursionError:
            raise ExprError(0, "the expression is nested too deeply to read") from None
        except SyntaxError as err:
            offset = max((err.offset or 1) - 2, 0)
            if err.lineno and err.lineno > len(self._line_starts):
                offset = len(self.text.rstrip())  # the text ended too early
            elif err.lineno and err.lineno > 1:
                offset = self._line_starts[min(err.lineno - 1, len(self._line_starts) - 1)] + \
                    max((err.offset or 1) - 1, 0)
            raise ExprError(min(offset, len(self.text)),
                            f"the expression does not parse: {err.msg}") from None
        finally:
            sys.setrecursionlimit(limit)
        self.check(tree.body)
        return tree.body

    # -- the whitelist, checked before anything is built, so all problems are found at once --

    def check(self, root: ast.expr) -> None:
        problems: list[ExprError] = []
        called = {id(n.func) for n in ast.walk(root)
                  if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        for node in ast.walk(root):
            if id(node) in called or not hasattr(node, "lineno"):
                continue  # a call's name is checked with the call; bare parts with their owner
            problem = self._refusal(node)
            if problem and not any(p.message == problem for p in problems):
                at = self.offset(node)
                if isinstance(node, ast.BinOp) and type(node.op) not in _BINOPS:
                    at = self.operator_offset(node, _OTHER_OPERATORS.get(type(node.op), " "))
                problems.append(ExprError(at, problem))
        if problems:
            problems.sort(key=lambda p: p.offset)
            first = problems[0]
            if len(problems) > 1:
                first.others = problems[1:]  # type: ignore[attr-defined]
            raise first

    def _refusal(self, node: ast.AST) -> str | None:
        if type(node) in _REFUSED:
            return f"{_REFUSED[type(node)]} is not allowed in an expression"
        if isinstance(node, ast.Name):
            return self._name_refusal(node.id)
        if isinstance(node, ast.Attribute):
            if node.attr != "T":
                return f"attribute access '.{node.attr}' is not allowed (only '.T', the transpose)"
        elif isinstance(node, ast.Call):
            return self._call_refusal(node)
        elif isinstance(node, ast.Subscript):
            if isinstance(node.value, ast.Call):
                return "indexing the result of a call is not allowed"
        elif isinstance(node, ast.Constant):
            if isinstance(node.value, str):
                return "a string is not allowed in an expression"
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                return f"{node.value!r} is not a number"
        elif isinstance(node, ast.BinOp) and type(node.op) not in _BINOPS:
            return "this operator is not allowed (use + - * / ** @)"
        elif isinstance(node, ast.UnaryOp) and not isinstance(node.op, (ast.UAdd, ast.USub)):
            return "only unary + and - are allowed"
        elif isinstance(node, ast.Compare) and any(type(o) not in _CMPOPS for o in node.ops):
            return "only the comparisons ==, <=, >=, <, > are allowed"
        elif not isinstance(node, (ast.expr, ast.operator, ast.unaryop, ast.cmpop, ast.slice,
                                   ast.expr_context, ast.keyword)) or \
                isinstance(node, ast.Slice) and \
                node.step is not None:
            return "this construct is not allowed in an expression"
        return None

    def _name_refusal(self, name: str) -> str | None:
        if name.startswith("__"):
            return f"the name '{name}' is not allowed (names starting with '__' are reserved)"
        if name in self.scope or name in CONSTANTS:
            return None
        if name in FUNCTIONS:
            return f"'{name}' is a function: call it as {name}(...)"
        return f"unknown name '{name}'{did_you_mean(name, list(self.scope) + list(CONSTANTS))}"

    def _call_refusal(self, node: ast.Call) -> str | None:
        if not isinstance(node.func, ast.Name):
            return "only the functions of the expression language can be called"
        name = node.func.id
        if name == "previous":
            return self._previous_refusal(node)
        if name not in FUNCTIONS:
            if name.startswith("__"):
                return f"the name '{name}' is not allowed (names starting with '__' are reserved)"
            return f"unknown function '{name}'{did_you_mean(name, FUNCTIONS)}"
        if node.keywords:
            return f"{name}() takes no keyword arguments"
        arity = FUNCTIONS[name][1]
        if arity is not None and len(node.args) != arity:
            return f"{name}() takes {arity} argument{'s' if arity > 1 else ''}, " \
                   f"got {len(node.args)}"
        if arity is None and not node.args:
            return f"{name}() needs at least one argument"
        return None

    def _previous_refusal(self, node: ast.Call) -> str | None:
        controls = self.scope.get(PREVIOUS)
        if controls is None:
            return PREVIOUS_WHERE
        if node.keywords or len(node.args) != 1 or not isinstance(node.args[0], ast.Name) or \
                node.args[0].id not in controls:
            names = ", ".join(name for name in controls if name != "u")
            return f"previous() takes one control by name ({names}) or u, the stacked controls"
        return None

    # -- translation to CasADi --

    def build(self, node: ast.expr) -> Any:
        try:
            return self._build(node)
        except ExprError:
            raise
        except (RuntimeError, TypeError, ValueError, NotImplementedError) as err:
            raise ExprError(self.offset(node), _casadi_message(err)) from None

    def _build(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return self.scope[node.id] if node.id in self.scope else CONSTANTS[node.id]
        if isinstance(node, ast.UnaryOp):
            operand = self.build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.Attribute):
            return ca.transpose(self.build(node.value))
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Subscript):
            return self._subscript(node)
        if isinstance(node, ast.Compare):
            if len(node.ops) > 1:
                raise ExprError(self.offset(node), "a chained comparison is only allowed as a "
                                "whole constraint (lo <= expr <= hi)")
            left, right = self.build(node.left), self.build(node.comparators[0])
            return _CMPOPS[type(node.ops[0])][1](left, right)
        raise ExprError(self.offset(node), "this construct is not allowed in an expression")

    def _binop(self, node: ast.BinOp) -> Any:
        # a left-deep chain (a + b - c + ...) is folded in a loop, not by recursion: a sum of
        # 10,000 terms is as good as one of ten
        spine = []
        leftmost: ast.expr = node
        while isinstance(leftmost, ast.BinOp) and type(leftmost.op) in _BINOPS:
            spine.append(leftmost)
            leftmost = leftmost.left
        value = self.build(leftmost)
        for step in reversed(spine):
            value = self._apply(step, value, self.build(step.right))
        return value

    def _apply(self, node: ast.BinOp, left: Any, right: Any) -> Any:
        symbol, op = _BINOPS[type(node.op)]
        at = self.operator_offset(node, symbol)
        if symbol == "@":
            if shape_of(left)[1] != shape_of(right)[0]:
                raise ExprError(at, f"shape mismatch in '@': "
                                f"{_shape_text(left)} @ {_shape_text(right)}")
        elif symbol != "**" and not _broadcastable(left, right):
            raise ExprError(at, f"shape mismatch in '{symbol}': "
                            f"{_shape_text(left)} and {_shape_text(right)}")
        if symbol == "/" and _has_zero_constant(right):
            raise ExprError(at, "division by zero (the divisor is the constant 0)")
        try:
            result = op(left, right)
        except ZeroDivisionError:
            raise ExprError(at, "division by zero in a constant") from None
        except OverflowError:
            raise ExprError(at, "a constant overflows (it is beyond 1.8e308)") from None
        if isinstance(result, float) and result != result:
            raise ExprError(at, "this constant is not a number (NaN)")
        return result

    def _call(self, node: ast.Call) -> Any:
        assert isinstance(node.func, ast.Name)
        if node.func.id == "previous":
            argument = node.args[0]
            assert isinstance(argument, ast.Name)
            return self.scope[PREVIOUS][argument.id]
        function = FUNCTIONS[node.func.id][0]
        args = [self.build(a) for a in node.args]
        return function(*args)

    def _subscript(self, node: ast.Subscript) -> Any:
        value = self.build(node.value)
        if isinstance(value, float):
            value = ca.DM(value)
        index = node.slice
        parts = index.elts if isinstance(index, ast.Tuple) else [index]
        if len(parts) > 2:
            raise ExprError(self.offset(index), "at most two indices (row, column)")
        keys = [self._index(p, shape_of(value)[axis] if len(parts) == 2 else value.numel())
                for axis, p in enumerate(parts)]
        return value[keys[0], keys[1]] if len(keys) == 2 else value[keys[0]]

    def _index(self, node: ast.expr, length: int) -> int | slice:
        if isinstance(node, ast.Slice):
            lower = self._literal_int(node.lower) if node.lower else None
            upper = self._literal_int(node.upper) if node.upper else None
            return slice(lower, upper)
        i = self._literal_int(node)
        if not -length <= i < length:
            raise ExprError(self.offset(node), f"index {i} is out of range for length {length}")
        return i

    def _literal_int(self, node: ast.expr) -> int:
        negative = isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub)
        inner = node.operand if isinstance(node, ast.UnaryOp) else node
        if isinstance(inner, ast.Constant) and isinstance(inner.value, int) \
                and not isinstance(inner.value, bool):
            return -inner.value if negative else inner.value
        raise ExprError(self.offset(node), "an index must be a whole number")


def _has_zero_constant(value: Any) -> bool:
    if isinstance(value, (int, float)):
        return value == 0
    if isinstance(value, ca.DM):
        return bool((value == 0).nnz() and any(v == 0 for v in value.full().ravel()))
    if isinstance(value, (ca.SX, ca.MX)) and value.is_constant():
        return any(v == 0 for v in ca.DM(value).full().ravel())
    return False


def _broadcastable(a: Any, b: Any) -> bool:
    sa, sb = shape_of(a), shape_of(b)
    return sa == sb or sa == (1, 1) or sb == (1, 1)


def _casadi_message(err: Exception) -> str:
    text = str(err).strip().splitlines()
    lines = [line for line in text if line.strip()]
    detail = lines[-1] if lines else type(err).__name__
    return f"cannot build this expression: {detail.strip()}"


def parse_expression(text: str, scope: Mapping[str, Any]) -> Any:
    """Translate ``text`` to a CasADi expression over the symbols in ``scope``.

    A top-level comparison gives no expression: use parse_relation for constraints.
    """
    parser = _Parser(text, scope)
    tree = parser.parse()
    if isinstance(tree, ast.Compare):
        raise ExprError(parser.offset(tree), "a comparison is only allowed in a constraint")
    return _as_casadi(parser.build(tree))


def parse_relation(text: str, scope: Mapping[str, Any]) -> Relation:
    """Translate a constraint: ``a == b``, ``a <= b``, ``a >= b`` or a chain of them."""
    parser = _Parser(text, scope)
    tree = parser.parse()
    if not isinstance(tree, ast.Compare):
        raise ExprError(0, "a constraint must be a comparison: lhs == rhs, lhs <= rhs, "
                        "lhs >= rhs or lo <= expr <= hi")
    ops = []
    for op in tree.ops:
        symbol = _CMPOPS[type(op)][0]
        if symbol in ("<", ">"):
            raise ExprError(parser.offset(tree), f"a strict inequality '{symbol}' cannot be "
                            f"enforced by a solver: use '{symbol}='")
        ops.append(symbol)
    if len(ops) > 1 and ("==" in ops or len(set(ops)) > 1):
        raise ExprError(parser.offset(tree), "a chained constraint must be lo <= expr <= hi or "
                        "hi >= expr >= lo")
    if len(ops) > 2:
        raise ExprError(parser.offset(tree), "a chained constraint has at most two comparisons")
    nodes = [tree.left, *tree.comparators]
    operands = tuple(_as_casadi(parser.build(n)) for n in nodes)
    for left, right, node in zip(operands, operands[1:], nodes[1:], strict=False):
        if not _broadcastable(left, right):
            raise ExprError(parser.offset(node), f"shape mismatch in the comparison: "
                            f"{_shape_text(left)} and {_shape_text(right)}")
    return Relation(operands, tuple(ops), tuple(parser.offset(n) for n in nodes))


def _as_casadi(value: Any) -> Any:
    return ca.DM(value) if isinstance(value, (int, float)) else value


def report_expression_error(src: Any, path: Any, err: ExprError, errors: Any) -> None:
    """An expression's errors (the first and any others found) as positioned diagnostics:
    src a Source, path the JSON path of the expression's text, errors a Collector."""
    for problem in [err, *getattr(err, "others", [])]:
        errors.error(src.char_pos(path, problem.offset), problem.message)
