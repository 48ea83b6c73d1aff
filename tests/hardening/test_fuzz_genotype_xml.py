"""Untrusted genotype XML: ``lpcsg.from_xml`` gives a valid tree or a located TreeError, fast."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from hardkit import (
    DEADLINE_MS,
    FUZZ_EXAMPLES,
    GRAMMAR,
    billion_laughs,
    check_genotype,
    deep_nesting,
    deep_nesting_compact,
    external_entity,
    genotype_xml,
    quadratic_blowup,
    snake_grammar,
    tree_pool,
)
from hypothesis import HealthCheck, given, settings

import lpcsg

G = snake_grammar()
POOL = tree_pool(G)
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=DEADLINE_MS, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def test_pool_holds_trees_at_the_limits():
    depths = [lpcsg.depth(lpcsg.from_xml(x, G)) for x in POOL]
    sizes = [lpcsg.size(lpcsg.from_xml(x, G)) for x in POOL]
    assert max(depths) >= lpcsg.GPConfig().max_depth - 1  # the grammar nests in steps of 2
    assert max(sizes) > 100 and max(sizes) <= lpcsg.GPConfig().max_size


@FUZZ
@given(genotype_xml(POOL))
def test_damaged_and_broken_genotypes(kind_doc):
    _, doc = kind_doc
    check_genotype(doc, G)


def _timed(doc):
    t0 = time.perf_counter()
    with pytest.raises(lpcsg.TreeError) as e:
        lpcsg.from_xml(doc, G)
    return time.perf_counter() - t0, str(e.value)


@pytest.mark.parametrize("doc", [billion_laughs(), quadratic_blowup(), deep_nesting(),
                                 deep_nesting_compact(), deep_nesting(100_000, "GP")],
                         ids=["billion-laughs", "quadratic-blowup", "deep-100000",
                              "deep-100000-compact", "deep-100000-GP"])
def test_expansion_and_nesting_bombs_are_refused_quickly(doc):
    seconds, _ = _timed(doc)
    assert seconds < 1.0
    seconds, _ = _timed(doc.encode())
    assert seconds < 1.0


def test_nesting_just_over_the_depth_limit_is_refused():
    # 201 nested STM1/STM levels of a real derivation: parses, but exceeds MAX_XML_DEPTH
    inner = '<STM nt="STM" alt="2"><VAR nt="VAR" alt="0">time</VAR></STM>'
    for _ in range(100):
        inner = (f'<STM nt="STM" alt="0"><STM1 nt="STM1" alt="0">(<OP1 nt="OP1" alt="2">nop'
                 f'</OP1> {inner})</STM1></STM>')
    doc = f'<GP nt="GP" alt="0">{inner} ; {inner}</GP>'
    _, msg = _timed(doc)
    assert "depth" in msg and "limit" in msg


@pytest.mark.parametrize("where", ["tail", "parameter"])
def test_external_entities_are_not_read(tmp_path, where):
    sep = tmp_path / "sep.txt"
    sep.write_text(" ; ")  # resolved, the entity would make the document a valid tree
    seconds, _ = _timed(external_entity(sep.as_uri(), where))
    assert seconds < 1.0
    seconds, msg = _timed(external_entity("file:///etc/passwd", where))
    assert seconds < 1.0 and "root:" not in msg
    seconds, _ = _timed(external_entity("http://127.0.0.1:9/x.dtd", where))
    assert seconds < 1.0


def test_external_entity_file_is_never_opened(tmp_path):
    """A FIFO blocks whoever opens it for reading: the parser must not even open it. The parse
    runs in a child process, so that a regression fails this test instead of hanging it."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    doc = tmp_path / "doc.xml"
    doc.write_text(external_entity(fifo.as_uri()))
    code = ("import sys, lpcsg; g = lpcsg.Grammar.from_file(sys.argv[1])\n"
            "try:\n    lpcsg.from_xml(open(sys.argv[2]).read(), g); print('valid')\n"
            "except lpcsg.TreeError:\n    print('TreeError')\n")
    try:
        r = subprocess.run([sys.executable, "-c", code, str(GRAMMAR), str(doc)],
                           capture_output=True, text=True, timeout=30, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("the parser opened the external entity's file (and blocked on it)")
    assert r.stdout.strip() == "TreeError", r.stderr


def test_oversized_document_is_refused_before_parsing():
    doc = POOL[0] + " " * lpcsg._tree.MAX_XML_CHARS
    seconds, msg = _timed(doc)
    assert seconds < 1.0 and "limit" in msg


def test_lone_surrogate_is_a_tree_error():
    with pytest.raises(lpcsg.TreeError):
        lpcsg.from_xml('<GP nt="GP" alt="0">\ud800</GP>', G)
