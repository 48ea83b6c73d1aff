"""A/B of the CPU launch's chunks: each host thread one share (CPU_CHUNKS_PER_THREAD = 1, as
before) against small chunks taken in turn (8 a thread), alternating rounds on 200 random
genotypes' tables and 200 serpenoid tables; also checks the results are bit-identical.

    python docs/results/cpu-2026-12-24b/cpu_chunks.py [--rounds 4] [--pop 200]
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np

root = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(root), str(root / "bench")]
from throughput import gait_tables, genotype_tables  # noqa: E402

import snakewarp.physics._simulate as sim  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--rounds", type=int, default=4)
ap.add_argument("--pop", type=int, default=200)
args = ap.parse_args()
s = SnakeConfig()
rng = np.random.default_rng(0)
tables = {"genotypes": genotype_tables(s, args.pop, rng)[0],
          "serpenoid": gait_tables(s, args.pop, rng)}
simulate(tables["serpenoid"][:2], s)
times = {(t, c): [] for t in tables for c in (1, 8)}
coms = {}
for r in range(args.rounds):
    for name, a in tables.items():
        for c in ((1, 8) if r % 2 == 0 else (8, 1)):
            sim.CPU_CHUNKS_PER_THREAD = c
            t0 = time.perf_counter()
            com = simulate(a, s).com
            times[name, c].append(time.perf_counter() - t0)
            coms.setdefault((name, c), com)
print(f"{args.pop} snakes a launch, 2 host threads, {args.rounds} alternating rounds; "
      "s per 9 s trial of the population (best, median)")
print("| tables | one share a thread | 8 chunks a thread, in turn | ratio of medians | same com |")
print("|---|---|---|---|---|")
for name in tables:
    a, b = np.array(times[name, 1]), np.array(times[name, 8])
    same = np.array_equal(coms[name, 1], coms[name, 8])
    print(f"| {name} | {a.min():.2f}, {np.median(a):.2f} | {b.min():.2f}, {np.median(b):.2f} | "
          f"{np.median(a) / np.median(b):.2f}x | {same} |")
