"""The LMS table: learned IF-THEN rules of the LPCSG (Section 3.1, Figures 2 and 4).

An entry is (context, LHS, RHS alternative, aggregated reward, generation added); its
probability is its reward over the summed rewards of the entries with the same (context, LHS),
so the probabilities of each (context, LHS) sum to 1.

Update (Figure 3, Step 6), our documented reading of the paper:

* Reward: the mating pool is ranked by fitness (best first); the member of rank ``r`` (0-based)
  in a pool of ``m`` earns ``(m - r) / m`` (linear rank reward in (0, 1]). It adds that reward
  to the entry of every P_M production it applied, in the context where it applied it (once
  per application). A new (context, LHS, RHS) entry records the generation it was added; an
  existing one only accumulates reward.
* Ageing: entries added ``max_age`` or more generations ago are deleted, except that when that
  would leave fewer than ``min_entries``, the youngest of them (then highest reward) are kept up
  to ``min_entries``.
* Bound: above ``max_entries``, the lowest-reward entries (ties: the older first) are dropped.

:meth:`LmsTable.get_production` (Figure 4) samples an RHS in proportion to the learned
probabilities of the entries for (context, LHS); an unseen context, or one whose entries are
all excluded by ``allowed`` (e.g. by the depth limit), falls back to a uniform choice.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Iterable, Sequence

import numpy as np
from lxml import etree

from lpcsg._context import ContextExtractor
from lpcsg._grammar import Grammar

__all__ = ["LmsEntry", "LmsTable"]


class LmsEntry(tuple):
    """(context, lhs, alt, reward, probability, generation_added) of one learned rule."""

    __slots__ = ()
    _fields = ("context", "lhs", "alt", "reward", "probability", "generation_added")

    def __new__(cls, context, lhs, alt, reward, probability, generation_added):
        return tuple.__new__(cls, (context, lhs, alt, reward, probability, generation_added))

    context = property(lambda s: s[0])
    lhs = property(lambda s: s[1])
    alt = property(lambda s: s[2])
    reward = property(lambda s: s[3])
    probability = property(lambda s: s[4])
    generation_added = property(lambda s: s[5])


def _tuplify(x):
    return tuple(_tuplify(v) for v in x) if isinstance(x, list) else x


def _listify(x):
    return [_listify(v) for v in x] if isinstance(x, tuple) else x


class LmsTable:
    """Learned distributions over P_M alternatives per (context, LHS); see module docstring."""

    def __init__(self, grammar: Grammar, max_age: int = 4, min_entries: int = 300,
                 max_entries: int = 500):
        if not 0 <= min_entries <= max_entries:
            raise ValueError(f"need 0 <= min_entries <= max_entries, got {min_entries}, "
                             f"{max_entries}")
        if max_age < 1:
            raise ValueError(f"max_age must be >= 1, got {max_age}")
        self.grammar = grammar
        self.max_age = int(max_age)
        self.min_entries = int(min_entries)
        self.max_entries = int(max_entries)
        # (context, lhs) -> {alt: [reward, generation_added]}, insertion-ordered.
        self._groups: dict[tuple, dict[int, list]] = {}
        self._cdf: dict[tuple, tuple[list[int], list[float]]] = {}
        self._n_alts = {n: len(r.alternatives) for n, r in grammar.rules.items()}

    def copy(self) -> LmsTable:
        """An independent copy (the engine never changes a table held by a state)."""
        t = LmsTable(self.grammar, self.max_age, self.min_entries, self.max_entries)
        t._groups = {key: {alt: list(e) for alt, e in g.items()} for key, g in self._groups.items()}
        return t

    def __len__(self) -> int:
        return sum(len(g) for g in self._groups.values())

    # -- learning -----------------------------------------------------------------------------
    def update(self, ranked_pool: Sequence[etree._Element], extractor: ContextExtractor,
               generation: int) -> None:
        """Add the rank rewards of ``ranked_pool`` (best first), then age and bound the table."""
        m = len(ranked_pool)
        groups = self._groups
        for r, tree in enumerate(ranked_pool):
            reward = (m - r) / m
            for ctx, lhs, alt in extractor.productions(tree):
                g = groups.get((ctx, lhs))
                if g is None:
                    groups[(ctx, lhs)] = {alt: [reward, generation]}
                    continue
                e = g.get(alt)
                if e is None:
                    g[alt] = [reward, generation]
                else:
                    e[0] += reward
        self._age_and_bound(generation)

    def _age_and_bound(self, generation: int) -> None:
        flat = [(key, alt, e[0], e[1], n) for n, (key, alt, e) in enumerate(
            (key, alt, e) for key, g in self._groups.items() for alt, e in g.items())]
        young = [x for x in flat if generation - x[3] < self.max_age]
        old = [x for x in flat if generation - x[3] >= self.max_age]
        if len(young) < self.min_entries and old:
            old.sort(key=lambda x: (-x[3], -x[2], x[4]))
            young += old[:self.min_entries - len(young)]
        if len(young) > self.max_entries:
            young.sort(key=lambda x: (-x[2], -x[3], x[4]))
            young = young[:self.max_entries]
        young.sort(key=lambda x: x[4])  # keep insertion order: deterministic iteration
        groups: dict[tuple, dict[int, list]] = {}
        for key, alt, reward, added, _ in young:
            groups.setdefault(key, {})[alt] = [reward, added]
        self._groups = groups
        self._cdf = {}

    # -- sampling -----------------------------------------------------------------------------
    def probabilities(self, context: tuple, lhs: str) -> dict[int, float]:
        """Learned distribution {alt: p} for (context, LHS); empty for an unseen context."""
        g = self._groups.get((context, lhs))
        if not g:
            return {}
        total = math.fsum(e[0] for e in g.values())
        return {alt: e[0] / total for alt, e in g.items()}

    def get_production(self, context: tuple, lhs: str, rng: np.random.Generator,
                       allowed: Iterable[int] | None = None) -> int:
        """Alternative index for ``lhs`` in ``context`` (Figure 4), among ``allowed`` if given.

        Probability proportional to the learned reward; uniform over ``allowed`` (default: all
        alternatives of ``lhs``) for an unseen context or when no learned entry is allowed.
        """
        g = self._groups.get((context, lhs))
        if allowed is None:
            allowed = range(self._n_alts[lhs])
        elif not isinstance(allowed, (list, range, tuple)):
            allowed = list(allowed)
        if g:
            if len(allowed) == self._n_alts[lhs]:  # all alternatives: use the cached CDF
                cached = self._cdf.get((context, lhs))
                if cached is None:
                    alts = list(g)
                    cdf, acc = [], 0.0
                    for a in alts:
                        acc += g[a][0]
                        cdf.append(acc)
                    cached = self._cdf[(context, lhs)] = (alts, cdf)
                alts, cdf = cached
            else:
                alts = [a for a in allowed if a in g]
                cdf, acc = [], 0.0
                for a in alts:
                    acc += g[a][0]
                    cdf.append(acc)
            if alts and cdf[-1] > 0.0:
                u = rng.random() * cdf[-1]
                return alts[min(bisect_right(cdf, u), len(alts) - 1)]
        return allowed[int(rng.random() * len(allowed))]

    # -- views and persistence ------------------------------------------------------------------
    def entries(self) -> list[LmsEntry]:
        """All entries with their probabilities, in table order."""
        out = []
        for (ctx, lhs), g in self._groups.items():
            total = math.fsum(e[0] for e in g.values())
            for alt, (reward, added) in g.items():
                out.append(LmsEntry(ctx, lhs, alt, reward, reward / total, added))
        return out

    def snapshot(self) -> list[dict]:
        """JSON-able entries with the RHS written out, for logs (not for restoring)."""
        rules = self.grammar.rules
        return [{"context": _listify(e.context), "lhs": e.lhs, "alt": e.alt,
                 "rhs": rules[e.lhs].alternatives[e.alt].text, "reward": e.reward,
                 "probability": e.probability, "generation_added": e.generation_added}
                for e in self.entries()]

    def to_dict(self) -> dict:
        """JSON-able state; :meth:`from_dict` restores it exactly."""
        return {"max_age": self.max_age, "min_entries": self.min_entries,
                "max_entries": self.max_entries,
                "entries": [[_listify(ctx), lhs, alt, e[0], e[1]]
                            for (ctx, lhs), g in self._groups.items() for alt, e in g.items()]}

    @classmethod
    def from_dict(cls, d: dict, grammar: Grammar) -> LmsTable:
        t = cls(grammar, d["max_age"], d["min_entries"], d["max_entries"])
        for ctx, lhs, alt, reward, added in d["entries"]:
            if lhs not in grammar.rules or not 0 <= int(alt) < len(grammar.rules[lhs].alternatives):
                raise ValueError(f"LMS entry for <{lhs}> alternative {alt} does not fit the "
                                 f"grammar")
            t._groups.setdefault((_tuplify(ctx), lhs), {})[int(alt)] = [float(reward), int(added)]
        return t

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LmsTable):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return f"LmsTable({len(self)} entries, {len(self._groups)} (context, LHS) pairs)"
