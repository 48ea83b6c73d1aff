"""Threads per snake on a GPU: seconds per trial against one thread per snake, same results.

    python bench/lanes.py [--device cuda:0] [--pops 200 1000 4000] [--lanes 1 8 16 32]
                          [--steps 180]

With one thread per snake, a small population leaves most of the GPU idle and a launch takes
as long as one thread needs for one snake. ``simulate(..., lanes=k)`` gives each snake a block
of ``k`` threads that share its independent loops (``snakewarp.physics._kernels.
simulate_kernel``). For every population the table times one trial at each ``--lanes`` value,
with the ratio against ``lanes=1`` (at the block size ``simulate`` picks for it) measured in the
same run, and checks that the centres of mass, energies and servo statistics are bit-identical
to ``lanes=1``: on a GPU, where the lanes really run at once, a missing barrier shows up there.
``auto`` marks what ``simulate`` picks by default (``cuda_lanes``). Every variant is a compile
of its own; they are built in parallel processes first.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.block_dim import launch_shape, precompile
from bench.throughput import gait_tables
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig


def trial(tables: np.ndarray, snake: SnakeConfig, device: str, lanes: int):
    """(wall seconds of one trial, the Rollout), after a one-step warm-up of the same shape."""
    simulate(tables[:, :1], snake, device=device, lanes=lanes)
    t0 = time.perf_counter()
    out = simulate(tables, snake, device=device, lanes=lanes)
    return time.perf_counter() - t0, out


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in
               ("com", "energy_j", "max_torque_ratio", "over_torque_share", "max_speed_m_s"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 1000, 4000])
    ap.add_argument("--lanes", nargs="+", type=int, default=[1, 8, 16, 32])
    ap.add_argument("--steps", type=int, default=180)
    args = ap.parse_args()
    import warp as wp

    dev = wp.get_device(args.device)
    if dev.is_cpu:
        sys.exit("bench/lanes.py: needs a CUDA device")
    snake = SnakeConfig(n_steps=args.steps)
    shapes = {(k, k) for k in args.lanes if k > 1}
    shapes |= {(1, sim.cuda_block_dim(p, dev.sm_count)) for p in args.pops}
    t0 = time.perf_counter()
    precompile(sorted(shapes), args.device)
    print(f"# {dev.name}, {dev.sm_count} SMs; {args.steps} control steps x {snake.substeps} "
          f"substeps; {len(shapes)} variants compiled in {time.perf_counter() - t0:.0f} s; "
          f"warp {wp.__version__}")
    print("| pop | lanes | s / trial | snake-substeps/s | vs lanes=1 | bit-identical to lanes=1 |")
    print("|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for pop in args.pops:
        tables = gait_tables(snake, pop, rng)
        base_s, base = trial(tables, snake, args.device, 1)
        auto = launch_shape(pop, dev.sm_count)[0]
        for k in sorted(set(args.lanes) | {1}):
            sec, out = (base_s, base) if k == 1 else trial(tables, snake, args.device, k)
            rate = pop * args.steps * snake.substeps / sec
            tag = " (auto)" if k == auto else ""
            print(f"| {pop} | {k}{tag} | {sec:.3f} | {rate:.3g} | {base_s / sec:.2f}x | "
                  f"{'yes' if same(out, base) else 'NO'} |", flush=True)


if __name__ == "__main__":
    main()
