"""Golden tests of the BNF dialect, the load-time errors and the grammar analysis."""

from __future__ import annotations

import warnings

import pytest
from lpcsg_testkit import FIXTURES, check_grammar, snake, symreg

from lpcsg import Grammar, GrammarError, GrammarWarning


def load(name: str) -> Grammar:
    return Grammar.from_file(FIXTURES / name)


def alts(g: Grammar, nt: str) -> list[tuple]:
    return [a.symbols for a in g.rules[nt].alternatives]


def T(s):
    return (False, s)


def N(s):
    return (True, s)


# -- dialect features -----------------------------------------------------------------------------

def test_comments_outside_quotes_only():
    g = load("dialect_comments.bnf")
    assert alts(g, "s") == [(T("a"),), (T("b"),), (N("q"),)]
    assert alts(g, "q") == [(T("#"),), (T("# not a comment"),)]


def test_quoted_terminals_and_escapes():
    g = load("dialect_quotes.bnf")
    got = [a[0][1] if a else None for a in alts(g, "s")]
    assert got == ["|", "#", "<", '"', "'", 'a"b', "tab\there", "line\nbreak", "", "\\",
                   "  spaced  "]


def test_continuation_lines():
    g = load("dialect_continuation.bnf")
    assert alts(g, "s") == [(N("a"),), (N("b"),), (T("c"),)]
    assert alts(g, "a") == [(T("x"),), (T("y"),)]
    assert alts(g, "b") == [(T("z"),), (T("w"),)]


def test_ge_range():
    g = load("dialect_ge_range.bnf")
    assert alts(g, "d") == [(T("0"),), (T("1"),), (T("2"),), (T("3"),)]
    assert alts(g, "s") == [(N("d"),), (N("d"), N("d"))]


def test_unquoted_text_kept_exactly():
    g = load("dialect_spaces.bnf")
    assert alts(g, "s")[0] == (T("("), N("op"), T(" "), N("s"), T(" "), N("s"), T(")"))
    assert alts(g, "s")[1] == (T("x"),)


def test_first_rule_is_start_and_adjacent_terminals_join():
    g = Grammar.from_text("<b> ::= 'x' \"y\"z <c>\n<c> ::= q")
    assert g.start == "b"
    assert alts(g, "b") == [(T("x yz "), N("c"))] or alts(g, "b") == [(T('x yz '), N("c"))]


def test_lone_angle_bracket_is_a_terminal():
    g = Grammar.from_text("<cmp> ::= < | > | <= | '<'")
    assert [a[0][1] for a in alts(g, "cmp")] == ["<", ">", "<=", "<"]


def test_crlf_and_bom():
    g = Grammar.from_text("\ufeff<s> ::= a\r\n     | b\r\n")
    assert alts(g, "s") == [(T("a"),), (T("b"),)]


# -- errors, each naming file, line and column ------------------------------------------------------

@pytest.mark.parametrize("name, line, col, words", [
    ("err_undefined.bnf", 2, 9, "undefined nonterminal <b>"),
    ("err_duplicate.bnf", 3, 1, "duplicate rule <s> (first defined at line 1)"),
    ("err_unclosed.bnf", 2, 9, "unclosed quote"),
    ("err_bad_range.bnf", 2, 9, "bad GE_RANGE:x"),
    ("err_nonterminating.bnf", 2, 1, "<a> can never derive a finite string"),
])
def test_error_names_file_line_column(name, line, col, words):
    with pytest.raises(GrammarError) as ei:
        load(name)
    e = ei.value
    assert (e.line, e.column) == (line, col)
    assert str(e).startswith(f"{FIXTURES / name}:{line}:{col}: ")
    assert words in str(e)


@pytest.mark.parametrize("text, words, line", [
    ("", "no rules", 1),
    ("# only a comment\n", "no rules", 1),
    ("junk\n<s> ::= a", "text before the first rule", 1),
    ("<s> ::= a | | b", "empty alternative", 1),
    ("<s> ::= a\n  |\n", "empty alternative", 2),
    ("<s> ::= GE_RANGE:0", "bad GE_RANGE:0", 1),
    ("<s> ::= GE_RANGE:-3", "bad GE_RANGE:-3", 1),
    ("<s> ::= GE_RANGE:99999999", "bad GE_RANGE", 1),
    ("<s> ::= GE_RANGE:3 <s>", "whole alternative", 1),
    ("<s> ::= <s>", "can never derive", 1),
    ("<s> ::= 'a\x01'", "not allowed in XML", 1),
    ("<s> ::= a\n<t> ::= 'x\n", "unclosed quote", 2),
])
def test_inline_errors(text, words, line):
    with pytest.raises(GrammarError) as ei, warnings.catch_warnings():
        warnings.simplefilter("ignore", GrammarWarning)
        Grammar.from_text(text, source="inline.bnf")
    assert words in str(ei.value)
    assert ei.value.line == line
    assert str(ei.value).startswith(f"inline.bnf:{line}:")


def test_missing_file_is_a_grammar_error(tmp_path):
    with pytest.raises(GrammarError, match="cannot read"):
        Grammar.from_file(tmp_path / "nope.bnf")


def test_bad_utf8_names_line(tmp_path):
    p = tmp_path / "bad.bnf"
    p.write_bytes(b"<s> ::= a\n<t> ::= \xff\n")
    with pytest.raises(GrammarError) as ei:
        Grammar.from_file(p)
    assert ei.value.line == 2 and "UTF-8" in str(ei.value)


def test_unreachable_warns_with_line():
    with pytest.warns(GrammarWarning, match=r"warn_unreachable.bnf:2:1: <orphan> is not reachable"):
        load("warn_unreachable.bnf")


def test_shipped_grammars_load_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        snake()
        symreg()


# -- analysis ------------------------------------------------------------------------------------------

def test_snake_grammar_is_figure_1():
    g = snake()
    assert g.start == "GP"
    assert set(g.rules) == {"GP", "STM", "STM1", "STM2", "OP1", "OP2", "VAR", "CONST_x10",
                            "CONST_PI"}
    assert [a.terminals for a in g.rules["OP1"].alternatives] == [
        ("sin",), ("cos",), ("nop",), ("-",), ("sqr",), ("sqrt",)]
    assert [a.terminals[0] for a in g.rules["OP2"].alternatives] == ["+", "-", "*", "/"]
    assert [a.terminals[0] for a in g.rules["CONST_x10"].alternatives] == [
        f"{i / 10:.1f}" for i in range(21)]
    assert [a.terminals[0] for a in g.rules["CONST_PI"].alternatives] == ["3.1416", "1.5708"]
    assert alts(g, "GP") == [(N("STM"), T(" ; "), N("STM"))]
    # P_M: rules 2, 4, 6, 7, 8 and 9 of Figure 1; P_S: 1, 3, 5.
    assert g.p_m == {"STM", "OP1", "OP2", "VAR", "CONST_x10", "CONST_PI"}
    assert g.p_s == {"GP", "STM1", "STM2"}


def test_min_depths_and_recursion():
    g = snake()
    r = g.rules
    assert {n: r[n].min_depth for n in r} == {
        "GP": 3, "STM": 2, "STM1": 3, "STM2": 3, "OP1": 1, "OP2": 1, "VAR": 1, "CONST_x10": 1,
        "CONST_PI": 1}
    assert [a.min_depth for a in r["STM"].alternatives] == [4, 4, 2, 2, 2]
    assert [a.recursive for a in r["STM"].alternatives] == [True, True, False, False, False]
    assert g.recursive == {"STM", "STM1", "STM2"}
    assert r["GP"].min_size == 5 and r["STM2"].min_size == 6


def test_analysis_is_cached():
    g = snake()
    assert g.p_m is g.p_m


def test_tags_are_unique_xml_names():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GrammarWarning)
        g = Grammar.from_text("<a-b> ::= <a_b> | <1x> | <xml:y>\n<a_b> ::= p\n<1x> ::= q\n"
                              "<xml:y> ::= r")
    tags = [r.tag for r in g.rules.values()]
    assert len(set(tags)) == 4
    assert tags[0] == "a-b" and tags[1] == "a_b"
    assert all(t[0].isalpha() or t[0] == "_" for t in tags)


@pytest.mark.parametrize("name", ["snake", "symreg", "dialect_quotes.bnf", "dialect_spaces.bnf",
                                  "dialect_continuation.bnf", "dialect_ge_range.bnf",
                                  "dialect_comments.bnf"])
def test_grammar_invariants(name):
    g = snake() if name == "snake" else symreg() if name == "symreg" else load(name)
    check_grammar(g)
