"""Threads per snake on a GPU: seconds per trial against one thread per snake, same results.

    python bench/lanes.py [--device cuda:0] [--pops 200 1000 4000] [--lanes 1 2 4 8 16]
                          [--steps 180] [--fast-math | --precise]
                          [--layouts auto snake interleaved]

With one thread per snake, a small population leaves most of the GPU idle and a launch takes
as long as one thread needs for one snake. ``simulate(..., lanes=k)`` lets ``k`` neighbouring
threads of a warp share each snake's independent loops (``snakewarp.physics._kernels.
simulate_kernel``). For every population the table times one trial at each ``--lanes`` value
(those whose threads fit the GPU at most twice over), in blocks of one snake and in blocks of
a whole warp, with the ratio against ``lanes=1`` (at the block size ``simulate`` picks for it)
measured in the same run, and checks that the centres of mass, energies and servo statistics
are bit-identical to ``lanes=1``: on a GPU, where the lanes really run at once, a missing
barrier shows up there. ``auto`` marks what ``simulate`` picks by default (``cuda_launch``).
Every variant is a compile of its own; they are built in parallel processes first. The GPU's
default build (``SnakeConfig.fast_math``: the approximate one), or the other with ``--precise``.
``--layouts`` times every shape in each scratch layout (``auto``: the one ``simulate`` picks,
interleaved for one thread a snake and per snake for lanes; ``snake``: each snake's rows
contiguous; ``interleaved``: stored [k, pop], the snakes side by side); the layout moves
addresses only, so the results must stay the same bits.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.block_dim import precompile
from bench.throughput import add_precise_option, gait_tables
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig


def trial(tables: np.ndarray, snake: SnakeConfig, device: str, lanes: int, block: int,
          layout: str = "auto"):
    """(wall seconds of one trial, the Rollout), after a one-step warm-up of the same shape, in
    scratch ``layout`` (``_simulate._LAYOUT``)."""
    sim._LAYOUT = layout
    try:
        simulate(tables[:, :1], snake, device=device, lanes=lanes, block_dim=block)
        t0 = time.perf_counter()
        out = simulate(tables, snake, device=device, lanes=lanes, block_dim=block)
        return time.perf_counter() - t0, out
    finally:
        sim._LAYOUT = "auto"


def shapes_for(pop: int, lanes: list[int], sms: int) -> list[tuple[int, int]]:
    """(lanes, block size) variants timed for ``pop`` snakes: lanes=1 at its default block,
    each other lane count whose threads fit the GPU at most twice over in blocks of a warp, and
    in blocks of one snake where those fit it at most twice over too."""
    fits = 2 * sim.WARPS_PER_SM * sms  # warps
    out = [sim.cuda_launch(pop, sms, 1)]
    for k in sorted(set(lanes) - {1}):
        if pop * k <= fits * 32:
            out += sorted({(k, k), (k, max(k, 32))} if pop <= fits else {(k, max(k, 32))})
    return out


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in
               ("com", "energy_j", "max_torque_ratio", "over_torque_share", "max_speed_m_s"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 1000, 4000])
    ap.add_argument("--lanes", nargs="+", type=int, default=[1, 2, 4, 8, 16])
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--layouts", nargs="+", default=["auto"],
                    choices=["auto", "snake", "interleaved"])
    add_precise_option(ap)
    args = ap.parse_args()
    import warp as wp

    dev = wp.get_device(args.device)
    if dev.is_cpu:
        sys.exit("bench/lanes.py: needs a CUDA device")
    snake = SnakeConfig(n_steps=args.steps, fast_math=not args.precise)
    shapes = {sh for p in args.pops for sh in shapes_for(p, args.lanes, dev.sm_count)}
    t0 = time.perf_counter()
    precompile(sorted(shapes), args.device, fast_math=snake.fast_math)
    print(f"# {dev.name}, {dev.sm_count} SMs; {args.steps} control steps x {snake.substeps} "
          f"substeps; {len(shapes)} variants compiled in {time.perf_counter() - t0:.0f} s; "
          f"warp {wp.__version__}; {'precise' if args.precise else 'fast_math'} build")
    print("| pop | lanes | threads per block | layout | s / trial | snake-substeps/s | "
          "vs lanes=1 | bit-identical to lanes=1 |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for pop in args.pops:
        tables = gait_tables(snake, pop, rng)
        auto = sim.cuda_launch(pop, dev.sm_count)
        base_s = base = None
        for k, block in shapes_for(pop, args.lanes, dev.sm_count):
            for layout in args.layouts if base is not None else ["auto"]:
                sec, out = trial(tables, snake, args.device, k, block, layout)
                if base is None:
                    base_s, base = sec, out
                rate = pop * args.steps * snake.substeps / sec
                tag = " (auto)" if (k, block) == auto and layout == "auto" else ""
                print(f"| {pop} | {k}{tag} | {block} | {layout} | {sec:.3f} | {rate:.3g} | "
                      f"{base_s / sec:.2f}x | {'yes' if same(out, base) else 'NO'} |", flush=True)


if __name__ == "__main__":
    main()
