"""Time per generation of variation (selection, crossover, mutation, LMS update and sampling).

Snake grammar, population 200 and 2,000, one core. The fitness is synthetic (a hash of the
phenotype, plus a bonus that grows every generation so the best always improves): C_s stays 0
and K_LMS stays 5, the most LMS work per generation. Baselines measured in the same run:

* ``canonical``: the same engine without Steps 6 and 9 (ratio = LMS cost over canonical);
* ``naive``: the LMS variant with every tree handled as a naive implementation would, through
  an XML string round trip (``from_xml(to_xml(t))``) before each operation instead of lxml's
  C-level subtree copy (ratio = naive over ours).

    python bench/lpcsg_ops.py [--generations 8] [--sizes 200 2000]
"""

from __future__ import annotations

import argparse
import statistics
import time
import zlib
from pathlib import Path

import numpy as np

import lpcsg
from lpcsg import _engine

GRAMMAR = Path(__file__).resolve().parent.parent / "grammars" / "snake.bnf"
PHASES = ("selection", "lms_update", "crossover", "mutation", "lms_mutation", "variation")


def synthetic_fitness(trees, generation: int) -> np.ndarray:
    """float64 [len(trees)] in [0, 50) from a hash of the phenotype, + 60 * generation."""
    return np.array([zlib.crc32(lpcsg.phenotype(t).encode()) % 5000 / 100.0 + 60.0 * generation
                     for t in trees])


def time_variant(grammar, pop: int, variant: str, generations: int, seed: int = 0,
                 **limits) -> dict:
    cfg = lpcsg.GPConfig(population_size=pop, variant=variant, max_generations=generations + 1,
                         target_fitness=1e12, **limits)
    eng = lpcsg.GPEngine(grammar, cfg)
    s = eng.init(seed)
    per = {k: [] for k in PHASES}
    sizes = []
    for gen in range(generations):
        s, st = eng.tell(s, synthetic_fitness(eng.ask(s), gen))
        for k in PHASES:
            per[k].append(st.timings[k])
        sizes.append(np.mean([lpcsg.size(t) for t in s.population]))
    return {k: statistics.median(v) for k, v in per.items()} | {
        "mean_nodes": float(np.mean(sizes)), "k_lms": st.k_lms}


class _Naive:
    """Patches the engine's operators to round-trip trees through XML text first."""

    def __init__(self, grammar):
        self.g = grammar

    def __enter__(self):
        g = self.g
        self.saved = (_engine.crossover, _engine.subtree_mutation)
        cx, mut = self.saved

        def rt(t):
            return lpcsg.from_xml(lpcsg.to_xml(t), g)

        _engine.crossover = lambda a, b, rng, lim: cx(rt(a), rt(b), rng, lim)
        _engine.subtree_mutation = lambda t, *a, **k: mut(rt(t), *a, **k)
        return self

    def __exit__(self, *exc):
        _engine.crossover, _engine.subtree_mutation = self.saved


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=8)
    ap.add_argument("--sizes", type=int, nargs="+", default=[200, 2000])
    a = ap.parse_args(argv)
    g = lpcsg.Grammar.from_file(GRAMMAR)
    print(f"median ms per generation over {a.generations} generations (snake grammar, K_LMS=5)")
    head = f"{'pop':>5} {'variant':>9} " + " ".join(f"{k:>12}" for k in PHASES)
    print(head + f" {'ratio':>7} {'nodes':>6}")
    for pop in a.sizes:
        lms = time_variant(g, pop, "lms", a.generations)
        can = time_variant(g, pop, "canonical", a.generations)
        with _Naive(g):
            naive = time_variant(g, pop, "lms", a.generations)
        rows = [("lms", lms, "lms/can", lms["variation"] / can["variation"]),
                ("canonical", can, "", 1.0),
                ("naive", naive, "nai/lms", naive["variation"] / lms["variation"])]
        for name, r, _, ratio in rows:
            cells = " ".join(f"{1000 * r[k]:12.2f}" for k in PHASES)
            print(f"{pop:5d} {name:>9} {cells} {ratio:7.2f} {r['mean_nodes']:6.1f}")
    # Bigger trees (ramped full/grow over depths 12..18), as after bloat in a long run.
    big = {"init_min_depth": 12, "init_max_depth": 18, "max_depth": 20, "max_size": 300}
    lms = time_variant(g, a.sizes[0], "lms", a.generations, **big)
    can = time_variant(g, a.sizes[0], "canonical", a.generations, **big)
    for name, r, ratio in (("lms-big", lms, lms["variation"] / can["variation"]),
                           ("can-big", can, 1.0)):
        cells = " ".join(f"{1000 * r[k]:12.2f}" for k in PHASES)
        print(f"{a.sizes[0]:5d} {name:>9} {cells} {ratio:7.2f} {r['mean_nodes']:6.1f}")
    print("ratio: lms rows = LMS over canonical; naive row = naive XML round trip over lms;")
    print("nodes: mean tree size (elements) over the timed generations")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - t0:.1f} s")
