"""Context extraction (the paper's Figure 2 example) and the name registries."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lpcsg_testkit import snake, symreg

import lpcsg

G = snake()
# Terminals with spaces, empty ones and P_M punctuation exercise the token rules.
QUOTES = lpcsg.Grammar.from_text(
    "<e> ::= (<op> <e>'' <e>) | <v> | ' pad '<v>\n<op> ::= + | ' - ' | ''\n<v> ::= x | '  '")
# (* 1.5708 (+ (sqrt time) 0.3)) ; time  -- the expansion of the STM under sqrt has the
# paper's context [1.57, +, sqrt].
FIG2 = lpcsg.from_xml(
    '<GP nt="GP" alt="0"><STM nt="STM" alt="1"><STM2 nt="STM2" alt="0">(<OP2 nt="OP2" alt="2">*'
    '</OP2> <STM nt="STM" alt="4"><CONST_PI nt="CONST_PI" alt="1">1.5708</CONST_PI></STM> '
    '<STM nt="STM" alt="1"><STM2 nt="STM2" alt="0">(<OP2 nt="OP2" alt="0">+</OP2> '
    '<STM nt="STM" alt="0"><STM1 nt="STM1" alt="0">(<OP1 nt="OP1" alt="5">sqrt</OP1> '
    '<STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM>)</STM1></STM> '
    '<STM nt="STM" alt="3"><CONST_x10 nt="CONST_x10" alt="3">0.3</CONST_x10></STM>)</STM2>'
    '</STM>)</STM2></STM> ; <STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM></GP>', G)


def test_phenotype_of_example():
    assert lpcsg.phenotype(FIG2) == "(* 1.5708 (+ (sqrt time) 0.3)) ; time"


def test_preceding_context_matches_paper_example():
    ext = lpcsg.make_context("preceding", G, 3)
    node = FIG2.xpath("//OP1/following-sibling::STM")[0]
    assert ext.key(ext.state_at(FIG2, node)) == ("1.5708", "+", "sqrt")
    prods = ext.productions(FIG2)
    assert (("1.5708", "+", "sqrt"), "STM", 2) in prods
    assert (("1.5708", "+", "sqrt"), "VAR", 0) in prods
    # Start of the derivation is padded with the start marker None.
    assert prods[0] == ((None, None, None), "STM", 1)
    # Only P_M rules are recorded, in leftmost-derivation order.
    assert [lhs for _, lhs, _ in prods] == ["STM", "OP2", "STM", "CONST_PI", "STM", "OP2", "STM",
                                            "OP1", "STM", "VAR", "STM", "CONST_x10", "STM", "VAR"]
    # The second actuator's STM sees the last three choice terminals of the first one.
    assert prods[-2] == (("sqrt", "time", "0.3"), "STM", 2)


def test_ancestors_context():
    ext = lpcsg.make_context("ancestors", G, 2)
    node = FIG2.xpath("//OP1/following-sibling::STM")[0]
    assert ext.key(ext.state_at(FIG2, node)) == (("STM", 0), ("STM1", 0))
    prods = ext.productions(FIG2)
    assert prods[0] == ((None, ("GP", 0)), "STM", 1)
    assert prods[-1] == ((("GP", 0), ("STM", 2)), "VAR", 0)


def test_k_is_a_parameter():
    ext = lpcsg.make_context("preceding", G, 5)
    node = FIG2.xpath("//OP1/following-sibling::STM")[0]
    assert ext.key(ext.state_at(FIG2, node)) == (None, "*", "1.5708", "+", "sqrt")


def test_generation_context_equals_replayed_context():
    # The context a chooser sees while a tree grows is the one replayed over the finished tree.
    class Recorder(lpcsg.RuleChooser):
        needs_context = True

        def __init__(self):
            self.seen = []

        def choose(self, rule, allowed, context, rng):
            i = allowed[int(rng.random() * len(allowed))]
            self.seen.append((context, rule.name, i))
            return i

    for name in ("preceding", "ancestors"):
        ext = lpcsg.make_context(name, G, 3)
        rec = Recorder()
        t = lpcsg.grow(G, np.random.default_rng(1), 12, chooser=rec, context=ext)
        replay = ext.productions(t)
        assert [p for p in replay if p in rec.seen] == rec.seen


def test_registry_errors_list_valid_names():
    with pytest.raises(ValueError, match="valid names: ancestors, preceding"):
        lpcsg.make_context("following", G)
    with pytest.raises(ValueError, match="valid names: learned, uniform"):
        lpcsg.make_chooser("greedy")
    with pytest.raises(ValueError, match="needs an LmsTable"):
        lpcsg.make_chooser("learned")
    assert isinstance(lpcsg.make_chooser("uniform"), lpcsg.UniformChooser)
    assert lpcsg.CONTEXTS.names() == ("ancestors", "preceding")


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(["preceding", "ancestors"]),
       k=st.integers(1, 6), which=st.sampled_from(["snake", "symreg", "quotes"]))
def test_fast_replays_equal_the_generic_walk(seed, name, k, which):
    g = {"snake": G, "symreg": symreg(), "quotes": QUOTES}[which]
    ext = lpcsg.make_context(name, g, k)
    t = lpcsg.grow(g, np.random.default_rng(seed), 12, max_size=150)
    base = lpcsg.ContextExtractor
    assert ext.productions(t) == base.productions(ext, t)
    for node in t.iter():
        assert ext.state_at(t, node) == base.state_at(ext, t, node)
