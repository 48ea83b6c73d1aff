"""The S-expression evaluator: semantics of each primitive, broadcasting, typed errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import snake

import lpcsg
from lpcsg.expr import Expression, ExpressionError

T = np.linspace(0, 2, 5)[:, None]
S = np.arange(4.0)[None, :]
ENV = {"time": T, "segment_id": S}


@pytest.mark.parametrize("text, want", [
    ("(+ time segment_id)", T + S),
    ("(- time segment_id)", T - S),
    ("(- time)", -T + 0 * S),
    ("(* 1.5708 time)", 1.5708 * T),
    ("(sin time)", np.sin(T)),
    ("(cos segment_id)", np.cos(S)),
    ("(nop time)", T),
    ("(sqr (- time 1.0))", (T - 1) ** 2),
    ("(sqrt (- 0.0 time))", np.sqrt(T)),
    ("(/ time 0.0)", np.ones_like(T)),
    ("(/ time 0.0000001)", np.ones_like(T)),
    ("(/ 1.0 (- time 0.3))", 1 / (T - 0.3)),
    ("2.0", np.float64(2.0)),
    ("  ( +   time\n 0.1 )  ", T + 0.1),
])
def test_primitives(text, want):
    got = Expression.parse(text).evaluate(ENV)
    np.testing.assert_allclose(np.broadcast_to(got, np.broadcast(want, got).shape),
                               np.broadcast_to(want, np.broadcast(want, got).shape))


def test_broadcasting_shape_and_dtype():
    e = Expression.parse("(sin (+ (* 1.5708 time) segment_id))")
    v = e.evaluate(ENV)
    assert v.shape == (5, 4) and v.dtype == np.float64
    assert e.variables == {"time", "segment_id"}
    assert Expression.parse("(+ 1.0 2.0)").evaluate({}).shape == ()


def test_division_at_the_threshold():
    e = Expression.parse("(/ 1.0 x)")
    v = e.evaluate({"x": np.array([1e-6, 9.99e-7, -1e-7, 2.0])})
    np.testing.assert_allclose(v, [1e6, 1.0, 1.0, 0.5])


def test_overflow_left_to_caller():
    v = Expression.parse("(* 1e200 (* 1e200 x))").evaluate({"x": np.array([1.0, -1.0])})
    assert np.isinf(v).all()


def test_parse_cache():
    assert Expression.parse("(sin time)") is Expression.parse("(sin time)")


@pytest.mark.parametrize("text, pos, words", [
    ("", 0, "empty"),
    ("(", 0, "without an operator"),
    ("(foo time)", 1, "unknown operator 'foo'"),
    ("(sin time", 1, "unclosed '('"),
    ("(sin time))", 10, "unbalanced ')'"),
    ("(sin time time)", 1, "takes 1 argument"),
    ("(+ time)", 1, "takes 2 argument"),
    ("(- a b c)", 1, "takes 1 or 2 argument"),
    ("(sin 1.2.3)", 5, "neither a number nor a variable"),
    ("time time", 5, "after the end"),
    ("(sin sin)", 5, "neither a number"),
    ("(sin 1_0)", 5, "neither a number"),
])
def test_parse_errors_name_position(text, pos, words):
    with pytest.raises(ExpressionError) as ei:
        Expression.parse(text)
    assert ei.value.position == pos
    assert words in str(ei.value) and f"position {pos}" in str(ei.value)


def test_missing_variable_is_typed():
    # 'nan' is a variable name here, not a number
    with pytest.raises(ExpressionError, match="variable 'nan' not given"):
        Expression.parse("(sin nan)").evaluate({"x": 1.0})


def test_nesting_limit():
    deep = "(sin " * 1000 + "x" + ")" * 1000
    with pytest.raises(ExpressionError, match="nested deeper"):
        Expression.parse(deep)
    ok = "(sin " * 300 + "x" + ")" * 300
    assert Expression.parse(ok).evaluate({"x": 0.0}) == 0.0


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_every_snake_phenotype_evaluates(seed):
    g = snake()
    t = lpcsg.grow(g, np.random.default_rng(seed), 14, max_size=200)
    h, v = lpcsg.phenotype(t).split(" ; ")
    for part in (h, v):
        out = np.broadcast_to(Expression.parse(part).evaluate(ENV), (5, 4))
        assert out.shape == (5, 4)


@pytest.mark.parametrize("prefix, infix", [
    ("(sin (+ (* 1.5708 time) segment_id))", "sin(pi/2 * time + segment_id)"),
    ("(- (- time 1.0) (- 0.5 time))", "time - 1.0 - (0.5 - time)"),
    ("(/ time (* 2.0 time))", "time / (2.0 * time)"),
    ("(- (+ time 1.0))", "-(time + 1.0)"),
    ("(sqr (nop (sqrt (- time))))", "sqr(sqrt(|-time|))"),
    ("(* (+ time 1.0) 3.1416)", "(time + 1.0) * pi"),
    ("(/ 1.0 1.5708)", "1.0 / (pi/2)"),
])
def test_to_infix_is_readable_and_keeps_precedence(prefix, infix):
    assert Expression.parse(prefix).to_infix() == infix
