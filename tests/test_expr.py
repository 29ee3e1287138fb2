"""Expressions: the safe parser, NumPy evaluation and exact derivatives."""

from __future__ import annotations

import numpy as np
import pytest

from wgshade.scene.expr import ExprError, _eval, derivative, evaluate, parse

X = np.linspace(0.1, 0.9, 17)
ENV = {"u": X, "v": 1.0 - 0.5 * X}


@pytest.mark.parametrize("text,expected", [
    ("u + v * 2", X + 2 * (1 - 0.5 * X)),
    ("-u ** 2", -(X ** 2)),  # ** binds tighter than unary minus, as in Python
    ("2 ** -u", 2.0 ** -X),
    ("(u - v) / (u + v)", (X - (1 - 0.5 * X)) / (X + 1 - 0.5 * X)),
    ("sin(pi * u) + cos(e * v)", np.sin(np.pi * X) + np.cos(np.e * (1 - 0.5 * X))),
    ("sqrt(abs(u - 0.5)) + log(exp(v)) + atan(u) + asin(u) + acos(v) + tan(u)",
     np.sqrt(np.abs(X - 0.5)) + (1 - 0.5 * X) + np.arctan(X) + np.arcsin(X) + np.arccos(1 - 0.5 * X) + np.tan(X)),
])
def test_evaluate(text, expected):
    assert np.allclose(evaluate(parse(text, ("u", "v")), ENV), expected, rtol=1e-14)


@pytest.mark.parametrize("text", [
    "u * v", "u / v", "u ** 3", "u ** v", "v ** 2.5", "sin(u * v)", "cos(u) * exp(v)", "tan(u)",
    "asin(u)", "acos(u)", "atan(u / v)", "log(u + v)", "sqrt(u * u + v)", "-(u - v) ** 2",
    "2 ** u", "e ** (u * v)",
])
def test_derivatives_are_exact(text):
    """Against complex-step differentiation (the same tree evaluated at var + ih), which is
    exact to rounding for analytic functions."""
    node = parse(text, ("u", "v"))
    for var in ("u", "v"):
        d = evaluate(derivative(node, var), ENV)
        h = 1e-30
        env = {k: (val + 1j * h if k == var else val + 0j) for k, val in ENV.items()}
        cs = np.asarray(_eval(node, env)).imag / h
        assert np.allclose(d, cs, rtol=1e-12, atol=1e-12), (text, var)


def test_derivative_of_abs_is_the_sign():
    node = parse("abs(u - 0.5) * v", ("u", "v"))
    assert np.allclose(evaluate(derivative(node, "u"), ENV), np.sign(X - 0.5) * ENV["v"])


@pytest.mark.parametrize("text,fault", [
    ("__import__('os')", "not an allowed function"),
    ("u.real", "attribute access"),
    ("foo + 1", "unknown name 'foo'"),
    ("x + 1", "unknown name 'x'"),
    ("u +", "syntax error"),
    ("", "empty"),
    ("sin(u, v)", "exactly one argument"),
    ("u[0]", "not allowed"),
    ("lambda: 1", "not allowed"),
    ("'a'", "only numbers"),
    ("u if v else 1", "not allowed"),
    ("u // 2", "not allowed"),
    ("(lambda: 1)()", "not an allowed function"),
    ("+".join(["u"] * 400), "too deeply nested"),
    ("(" * 300 + "u" + ")" * 300, "too deeply nested|syntax error"),
    ("u" * 10_001, "longer than"),
])
def test_rejects_malformed_and_unsafe(text, fault):
    with pytest.raises(ExprError, match=fault):
        parse(text, ("u", "v"))
