"""Genotype XML: phenotype, round trip, validation against the grammar, untrusted input."""

from __future__ import annotations

import numpy as np
import pytest
from lpcsg_testkit import check_tree, snake

import lpcsg
from lpcsg import TreeError, from_xml, phenotype, to_xml

SAMPLE = ('<GP nt="GP" alt="0"><STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM> ; '
          '<STM nt="STM" alt="0"><STM1 nt="STM1" alt="0">(<OP1 nt="OP1" alt="0">sin</OP1> '
          '<STM nt="STM" alt="4"><CONST_PI nt="CONST_PI" alt="1">1.5708</CONST_PI></STM>)'
          '</STM1></STM></GP>')


def test_golden_tree():
    g = snake()
    t = from_xml(SAMPLE, g)
    assert phenotype(t) == "time ; (sin 1.5708)"
    assert to_xml(t) == SAMPLE
    assert lpcsg.depth(t) == 5 and lpcsg.size(t) == 8
    assert lpcsg.node_depth(t.find(".//CONST_PI")) == 5
    check_tree(t, g, 5, 8)


def test_round_trip_of_generated_trees():
    g = snake()
    rng = np.random.default_rng(1)
    for _ in range(30):
        t = lpcsg.grow(g, rng, 12)
        assert to_xml(from_xml(to_xml(t), g)) == to_xml(t)


@pytest.mark.parametrize("bad, words", [
    (SAMPLE.replace('alt="2"', 'alt="7"', 1), "alt='7' is not an alternative of <STM>"),
    (SAMPLE.replace('alt="2"', 'alt="02"', 1), "alt='02'"),
    (SAMPLE.replace('alt="2"', 'alt="x"', 1), "alt='x'"),
    (SAMPLE.replace(">time<", ">tim<"), "text 'tim', expected 'time'"),
    (SAMPLE.replace(" ; ", " ;"), "tail ' ;', expected ' ; '"),
    (SAMPLE.replace('<VAR nt="VAR" alt="0">time</VAR>', '<OP1 nt="OP1" alt="0">sin</OP1>'),
     "expected <VAR>, found <OP1>"),
    (SAMPLE.replace('nt="VAR"', 'nt="STM"'), "attribute nt='STM', expected 'VAR'"),
    (SAMPLE.replace('<VAR nt="VAR" alt="0">', '<VAR nt="VAR" alt="0" x="1">'),
     "attributes must be exactly nt and alt"),
    (SAMPLE.replace("<VAR ", "<FOO ").replace("</VAR>", "</FOO>"), "tag <FOO> is not a nonterminal"),
    (SAMPLE.replace('<GP nt="GP"', '<STM nt="STM"').replace("</GP>", "</STM>"),
     "expected <GP>, found <STM>"),
    ("<GP", "genotype XML line 1"),
    ("", "genotype XML"),
])
def test_from_xml_rejects_with_reason(bad, words):
    with pytest.raises(TreeError) as ei:
        from_xml(bad, snake())
    assert words in str(ei.value)


def test_error_names_the_element_path():
    bad = SAMPLE.replace('alt="1">1.5708', 'alt="1">1.57')
    with pytest.raises(TreeError, match=r"/GP/STM\[2\]/STM1/STM/CONST_PI"):
        from_xml(bad, snake())


def test_untrusted_xml_entities_are_not_expanded():
    bomb = ('<?xml version="1.0"?><!DOCTYPE GP [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>' + SAMPLE.replace(">time<", ">&b;<"))
    with pytest.raises(TreeError):
        from_xml(bomb, snake())
    ext = ('<?xml version="1.0"?><!DOCTYPE GP [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
           + SAMPLE.replace(">time<", ">&x;<"))
    with pytest.raises(TreeError):
        from_xml(ext, snake())


def test_size_and_depth_limits_on_input():
    g = snake()
    with pytest.raises(TreeError, match="more than the limit 100"):
        from_xml(SAMPLE, g, max_chars=100)
    with pytest.raises(TreeError, match="depth 5 exceeds the limit 4"):
        from_xml(SAMPLE, g, max_depth=4)
    with pytest.raises(TreeError, match="8 nodes, more than the limit 7"):
        from_xml(SAMPLE, g, max_size=7)
    deep = "<a>" * 5000 + "</a>" * 5000
    with pytest.raises(TreeError):
        from_xml(deep, g)


def test_comments_and_pis_are_dropped():
    g = snake()
    t = from_xml(SAMPLE.replace("</STM> ; ", "</STM><!-- c --> ; <?pi x?>"), g)
    assert phenotype(t) == "time ; (sin 1.5708)"


def test_bytes_and_wrong_types():
    g = snake()
    assert phenotype(from_xml(SAMPLE.encode(), g)) == "time ; (sin 1.5708)"
    with pytest.raises(TreeError):
        from_xml(12, g)
