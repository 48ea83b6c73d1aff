"""GPU launch shape: seconds per trial for snakes per thread block and scratch layout.

    python bench/block_dim.py [--device cuda:0] [--pops 200 4000 20000] [--steps 30]

Each thread simulates one snake serially, so a launch is bound by one thread's latency and by
how the population lands on the multiprocessors. For every population the table times one trial
(``--steps`` control steps, full-length trials scale linearly) at several block sizes and both
scratch layouts (``snake``: each snake's rows contiguous; ``interleaved``: stored [k, pop] so a
warp's loads coalesce), with the ratio against Warp's default launch (256 threads per block,
interleaved) measured in the same run. ``auto`` is what ``simulate`` picks (``cuda_block_dim``).
Every block size is a separate compile; they are built in parallel processes first.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.throughput import FAST_MATH, gait_tables, time_snakewarp
from snakewarp.physics import _simulate as sim
from snakewarp.snake import SnakeConfig

WARP_DEFAULT = 256


def candidates(pop: int, sm_count: int) -> list[int]:
    """Block sizes worth timing for a population: the auto choice, one block per SM, and the
    powers of two up to Warp's default that give at most 16 blocks per SM."""
    per_sm = min(-(-pop // sm_count), sim.MAX_BLOCK_DIM)
    powers = {b for b in (2**k for k in range(9)) if -(-pop // b) <= 16 * sm_count}
    return sorted(powers | {sim.cuda_block_dim(pop, sm_count), per_sm})


def precompile(shapes: list[tuple[int, int]], device: str, profile: bool = False,
               fast_math: bool = FAST_MATH, build: dict | None = None,
               wait: bool = True) -> list[subprocess.Popen]:
    """Build every (lanes, block size) variant of the physics kernel that ``simulate`` launches
    on a GPU (``kernel_options``; its profiling variant with ``profile``, its ``fast_math``
    build with ``fast_math``, ``simulate_kernel``'s CUDA build options ``build`` on top) at
    once, one process each; the processes (finished, unless ``wait`` is false)."""
    code = (
        "import sys, warp as wp; wp.config.quiet = True; "
        "from snakewarp.physics._simulate import kernel_options, simulate_kernel; "
        "lanes = int(sys.argv[1]); "
        f"wp.load_module(simulate_kernel(lanes, {profile}, {fast_math}, "
        f"**(kernel_options(False, lanes) | {build or {}!r})).module, device='{device}', "
        "block_dim=int(sys.argv[2]))"
    )
    procs = [subprocess.Popen([sys.executable, "-c", code, str(lanes), str(b)])
             for lanes, b in shapes]
    for p in procs if wait else ():
        p.wait()
    return procs


def warm_up(device: str, max_pop: int, fast_math: bool = FAST_MATH) -> float:
    """Compile, in parallel, every launch shape ``simulate`` may pick for up to ``max_pop``
    snakes on each CUDA part of ``device`` ("cpu", "cuda:N" or "cuda:N+cpu"; the
    ``SnakeConfig.fast_math`` build with ``fast_math``), and load each part's kernel into this
    process; seconds taken. Benches call it so that no compile lands inside a timing."""
    import warp as wp

    t0 = time.perf_counter()
    snake = SnakeConfig(n_steps=1, fast_math=fast_math)
    for part in device.split("+"):
        dev = wp.get_device(part)
        if not dev.is_cpu:
            shapes = {sim.cuda_launch(n, dev.sm_count) for n in range(1, max_pop + 1)}
            precompile(sorted(shapes), part, fast_math=fast_math)
        sim.simulate(np.zeros((1, 1, snake.n_joints, 2), np.float32), snake, device=part)
    return time.perf_counter() - t0


def time_trial(tables, snake: SnakeConfig, device: str, block_dim: int, layout: str) -> float:
    sim._LAYOUT = layout
    return time_snakewarp(tables, snake, device, block_dim=block_dim, lanes=1)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 4000, 20000])
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args()
    import warp as wp

    dev = wp.get_device(args.device)
    if dev.is_cpu:
        sys.exit("bench/block_dim.py: needs a CUDA device (a CPU launch has no blocks)")
    snake = SnakeConfig(n_steps=args.steps)
    plan = {pop: candidates(pop, dev.sm_count) for pop in args.pops}
    t0 = time.perf_counter()
    precompile(sorted({(1, b) for bs in plan.values() for b in bs}), args.device)
    print(f"{dev.name}, {dev.sm_count} SMs; {args.steps} control steps x {snake.substeps} "
          f"substeps per trial; variants compiled in {time.perf_counter() - t0:.0f} s")
    print(f"{'pop':>6s} {'block':>5s} {'layout':>11s} {'s/trial':>8s} {'x default':>9s}")
    rng = np.random.default_rng(0)
    for pop, block_dims in plan.items():
        tables = gait_tables(snake, pop, rng)
        base = time_trial(tables, snake, args.device, WARP_DEFAULT, "interleaved")
        auto = sim.cuda_block_dim(pop, dev.sm_count)
        for b in block_dims:
            for layout in ("snake", "interleaved"):
                sec = base if (b, layout) == (WARP_DEFAULT, "interleaved") else time_trial(
                    tables, snake, args.device, b, layout)
                tag = " auto" if b == auto and layout == "interleaved" else ""
                print(f"{pop:6d} {b:5d} {layout:>11s} {sec:8.3f} {base / sec:8.2f}x{tag}",
                      flush=True)
    sim._LAYOUT = "auto"


if __name__ == "__main__":
    main()
