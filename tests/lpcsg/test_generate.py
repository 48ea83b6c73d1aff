"""Generation: limits always respected, trees valid and derivable (property tests)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import check_tree, snake, symreg

import lpcsg
from lpcsg import TreeError

SNAKE, SYMREG = snake(), symreg()
PROP = settings(max_examples=150, deadline=None)


@PROP
@given(seed=st.integers(0, 2**32 - 1), max_depth=st.integers(3, 16),
       max_size=st.integers(5, 120), method=st.sampled_from(["grow", "full"]),
       which=st.sampled_from(["snake", "symreg"]))
def test_generated_trees_respect_limits(seed, max_depth, max_size, method, which):
    g = SNAKE if which == "snake" else SYMREG
    rng = np.random.default_rng(seed)
    if max_depth < g.start_rule.min_depth or max_size < g.start_rule.min_size:
        with pytest.raises(TreeError):
            lpcsg.generate(g, rng, max_depth, method=method, max_size=max_size)
        return
    t = lpcsg.generate(g, rng, max_depth, method=method, max_size=max_size)
    check_tree(t, g, max_depth, max_size)


def test_full_reaches_the_depth():
    rng = np.random.default_rng(0)
    for d in range(4, 12):
        t = lpcsg.full(SNAKE, rng, d, max_size=10_000)
        assert d - 1 <= lpcsg.depth(t) <= d


def test_ramped_half_and_half():
    rng = np.random.default_rng(0)
    trees = lpcsg.ramped_half_and_half(SNAKE, rng, 60, 4, 10, max_size=300)
    assert len(trees) == 60
    for t in trees:
        check_tree(t, SNAKE, 10, 300)
    assert len({lpcsg.phenotype(t) for t in trees}) == 60  # duplicates redrawn
    assert max(lpcsg.depth(t) for t in trees) >= 9


def test_same_seed_same_trees():
    a = lpcsg.ramped_half_and_half(SNAKE, np.random.default_rng(5), 20, 4, 8)
    b = lpcsg.ramped_half_and_half(SNAKE, np.random.default_rng(5), 20, 4, 8)
    assert [lpcsg.to_xml(t) for t in a] == [lpcsg.to_xml(t) for t in b]


def test_subtree_of_a_given_nonterminal():
    t = lpcsg.grow(SNAKE, np.random.default_rng(0), 6, nonterminal="STM")
    assert t.get("nt") == "STM"
    lpcsg.validate(t, SNAKE, nonterminal="STM")


def test_unknown_method():
    with pytest.raises(ValueError, match="valid names: full, grow"):
        lpcsg.generate(SNAKE, np.random.default_rng(0), 6, method="half")


def test_uniform_choice_is_uniform():
    rng = np.random.default_rng(0)
    counts = np.zeros(21)
    for _ in range(4000):
        t = lpcsg.grow(SNAKE, rng, 1, nonterminal="CONST_x10")
        counts[int(t.get("alt"))] += 1
    assert counts.min() > 4000 / 21 * 0.7
