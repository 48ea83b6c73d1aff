"""Contexts of an expansion point, and the rule choosers that may use them (Section 3.1).

A context extractor threads a small immutable *state* through a leftmost derivation (preorder
over the tree): ``start`` at the root, ``terminal`` after each terminal, ``descend`` into a
child, ``ascend`` back. ``key(state)`` is the context tuple of the nonterminal about to be
expanded. The same walk serves generation (state grows as the tree does) and learning (the
state is replayed over an existing tree).

Extractors, by registry name:

* ``"preceding"`` (default): the ``k`` most recent terminals derived before the expansion
  point, oldest first, counting only terminals produced by rules with several alternatives
  (P_M), stripped of surrounding whitespace; punctuation from single-alternative rules carries
  no choice and is skipped. In ``(* 1.5708 (+ (sqrt <STM>`` the context of ``STM`` is
  ``("1.5708", "+", "sqrt")``, the paper's example ``[1.57, +, sqrt]``. Fewer than ``k``
  are padded in front with ``None`` (the start marker).
* ``"ancestors"``: the ``k`` nearest ancestors' ``(nonterminal, chosen alternative)``, the
  farthest first, padded in front with ``None``.

Rule choosers, by registry name: ``"uniform"`` (canonical GP: every allowed alternative equally
likely) and ``"learned"`` (LMS: :meth:`LmsTable.get_production` in the current context).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from lxml import etree

from lpcsg._grammar import Grammar, Rule
from lpcsg._registry import Registry

__all__ = [
    "CHOOSERS",
    "CONTEXTS",
    "AncestorsContext",
    "ContextExtractor",
    "LearnedChooser",
    "PrecedingContext",
    "RuleChooser",
    "UniformChooser",
    "make_chooser",
    "make_context",
]

CONTEXTS: Registry = Registry("context extractor")
CHOOSERS: Registry = Registry("rule chooser")


class _Found(Exception):
    def __init__(self, state):
        self.state = state


class ContextExtractor:
    """Base class; subclasses define ``start``, ``terminal``, ``descend``, ``ascend``."""

    name = "base"

    def __init__(self, grammar: Grammar, k: int = 3):
        if k < 1:
            raise ValueError(f"context length k must be >= 1, got {k}")
        self.grammar = grammar
        self.k = int(k)

    def start(self) -> tuple:
        return (None,) * self.k

    def key(self, state: tuple) -> tuple:
        return state

    def terminal(self, state: tuple, rule: Rule, token: str) -> tuple:
        return state

    def descend(self, state: tuple, rule: Rule, alt: int) -> tuple:
        return state

    def ascend(self, parent: tuple, child: tuple) -> tuple:
        return child

    # -- replay over a tree -------------------------------------------------------------------
    def _walk(self, e, state, out: list | None, stop):
        if e is stop:
            raise _Found(state)
        rule = self.grammar.by_tag[e.tag]
        ai = int(e.get("alt"))
        if out is not None and rule.multi:
            out.append((state, rule.name, ai))
        alt = rule.alternatives[ai]
        st = state
        if alt.lead:
            st = self.terminal(st, rule, alt.lead)
        for c, tail in zip(e, alt.tails):
            st = self.ascend(st, self._walk(c, self.descend(st, rule, ai), out, stop))
            if tail:
                st = self.terminal(st, rule, tail)
        return st

    def productions(self, tree: etree._Element) -> list[tuple[tuple, str, int]]:
        """(context key, LHS name, alternative index) of every P_M expansion, in preorder."""
        out: list = []
        self._walk(tree, self.start(), out, None)
        key = self.key
        return [(key(s), n, a) for s, n, a in out]

    def state_at(self, tree: etree._Element, node: etree._Element) -> tuple:
        """The state just before ``node`` (an element of ``tree``) chooses its alternative."""
        try:
            self._walk(tree, self.start(), None, node)
        except _Found as f:
            return f.state
        raise ValueError("node is not in tree")


@CONTEXTS.register("preceding")
class PrecedingContext(ContextExtractor):
    """The k most recent P_M terminals before the expansion point (see module docstring)."""

    def terminal(self, state, rule, token):
        if not rule.multi:
            return state
        tok = token.strip()
        return state[1:] + (tok,) if tok else state

    # The two replays below are equivalent to the generic walk (tested), only faster: a flat
    # pass over lxml's event stream, and a backwards scan that stops after k terminals.
    def productions(self, tree):
        by_tag = self.grammar.by_tag
        st = self.start()
        out = []
        rules = []  # rule of each open element: a tail belongs to the parent's rule
        for ev, e in etree.iterwalk(tree, events=("start", "end")):
            if ev == "start":
                r = by_tag[e.tag]
                rules.append(r)
                if r.multi:
                    out.append((st, r.name, int(e.get("alt"))))
                    t = e.text
                    if t:
                        t = t.strip()
                        if t:
                            st = st[1:] + (t,)
            else:
                rules.pop()
                t = e.tail
                if t and rules and rules[-1].multi:
                    t = t.strip()
                    if t:
                        st = st[1:] + (t,)
        return out

    def state_at(self, tree, node):
        by_tag = self.grammar.by_tag
        k = self.k
        found: list[str] = []  # newest first

        def add(text, owner):
            if text and by_tag[owner.tag].multi:
                t = text.strip()
                if t:
                    found.append(t)

        def scan(sub):  # a whole subtree, last terminal first
            stack = [sub]
            while stack and len(found) < k:
                x = stack.pop()
                if x.__class__ is tuple:  # (text, owner) marker
                    add(*x)
                    continue
                # Reverse document order of x's content: children reversed with their
                # tails before them, then x.text. Pushed so that pops come out reversed.
                stack.append((x.text, x))
                for c in x:
                    stack.append(c)
                    stack.append((c.tail, x))

        cur = node
        while len(found) < k and cur is not tree:
            parent = cur.getparent()
            if parent is None:
                raise ValueError("node is not in tree")
            prev = cur.getprevious()
            if prev is not None:
                add(prev.tail, parent)
                if len(found) < k:
                    scan(prev)
                cur = prev
            else:
                add(parent.text, parent)
                cur = parent
        found = found[:k]
        return (None,) * (k - len(found)) + tuple(reversed(found))


@CONTEXTS.register("ancestors")
class AncestorsContext(ContextExtractor):
    """The k nearest ancestors' (nonterminal, alternative), farthest first."""

    def descend(self, state, rule, alt):
        return state[1:] + ((rule.name, alt),)

    def ascend(self, parent, child):
        return parent

    def state_at(self, tree, node):
        chain = []
        for a in node.iterancestors():
            chain.append((self.grammar.by_tag[a.tag].name, int(a.get("alt"))))
            if len(chain) == self.k or a is tree:
                break
        else:
            if node is not tree:
                raise ValueError("node is not in tree")
        chain.reverse()
        return (None,) * (self.k - len(chain)) + tuple(chain)


def make_context(name: str, grammar: Grammar, k: int = 3) -> ContextExtractor:
    """Context extractor by registry name (``"preceding"`` or ``"ancestors"``)."""
    return CONTEXTS.get(name)(grammar, k)


class RuleChooser:
    """Chooses an alternative index of ``rule`` among ``allowed`` (a non-empty list)."""

    name = "base"
    needs_context = False

    def choose(self, rule: Rule, allowed: list[int], context: Any,
               rng: np.random.Generator) -> int:
        raise NotImplementedError


@CHOOSERS.register("uniform")
class UniformChooser(RuleChooser):
    """Canonical GP: each allowed alternative with equal probability."""

    def choose(self, rule, allowed, context, rng):
        return allowed[int(rng.random() * len(allowed))]


@CHOOSERS.register("learned")
class LearnedChooser(RuleChooser):
    """LMS: samples the learned distribution of ``table`` in the current context."""

    needs_context = True

    def __init__(self, table):
        self.table = table

    def choose(self, rule, allowed, context, rng):
        return self.table.get_production(context, rule.name, rng, allowed)


def make_chooser(name: str, table=None) -> RuleChooser:
    """Rule chooser by registry name; ``"learned"`` needs an :class:`LmsTable`."""
    cls = CHOOSERS.get(name)
    if cls is LearnedChooser:
        if table is None:
            raise ValueError("the 'learned' rule chooser needs an LmsTable")
        return cls(table)
    return cls()
