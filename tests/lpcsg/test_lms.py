"""LmsTable: rewards, probabilities per (context, LHS), ageing, bounds, Figure 4 sampling."""

from __future__ import annotations

import json
import math
from collections import defaultdict

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import snake

import lpcsg
from lpcsg import LmsTable

G = snake()
EXT = lpcsg.make_context("preceding", G, 3)


def pool(seed, n=10):
    return lpcsg.ramped_half_and_half(G, np.random.default_rng(seed), n, 4, 10, max_size=200)


def sums(table):
    s = defaultdict(float)
    for e in table.entries():
        s[(e.context, e.lhs)] += e.probability
    return s


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), gens=st.integers(1, 8), lo=st.integers(0, 60),
       span=st.integers(1, 80), age=st.integers(1, 5))
def test_probabilities_sum_to_one_and_bounds_hold(seed, gens, lo, span, age):
    t = LmsTable(G, max_age=age, min_entries=lo, max_entries=lo + span)
    for gen in range(gens):
        t.update(pool(seed + gen, 6), EXT, gen)
        assert len(t) <= lo + span
        for v in sums(t).values():
            assert math.isclose(v, 1.0, rel_tol=1e-12)
        for e in t.entries():
            assert 0 < e.probability <= 1 and e.reward > 0
            # Entries too old survive only to keep the table at its lower bound.
            if gen - e.generation_added >= age:
                assert len(t) <= lo


def test_rank_reward_and_aggregation():
    g = G
    a = lpcsg.from_xml('<GP nt="GP" alt="0"><STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time'
                       '</VAR></STM> ; <STM nt="STM" alt="2"><VAR nt="VAR" alt="1">segment_id'
                       '</VAR></STM></GP>', g)
    b = lpcsg.from_xml('<GP nt="GP" alt="0"><STM nt="STM" alt="2"><VAR nt="VAR" alt="1">'
                       'segment_id</VAR></STM> ; <STM nt="STM" alt="3"><CONST_x10 nt="CONST_x10"'
                       ' alt="0">0.0</CONST_x10></STM></GP>', g)
    t = LmsTable(g, 4, 0, 500)
    t.update([a, b], EXT, 7)  # a ranks first: reward 1, b: 0.5
    start = (None, None, None)
    assert t.probabilities(start, "STM") == {2: 1.0}
    assert t.probabilities(start, "VAR") == pytest.approx({0: 1 / 1.5, 1: 0.5 / 1.5})
    assert t.probabilities((None, None, "time"), "STM") == {2: 1.0}
    assert t.probabilities((None, None, "segment_id"), "STM") == {3: 1.0}
    assert {e.generation_added for e in t.entries()} == {7}
    assert len(t) == 7


def test_ageing_deletes_entries_added_max_age_generations_ago():
    t = LmsTable(G, max_age=4, min_entries=0, max_entries=10_000)
    t.update(pool(0, 3), EXT, 0)
    first = {(e.context, e.lhs, e.alt) for e in t.entries()}
    for gen in (1, 2, 3):
        t.update([], EXT, gen)
        assert {(e.context, e.lhs, e.alt) for e in t.entries()} == first
    t.update([], EXT, 4)
    assert len(t) == 0


def test_lower_bound_keeps_youngest_then_best():
    t = LmsTable(G, max_age=1, min_entries=5, max_entries=500)
    t.update(pool(1, 4), EXT, 0)
    assert len(t) > 5
    top5 = sorted((e.reward for e in t.entries()), reverse=True)[:5]
    t.update([], EXT, 1)  # everything is old and equally so: keep the 5 highest rewards
    assert sorted((e.reward for e in t.entries()), reverse=True) == top5
    t.update(pool(2, 1), EXT, 2)  # young entries come first, old ones only fill up to 5
    young = [e for e in t.entries() if e.generation_added == 2]
    assert len(t) == max(5, len(young))


def test_upper_bound_drops_lowest_reward():
    t = LmsTable(G, max_age=4, min_entries=0, max_entries=20)
    big = LmsTable(G, max_age=4, min_entries=0, max_entries=10_000)
    p = pool(2, 10)
    t.update(p, EXT, 0)
    big.update(p, EXT, 0)
    assert len(t) == 20 and len(big) > 20
    cut = sorted((e.reward for e in big.entries()), reverse=True)[19]
    assert min(e.reward for e in t.entries()) >= cut


def test_get_production_samples_learned_distribution():
    t = LmsTable(G, 4, 0, 500)
    ctx = ("1.5708", "+", "sqrt")
    # Figure 2's distribution for STM in this context.
    for alt, r in zip(range(5), [0.34, 0.0, 0.07, 0.43, 0.16]):
        if r:
            t._groups.setdefault((ctx, "STM"), {})[alt] = [r, 0]
    rng = np.random.default_rng(0)
    draws = np.bincount([t.get_production(ctx, "STM", rng) for _ in range(20000)], minlength=5)
    assert draws[1] == 0
    assert np.allclose(draws / 20000, [0.34, 0, 0.07, 0.43, 0.16], atol=0.015)
    # Restricted to allowed alternatives (depth limit): renormalised over what is left.
    d2 = np.bincount([t.get_production(ctx, "STM", rng, [2, 3, 4]) for _ in range(6600)],
                     minlength=5)
    assert d2[0] == d2[1] == 0
    assert np.allclose(d2[2:] / 6600, np.array([0.07, 0.43, 0.16]) / 0.66, atol=0.02)
    # No learned alternative allowed -> uniform over allowed.
    d3 = np.bincount([t.get_production(ctx, "STM", rng, [1]) for _ in range(10)], minlength=5)
    assert d3[1] == 10


def test_unseen_context_is_uniform():
    t = LmsTable(G, 4, 0, 500)
    rng = np.random.default_rng(0)
    d = np.bincount([t.get_production(("x", "y", "z"), "OP1", rng) for _ in range(6000)],
                    minlength=6)
    assert d.min() > 800


def test_round_trip_and_snapshot():
    t = LmsTable(G, 4, 10, 100)
    for gen in range(3):
        t.update(pool(gen, 5), EXT, gen)
    d = json.loads(json.dumps(t.to_dict()))
    back = LmsTable.from_dict(d, G)
    assert back == t and back.entries() == t.entries()
    snap = json.loads(json.dumps(t.snapshot()))
    assert len(snap) == len(t)
    assert set(snap[0]) == {"context", "lhs", "alt", "rhs", "reward", "probability",
                            "generation_added"}
    c = t.copy()
    c.update(pool(9, 5), EXT, 3)
    assert back == t != c


def test_bad_parameters():
    with pytest.raises(ValueError):
        LmsTable(G, 4, 10, 5)
    with pytest.raises(ValueError):
        LmsTable(G, 0, 1, 5)
