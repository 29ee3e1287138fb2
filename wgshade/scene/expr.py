"""Expressions of the scene file: parsed into a small tree, evaluated with NumPy, differentiated
exactly. Never handed to Python's eval: the text goes through ``ast.parse`` and only the node
types below are accepted, so attribute access, calls of anything but the listed functions,
subscripts, lambdas and names other than the variables are errors.

Grammar (docs/scene-format.md): numbers, the variables, + − * / **, parentheses, pi, e, and
sin cos tan asin acos atan exp log sqrt abs.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass
from typing import Union

import numpy as np

MAX_LENGTH = 10_000  # characters
MAX_DEPTH = 200  # tree levels: evaluation and differentiation recurse
FUNCTIONS = ("sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs")
CONSTANTS = {"pi": math.pi, "e": math.e}
_NUMPY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
          "atan": np.arctan, "exp": np.exp, "log": np.log, "sqrt": np.sqrt, "abs": np.abs, "sign": np.sign}


class ExprError(ValueError):
    """A malformed or unsafe expression; the message says what and where (column)."""


@dataclass(frozen=True)
class Num:
    value: float


@dataclass(frozen=True)
class Var:
    name: str


@dataclass(frozen=True)
class Neg:
    a: "Node"


@dataclass(frozen=True)
class Bin:
    op: str  # + - * / **
    a: "Node"
    b: "Node"


@dataclass(frozen=True)
class Fn:
    name: str  # one of FUNCTIONS, or "sign" (the derivative of abs)
    a: "Node"


Node = Union[Num, Var, Neg, Bin, Fn]
_OPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


def parse(text: str, variables: tuple[str, ...]) -> Node:
    """Parse ``text`` over ``variables``.

    Raises
    ------
    ExprError
        On a syntax error or anything outside the grammar.
    """
    if not isinstance(text, str):
        raise ExprError(f"expected an expression string, got {type(text).__name__} {text!r}")
    if not text.strip():
        raise ExprError("empty expression")
    if len(text) > MAX_LENGTH:
        raise ExprError(f"longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as e:
        raise ExprError(f"syntax error at column {e.offset or 0}: {e.msg}") from None
    except (RecursionError, MemoryError):
        raise ExprError("too deeply nested") from None

    def build(n: ast.AST) -> Node:
        where = f" at column {getattr(n, 'col_offset', 0) + 1}"
        if isinstance(n, ast.Constant):
            if isinstance(n.value, bool) or not isinstance(n.value, (int, float)):
                raise ExprError(f"only numbers are allowed as constants, got {n.value!r}{where}")
            return Num(float(n.value))
        if isinstance(n, ast.Name):
            if n.id in variables:
                return Var(n.id)
            if n.id in CONSTANTS:
                return Num(CONSTANTS[n.id])
            known = ", ".join([*variables, *CONSTANTS, *FUNCTIONS])
            raise ExprError(f"unknown name {n.id!r}{where} (known: {known})")
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
            a = build(n.operand)
            return Neg(a) if isinstance(n.op, ast.USub) else a
        if isinstance(n, ast.BinOp) and type(n.op) in _OPS:
            return Bin(_OPS[type(n.op)], build(n.left), build(n.right))
        if isinstance(n, ast.Call):
            if not isinstance(n.func, ast.Name) or n.func.id not in FUNCTIONS:
                what = ast.unparse(n.func)
                raise ExprError(f"{what!r} is not an allowed function{where} (allowed: {', '.join(FUNCTIONS)})")
            if len(n.args) != 1 or n.keywords:
                raise ExprError(f"{n.func.id} takes exactly one argument{where}")
            return Fn(n.func.id, build(n.args[0]))
        if isinstance(n, ast.Attribute):
            raise ExprError(f"attribute access is not allowed{where}")
        raise ExprError(f"{type(n).__name__} is not allowed in an expression{where}")

    try:
        node = build(tree.body)
        derivative(node, variables[0])  # deep trees fail here, not later in the renderer
    except RecursionError:
        raise ExprError(f"too deeply nested (more than about {MAX_DEPTH} levels)") from None
    if _depth(node) > MAX_DEPTH:
        raise ExprError(f"too deeply nested (more than {MAX_DEPTH} levels)")
    return node


def _depth(n: Node) -> int:
    if isinstance(n, (Num, Var)):
        return 1
    if isinstance(n, Bin):
        return 1 + max(_depth(n.a), _depth(n.b))
    return 1 + _depth(n.a)


def evaluate(node: Node, env: dict[str, np.ndarray]) -> np.ndarray:
    """Evaluate in float64 over the arrays in ``env`` (NaN where a function is undefined)."""
    with np.errstate(all="ignore"):
        return np.asarray(_eval(node, env), dtype=np.float64)


def _eval(n: Node, env):
    if isinstance(n, Num):
        return n.value
    if isinstance(n, Var):
        return env[n.name]
    if isinstance(n, Neg):
        return -_eval(n.a, env)
    if isinstance(n, Fn):
        return _NUMPY[n.name](_eval(n.a, env))
    a, b = _eval(n.a, env), _eval(n.b, env)
    if n.op == "+":
        return a + b
    if n.op == "-":
        return a - b
    if n.op == "*":
        return a * b
    if n.op == "/":
        return a / b
    return np.power(a, b)


# --- exact derivatives ----------------------------------------------------------------------

def _add(a, b):
    if a == Num(0.0):
        return b
    if b == Num(0.0):
        return a
    if isinstance(a, Num) and isinstance(b, Num):
        return Num(a.value + b.value)
    return Bin("+", a, b)


def _sub(a, b):
    if b == Num(0.0):
        return a
    if a == Num(0.0):
        return _neg(b)
    return Bin("-", a, b)


def _neg(a):
    if isinstance(a, Num):
        return Num(-a.value)
    return a.a if isinstance(a, Neg) else Neg(a)


def _mul(a, b):
    if a == Num(0.0) or b == Num(0.0):
        return Num(0.0)
    if a == Num(1.0):
        return b
    if b == Num(1.0):
        return a
    if isinstance(a, Num) and isinstance(b, Num):
        return Num(a.value * b.value)
    return Bin("*", a, b)


def _div(a, b):
    if a == Num(0.0):
        return Num(0.0)
    if b == Num(1.0):
        return a
    return Bin("/", a, b)


def derivative(n: Node, var: str) -> Node:
    """d n / d var, as a tree (chain rule, lightly simplified)."""
    if isinstance(n, Num):
        return Num(0.0)
    if isinstance(n, Var):
        return Num(1.0 if n.name == var else 0.0)
    if isinstance(n, Neg):
        return _neg(derivative(n.a, var))
    if isinstance(n, Bin):
        da, db = derivative(n.a, var), derivative(n.b, var)
        if n.op == "+":
            return _add(da, db)
        if n.op == "-":
            return _sub(da, db)
        if n.op == "*":
            return _add(_mul(da, n.b), _mul(n.a, db))
        if n.op == "/":
            return _div(_sub(_mul(da, n.b), _mul(n.a, db)), Bin("**", n.b, Num(2.0)))
        # a ** b
        if db == Num(0.0):  # constant exponent: b·a^(b−1)·a'
            return _mul(_mul(n.b, Bin("**", n.a, _sub(n.b, Num(1.0)))), da)
        # general: a^b · (b'·log a + b·a'/a)
        return _mul(n, _add(_mul(db, Fn("log", n.a)), _div(_mul(n.b, da), n.a)))
    da = derivative(n.a, var)
    if da == Num(0.0):
        return Num(0.0)
    a = n.a
    outer = {
        "sin": lambda: Fn("cos", a),
        "cos": lambda: _neg(Fn("sin", a)),
        "tan": lambda: _div(Num(1.0), Bin("**", Fn("cos", a), Num(2.0))),
        "asin": lambda: _div(Num(1.0), Fn("sqrt", _sub(Num(1.0), Bin("**", a, Num(2.0))))),
        "acos": lambda: _neg(_div(Num(1.0), Fn("sqrt", _sub(Num(1.0), Bin("**", a, Num(2.0)))))),
        "atan": lambda: _div(Num(1.0), _add(Num(1.0), Bin("**", a, Num(2.0)))),
        "exp": lambda: n,
        "log": lambda: _div(Num(1.0), a),
        "sqrt": lambda: _div(Num(1.0), _mul(Num(2.0), n)),
        "abs": lambda: Fn("sign", a),
        "sign": lambda: Num(0.0),
    }[n.name]()
    return _mul(outer, da)


def to_text(n: Node) -> str:
    """The tree back as text (fully parenthesized), for messages and tests."""
    if isinstance(n, Num):
        return repr(n.value)
    if isinstance(n, Var):
        return n.name
    if isinstance(n, Neg):
        return f"(-{to_text(n.a)})"
    if isinstance(n, Fn):
        return f"{n.name}({to_text(n.a)})"
    return f"({to_text(n.a)} {n.op} {to_text(n.b)})"
