"""Tree generation: grow, full and ramped half-and-half, within depth and size limits.

An alternative is allowed at a node only if its min depth fits the depth left and its min
size fits the nodes left after reserving the min sizes of the siblings still to be expanded;
so generation always ends, inside the limits whenever the grammar's min-depth and min-size
alternatives agree (they do for the shipped grammars; otherwise depth wins and the tree is
retried, then refused with :class:`TreeError`). ``full`` prefers recursive alternatives
while they fit. The rule choice among allowed alternatives is delegated to a
:class:`RuleChooser` (uniform by default), which may read the context of the expansion point.
"""

from __future__ import annotations

import numpy as np
from lxml import etree

from lpcsg._context import ContextExtractor, RuleChooser, UniformChooser
from lpcsg._grammar import Grammar, Rule
from lpcsg._tree import TreeError, phenotype, size

__all__ = ["full", "generate", "grow", "ramped_half_and_half"]

_UNIFORM = UniformChooser()
_SubElement = etree.SubElement
_Element = etree.Element


class _Infeasible(Exception):
    pass


class _RuleInfo:
    """Per-rule data for the generator's inner loop (computed once per grammar)."""

    __slots__ = ("all", "alts", "attrib", "max_depth", "max_size", "rule", "single", "tag")

    def __init__(self, rule: Rule):
        self.rule = rule
        self.alts = rule.alternatives
        self.all = [a.index for a in rule.alternatives]
        self.max_depth = max(a.min_depth for a in rule.alternatives)
        self.max_size = max(a.min_size for a in rule.alternatives)
        self.attrib = [{"nt": rule.name, "alt": str(i)} for i in self.all]
        self.tag = rule.tag
        self.single = len(self.all) == 1


def _infos(grammar: Grammar) -> dict[str, _RuleInfo]:
    info = grammar.__dict__.get("_gen_info")
    if info is None:
        info = grammar.__dict__["_gen_info"] = {n: _RuleInfo(r) for n, r in grammar.rules.items()}
    return info


class _Builder:
    __slots__ = (
        "chooser",
        "ctx",
        "ext",
        "full",
        "info",
        "max_size",
        "overflow",
        "reserved",
        "rng",
        "used",
    )

    def __init__(self, grammar, rng, full, max_size, chooser, ext):
        self.info = _infos(grammar)
        self.rng = rng
        self.full = full
        self.max_size = max_size
        self.chooser = chooser
        self.ext = ext
        self.ctx = chooser.needs_context and ext is not None
        self.used = 0
        self.reserved = 0
        self.overflow = False

    def expand(self, ri: _RuleInfo, depth_left: int, state, parent):
        alts = ri.alts
        room = self.max_size - self.used - self.reserved
        if ri.single:
            alt = alts[0]
            if alt.min_depth > depth_left:
                raise _Infeasible
            if alt.min_size > room:
                self.overflow = True
            i = 0
        else:
            if ri.max_depth <= depth_left and ri.max_size <= room:
                allowed = ri.all
            else:
                allowed = [a.index for a in alts
                           if a.min_depth <= depth_left and a.min_size <= room]
                if not allowed:
                    allowed = [a.index for a in alts if a.min_depth <= depth_left]
                    if not allowed:
                        raise _Infeasible
                    self.overflow = True
            if self.full:
                rec = [i for i in allowed if alts[i].recursive]
                if rec:
                    allowed = rec
            if len(allowed) == 1:
                i = allowed[0]
            else:
                key = self.ext.key(state) if self.ctx else None
                i = self.chooser.choose(ri.rule, allowed, key, self.rng)
            alt = alts[i]
        e = _SubElement(parent, ri.tag, ri.attrib[i])
        self.used += 1
        self.reserved += alt.min_size - 1
        ext = self.ext
        st = state
        if alt.lead:
            e.text = alt.lead
            if ext is not None:
                st = ext.terminal(st, ri.rule, alt.lead)
        info = self.info
        for name, tail in zip(alt.children, alt.tails):
            child = info[name]
            self.reserved -= child.rule.min_size
            if ext is not None:
                cs = self.expand(child, depth_left - 1, ext.descend(st, ri.rule, i), e)
                st = ext.ascend(st, cs)
            else:
                self.expand(child, depth_left - 1, None, e)
            if tail:
                e[-1].tail = tail
                if ext is not None:
                    st = ext.terminal(st, ri.rule, tail)
        return st


def generate(grammar: Grammar, rng: np.random.Generator, max_depth: int, *,
             method: str = "grow", max_size: int | None = None, nonterminal: str | None = None,
             chooser: RuleChooser | None = None, context: ContextExtractor | None = None,
             state=None, tries: int = 20) -> etree._Element:
    """A random derivation tree of ``nonterminal`` (default: start), depth <= ``max_depth``.

    ``method`` is ``"grow"`` or ``"full"``; ``max_size`` caps the node count (default: no
    cap). ``chooser`` picks among allowed alternatives (default uniform); with ``context``
    (an extractor) the chooser sees each expansion's context, starting from ``state``
    (default: the extractor's start state). Raises TreeError if the limits admit no tree.
    """
    if method not in ("grow", "full"):
        raise ValueError(f"unknown generation method {method!r}; valid names: full, grow")
    rule = grammar.rules[grammar.start if nonterminal is None else nonterminal]
    if rule.min_depth > max_depth:
        raise TreeError(f"<{rule.name}> needs depth >= {rule.min_depth}, limit is {max_depth}")
    cap = 1 << 62 if max_size is None else int(max_size)
    if rule.min_size > cap:
        raise TreeError(f"<{rule.name}> needs >= {rule.min_size} nodes, limit is {cap}")
    chooser = _UNIFORM if chooser is None else chooser
    if context is not None and state is None:
        state = context.start()
    for _ in range(max(1, tries)):
        b = _Builder(grammar, rng, method == "full", cap, chooser, context)
        try:
            tree = _build(b, rule, max_depth, state)
        except _Infeasible:  # pragma: no cover - excluded by the min-depth check above
            raise TreeError(f"no tree of <{rule.name}> within depth {max_depth}") from None
        if not b.overflow or size(tree) <= cap:
            return tree
    raise TreeError(f"could not generate <{rule.name}> within {cap} nodes and depth {max_depth}")


def _build(b: _Builder, rule: Rule, max_depth: int, state):
    holder = _Element("_")
    b.expand(b.info[rule.name], max_depth, state, holder)
    tree = holder[0]
    holder.remove(tree)
    return tree


def grow(grammar: Grammar, rng: np.random.Generator, max_depth: int, **kw) -> etree._Element:
    """:func:`generate` with ``method="grow"``."""
    return generate(grammar, rng, max_depth, method="grow", **kw)


def full(grammar: Grammar, rng: np.random.Generator, max_depth: int, **kw) -> etree._Element:
    """:func:`generate` with ``method="full"``."""
    return generate(grammar, rng, max_depth, method="full", **kw)


def ramped_half_and_half(grammar: Grammar, rng: np.random.Generator, n: int, min_depth: int,
                         max_depth: int, *, max_size: int | None = None,
                         unique_tries: int = 10) -> list[etree._Element]:
    """``n`` trees, depth limits ramped over ``min_depth..max_depth``, alternately grow / full.

    Depths below the grammar's min depth are raised to it. A tree whose phenotype repeats an
    earlier one is redrawn up to ``unique_tries`` times (then kept: tiny grammars have few).
    """
    lo = max(min_depth, grammar.start_rule.min_depth)
    hi = max(lo, max_depth)
    depths = list(range(lo, hi + 1))
    seen: set[str] = set()
    out = []
    for i in range(n):
        d = depths[(i // 2) % len(depths)]
        method = "grow" if i % 2 == 0 else "full"
        for _ in range(max(1, unique_tries)):
            tree = generate(grammar, rng, d, method=method, max_size=max_size)
            p = phenotype(tree)
            if p not in seen:
                break
        seen.add(p)
        out.append(tree)
    return out
