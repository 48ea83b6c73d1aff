"""The loader never hangs and never raises anything but GrammarError (hypothesis fuzzing)."""

from __future__ import annotations

import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lpcsg_testkit import FIXTURES, SNAKE, SYMREG, check_grammar

from lpcsg import Grammar, GrammarError

VALID = [SNAKE.read_text(), SYMREG.read_text()] + [
    p.read_text() for p in sorted(FIXTURES.glob("dialect_*.bnf"))]
PIECES = ["<", ">", "::=", "|", "#", "'", '"', "\\", "\n", " ", "GE_RANGE:", "3", "<a>", "<b>",
          "<s>", "x", "(", ")", "''", "\r\n", "\t", "::", "=", "\x00", "é"]

FUZZ = settings(max_examples=300, deadline=2000, suppress_health_check=[HealthCheck.too_slow])


def load_or_grammar_error(text: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            g = Grammar.from_text(text, source="fuzz")
        except GrammarError as e:
            assert str(e).startswith("fuzz:")
            assert e.line >= 0 and e.column >= 0
            return
    # Whatever loads must be usable: generation within limits, BNF round trip.
    check_grammar(g, n=3)


@FUZZ
@given(st.text(max_size=300))
def test_random_text(text):
    load_or_grammar_error(text)


@FUZZ
@given(st.lists(st.sampled_from(PIECES), max_size=60).map("".join))
def test_random_bnf_pieces(text):
    load_or_grammar_error(text)


@FUZZ
@given(st.sampled_from(VALID), st.data())
def test_mutated_valid_grammars(text, data):
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        op = data.draw(st.sampled_from(["insert", "delete", "replace"]))
        piece = data.draw(st.sampled_from(PIECES))
        if op == "insert":
            text = text[:i] + piece + text[i:]
        elif op == "delete":
            text = text[:i] + text[i + data.draw(st.integers(1, 5)):]
        else:
            text = text[:i] + piece + text[i + len(piece):]
    load_or_grammar_error(text)


def test_large_ge_range_is_fast():
    g = Grammar.from_text("<s> ::= GE_RANGE:10000")
    assert len(g.rules["s"].alternatives) == 10000


def test_long_chain_does_not_recurse():
    n = 3000
    text = "".join(f"<n{i}> ::= (<n{i + 1}>) | <n{i + 1}><n{i + 1}>\n" for i in range(n))
    g = Grammar.from_text(text + f"<n{n}> ::= z\n")
    assert g.rules["n0"].min_depth == n + 1
    assert g.rules["n0"].min_size == n + 1
    assert not g.recursive
