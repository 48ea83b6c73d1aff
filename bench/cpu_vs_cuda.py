"""CPU and CUDA give statistically the same fitness (floating-point order differs, so single
chaotic gaits may not match bit for bit).

    python bench/cpu_vs_cuda.py [--population 200] [--device cuda:0] [--fast-math | --precise]
                                [--steps N]

Evaluates the same random genotypes of the snake grammar (ramped half-and-half, as an initial
population) and the reference gaits on both devices and prints mean, median, rank correlation
and the share of tables whose fitness agrees within 5 % (or 1 fitness point).
Each distinct angle table counts once: many random genotypes clamp to the same table (of
cpu_vs_cuda's 2,000, 290 to every angle at +limit), and counted per genotype that one chaotic
trajectory moved the median and 15 % of the agreement at once (physics README, "The fast_math
build and the joint stops").
The GPU runs its default build (``SnakeConfig.fast_math``: the approximate one), or the other
with ``--precise`` / ``--fast-math``; the CPU is precise either way.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench.throughput import add_precise_option, genotype_tables  # noqa: E402
from snakewarp.evaluate import distinct_trials, plausible  # noqa: E402
from snakewarp.fitness import fitness  # noqa: E402
from snakewarp.gaits import REFERENCE_GAITS  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402


def _ranks(x: np.ndarray) -> np.ndarray:
    r = np.empty(len(x))
    r[np.argsort(x, kind="stable")] = np.arange(len(x))
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=None, help="control steps (default: 180)")
    add_precise_option(ap)
    args = ap.parse_args(argv)
    snake = SnakeConfig(fast_math=not args.precise,
                        **({} if args.steps is None else {"n_steps": args.steps}))
    evolved, phenotypes = genotype_tables(snake, args.population,
                                          np.random.default_rng(args.seed))
    keep, inverse = distinct_trials(evolved)
    shared = np.bincount(inverse)
    print(f"{len(phenotypes)} random genotypes, {len(keep)} distinct angle tables (the largest "
          f"group of genotypes with one table: {shared.max()}); each table counts once")
    evolved, phenotypes = evolved[keep], [phenotypes[i] for i in keep]
    reference = np.stack([g(snake) for g in REFERENCE_GAITS.values()])
    print(f"{'set':10s} {'n':>4s} {'mean cpu':>9s} {'mean gpu':>9s} {'med cpu':>8s} "
          f"{'med gpu':>8s} {'rank corr':>9s} {'agree 5%':>9s} {'implaus.':>9s} {'cpu s':>6s} "
          f"{'gpu s':>6s}")
    worst = []
    for name, table in (("random", evolved), ("reference", reference)):
        out = {}
        for dev in ("cpu", args.device):
            simulate(table[:1], snake, device=dev)  # load kernels
            t0 = time.perf_counter()
            roll = simulate(table, snake, device=dev)
            out[dev] = (fitness(roll.com, snake), time.perf_counter() - t0, plausible(roll),
                        roll.max_speed_m_s)
        (a, ta, pa, sa), (b, tb, pb, sb) = out["cpu"], out[args.device]
        if name == "random":
            worst = np.argsort(-np.abs(a - b))[:5]
            worst = [(a[i], b[i], sa[i], sb[i], phenotypes[i]) for i in worst]
        corr = np.corrcoef(_ranks(a), _ranks(b))[0, 1]
        agree = np.mean(np.abs(a - b) <= np.maximum(1.0, 0.05 * np.abs(a)))
        print(f"{name:10s} {len(a):4d} {a.mean():9.3f} {b.mean():9.3f} {np.median(a):8.3f} "
              f"{np.median(b):8.3f} {corr:9.3f} {agree:9.1%} "
              f"{(~pa).sum():4d}/{(~pb).sum():<4d} {ta:6.2f} {tb:6.2f}")
    print("\nlargest disagreements (fitness cpu, gpu; peak sphere speed m/s cpu, gpu; phenotype):")
    for fa, fb, va, vb, ph in worst:
        print(f"  {fa:9.2f} {fb:9.2f}  {va:7.2f} {vb:7.2f}  {ph}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
