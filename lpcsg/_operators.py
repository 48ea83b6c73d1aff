"""Genetic operators on derivation trees (Section 2.2.6), all within depth and size limits.

Each returns a new tree and leaves its parents untouched. Nodes are picked uniformly among all
elements (every element is a typed nonterminal node). An operation that cannot respect the
limits after ``tries`` picks returns an unchanged copy of the (first) parent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lxml import etree

from lpcsg._context import ContextExtractor, RuleChooser
from lpcsg._generate import _UNIFORM, _build, _Builder, _Infeasible
from lpcsg._grammar import Grammar
from lpcsg._tree import clone, depth, size

__all__ = ["Limits", "crossover", "subtree_mutation", "tournament"]


@dataclass(frozen=True)
class Limits:
    """Depth (nodes on the longest path) and size (node count) caps of every tree."""

    max_depth: int
    max_size: int


def _pick(seq, rng):
    return seq[int(rng.random() * len(seq))]


def _ancestors(node) -> int:
    return sum(1 for _ in node.iterancestors())


def _replace_at(tree, index: int, new):
    """Copy of ``tree`` whose preorder node ``index`` is replaced by ``new`` (not copied)."""
    if index == 0:
        new.tail = None
        return new
    out = clone(tree)
    old = _nth(out, index)
    new.tail = old.tail
    old.getparent().replace(old, new)
    return out


def _nth(tree, index: int):
    for i, e in enumerate(tree.iter()):
        if i == index:
            return e
    raise IndexError(index)


def crossover(parent1: etree._Element, parent2: etree._Element, rng: np.random.Generator,
              limits: Limits, tries: int = 5) -> etree._Element:
    """Strongly typed subtree crossover: ``parent1`` with one subtree replaced by a copy of a
    subtree of ``parent2`` rooted at an element with the same tag (same nonterminal)."""
    nodes1 = list(parent1.iter())
    size1 = len(nodes1)
    for _ in range(tries):
        i = int(rng.random() * size1)
        n1 = nodes1[i]
        cands = list(parent2.iter(n1.tag))
        if not cands:
            continue
        n2 = _pick(cands, rng)
        sub2 = sum(1 for _ in n2.iter())
        sub1 = sum(1 for _ in n1.iter())
        if size1 - sub1 + sub2 > limits.max_size:
            continue
        if _ancestors(n1) + depth(n2) > limits.max_depth:
            continue
        return _replace_at(parent1, i, clone(n2))
    return clone(parent1)


def subtree_mutation(tree: etree._Element, grammar: Grammar, rng: np.random.Generator,
                     limits: Limits, *, max_subtree_depth: int | None = None,
                     chooser: RuleChooser | None = None,
                     context: ContextExtractor | None = None,
                     tries: int = 5) -> etree._Element:
    """A random node replaced by a freshly grown subtree of the same nonterminal.

    Canonical mutation with the default uniform ``chooser``; LMS-biased mutation with a
    learned chooser and a ``context`` extractor: each P_M expansion of the new subtree then
    samples the learned distribution in its own context (Step 9 of Figure 3). The new subtree
    is grown with depth <= ``max_subtree_depth`` (default: what the tree's limit leaves) and
    within what the size limit leaves; alternatives that would break them are excluded.
    """
    chooser = _UNIFORM if chooser is None else chooser
    nodes = list(tree.iter())
    n = len(nodes)
    rules = grammar.by_tag
    for _ in range(tries):
        i = int(rng.random() * n)
        node = nodes[i]
        rule = rules[node.tag]
        depth_left = limits.max_depth - _ancestors(node)
        if max_subtree_depth is not None:
            depth_left = min(depth_left, max_subtree_depth)
        room = limits.max_size - (n - sum(1 for _ in node.iter()))
        if rule.min_depth > depth_left or rule.min_size > room:
            continue
        state = None
        if context is not None and chooser.needs_context:
            state = context.state_at(tree, node)
        else:
            context = None
        b = _Builder(grammar, rng, False, room, chooser, context)
        try:
            new = _build(b, rule, depth_left, state)
        except _Infeasible:  # pragma: no cover - excluded by the min-depth check
            continue
        if b.overflow and size(new) > room:
            continue
        return _replace_at(tree, i, new)
    return clone(tree)


def tournament(fitness: np.ndarray, n_winners: int, tournament_size: int,
               rng: np.random.Generator) -> np.ndarray:
    """Indices int64 [n_winners] of tournament winners (entrants drawn with replacement).

    ``fitness`` float64 [pop], higher is better; ties go to the entrant drawn first.
    """
    entrants = rng.integers(0, len(fitness), size=(n_winners, tournament_size))
    return entrants[np.arange(n_winners), np.argmax(fitness[entrants], axis=1)]
