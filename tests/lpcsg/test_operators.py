"""Crossover, canonical and LMS-biased mutation, tournament: limits, validity, typing."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import check_tree, snake

import lpcsg
from lpcsg import Limits

SNAKE = snake()
PROP = settings(max_examples=80, deadline=None)


def population(seed, n=12, max_depth=10, max_size=80):
    return lpcsg.ramped_half_and_half(SNAKE, np.random.default_rng(seed), n, 4, max_depth,
                                      max_size=max_size)


@PROP
@given(seed=st.integers(0, 2**32 - 1), max_depth=st.integers(10, 16),
       max_size=st.integers(80, 150))
def test_crossover_respects_limits_and_types(seed, max_depth, max_size):
    pop = population(seed)
    rng = np.random.default_rng(seed)
    lim = Limits(max_depth, max_size)
    before = [lpcsg.to_xml(t) for t in pop]
    for i in range(10):
        child = lpcsg.crossover(pop[i], pop[i + 1], rng, lim)
        check_tree(child, SNAKE, max_depth, max_size)
    assert [lpcsg.to_xml(t) for t in pop] == before  # parents untouched


@PROP
@given(seed=st.integers(0, 2**32 - 1), max_depth=st.integers(10, 16),
       max_size=st.integers(80, 150), sub=st.integers(1, 8))
def test_mutation_respects_limits(seed, max_depth, max_size, sub):
    pop = population(seed)
    rng = np.random.default_rng(seed)
    lim = Limits(max_depth, max_size)
    before = [lpcsg.to_xml(t) for t in pop]
    for t in pop:
        m = lpcsg.subtree_mutation(t, SNAKE, rng, lim, max_subtree_depth=sub)
        check_tree(m, SNAKE, max_depth, max_size)
    assert [lpcsg.to_xml(t) for t in pop] == before


@PROP
@given(seed=st.integers(0, 2**32 - 1), ctx=st.sampled_from(["preceding", "ancestors"]),
       k=st.integers(1, 4))
def test_lms_mutation_respects_limits(seed, ctx, k):
    pop = population(seed)
    rng = np.random.default_rng(seed)
    lim = Limits(12, 90)
    extractor = lpcsg.make_context(ctx, SNAKE, k)
    table = lpcsg.LmsTable(SNAKE, 4, 10, 60)
    table.update(pop[:5], extractor, 0)
    chooser = lpcsg.make_chooser("learned", table)
    for t in pop:
        m = lpcsg.subtree_mutation(t, SNAKE, rng, lim, max_subtree_depth=6, chooser=chooser,
                                   context=extractor)
        check_tree(m, SNAKE, 12, 90)


def test_crossover_swaps_same_tag_only():
    g = SNAKE
    rng = np.random.default_rng(3)
    pop = population(3, n=30)
    lim = Limits(20, 300)
    changed = 0
    for i in range(29):
        c = lpcsg.crossover(pop[i], pop[i + 1], rng, lim)
        lpcsg.validate(c, g)  # a swap across types would fail validation
        changed += lpcsg.to_xml(c) != lpcsg.to_xml(pop[i])
    assert changed > 10


def test_mutation_changes_trees():
    rng = np.random.default_rng(0)
    pop = population(0, n=30)
    lim = Limits(20, 300)
    changed = sum(lpcsg.to_xml(lpcsg.subtree_mutation(t, SNAKE, rng, lim)) != lpcsg.to_xml(t)
                  for t in pop)
    assert changed > 15


def test_learned_mutation_follows_the_table():
    # A table that saw only 'sin' for OP1 in every context makes LMS mutation pick 'sin'
    # whenever OP1 is regrown in a learned context.
    g = SNAKE
    ext = lpcsg.make_context("ancestors", g, 1)
    src = lpcsg.from_xml(
        '<GP nt="GP" alt="0"><STM nt="STM" alt="0"><STM1 nt="STM1" alt="0">(<OP1 nt="OP1" '
        'alt="0">sin</OP1> <STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM>)</STM1>'
        '</STM> ; <STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM></GP>', g)
    table = lpcsg.LmsTable(g, 4, 0, 500)
    table.update([src], ext, 0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        assert table.get_production((("STM1", 0),), "OP1", rng) == 0


def test_tournament_prefers_fitter():
    rng = np.random.default_rng(0)
    fit = np.arange(100, dtype=float)
    w = lpcsg.tournament(fit, 2000, 2, rng)
    assert w.shape == (2000,)
    assert fit[w].mean() > 60  # E[max of 2 uniform] = 2/3 of the range
    assert (lpcsg.tournament(fit, 50, 100_000, rng) == 99).all()
