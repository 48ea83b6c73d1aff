"""Shared invariant checks for lpcsg tests (imported by the test modules of this folder)."""

from __future__ import annotations

import functools
import warnings
from pathlib import Path

import numpy as np

import lpcsg

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parent / "grammars"
SNAKE = ROOT / "grammars" / "snake.bnf"
SYMREG = ROOT / "grammars" / "symreg.bnf"


def snake() -> lpcsg.Grammar:
    return lpcsg.Grammar.from_file(SNAKE)


def symreg() -> lpcsg.Grammar:
    return lpcsg.Grammar.from_file(SYMREG)


def derives(grammar: lpcsg.Grammar, text: str, nt: str | None = None, limit: int = 200) -> bool:
    """True if ``text`` is derivable from ``nt`` (a memoised recogniser, independent of the
    tree code: it sees only the grammar's symbols)."""

    rules = grammar.rules

    @functools.cache
    def ends(name: str, start: int, budget: int) -> frozenset[int]:
        if budget <= 0:
            return frozenset()
        out: set[int] = set()
        for alt in rules[name].alternatives:
            pos = {start}
            for is_nt, s in alt.symbols:
                nxt: set[int] = set()
                for p in pos:
                    if is_nt:
                        nxt |= ends(s, p, budget - 1)
                    elif text.startswith(s, p):
                        nxt.add(p + len(s))
                pos = nxt
                if not pos:
                    break
            out |= pos
        return frozenset(out)

    return len(text) in ends(grammar.start if nt is None else nt, 0, limit)


def check_tree(tree, grammar: lpcsg.Grammar, max_depth: int | None = None,
               max_size: int | None = None) -> None:
    """Every invariant a tree must hold: valid, within limits, XML round trip, derivable."""
    lpcsg.validate(tree, grammar)
    if max_depth is not None:
        assert lpcsg.depth(tree) <= max_depth, (lpcsg.depth(tree), max_depth)
    if max_size is not None:
        assert lpcsg.size(tree) <= max_size, (lpcsg.size(tree), max_size)
    xml = lpcsg.to_xml(tree)
    back = lpcsg.from_xml(xml, grammar)
    assert lpcsg.to_xml(back) == xml
    assert lpcsg.phenotype(back) == lpcsg.phenotype(tree)
    assert derives(grammar, lpcsg.phenotype(tree)), lpcsg.phenotype(tree)


def check_grammar(grammar: lpcsg.Grammar, seed: int = 0, n: int = 20) -> None:
    """Grammar-level invariants: BNF round trip, equality, generation within limits."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", lpcsg.GrammarWarning)
        again = lpcsg.Grammar.from_text(grammar.to_bnf(), source="<round trip>")
    assert again == grammar and hash(again) == hash(grammar)
    rng = np.random.default_rng(seed)
    d0 = grammar.start_rule.min_depth
    for i in range(n):
        d = d0 + i % 6
        method = "grow" if i % 2 else "full"
        t = lpcsg.generate(grammar, rng, d, method=method, max_size=200)
        check_tree(t, grammar, d, 200)
