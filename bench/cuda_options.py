"""CUDA compile options of the physics: seconds per trial against the precise build.

    python bench/cuda_options.py [--device cuda:0] [--pops 200 4000] [--steps 30]

``SnakeConfig.fast_math`` compiles the kernel (every launch shape) with Warp's ``fast_math``:
NVRTC's approximate reciprocals, square roots and transcendentals, denormals flushed (CPU builds
stay precise); it is the default since the ninth session. For each variant the table times one
trial per population (the launch shape ``simulate`` picks) and prints the ratio against the
precise build measured in the same run,
and how far the centres of mass end from its (rounding differs, so chaotic gaits part).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import warp as wp  # noqa: E402

from bench.throughput import gait_tables  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402

VARIANTS = {"precise": {"fast_math": False}, "fast_math (default)": {"fast_math": True}}


def run_variant(snake: SnakeConfig, tables: dict[int, np.ndarray],
                device: str) -> dict[int, tuple[float, np.ndarray]]:
    """{pop: (wall seconds of one trial, final centres of mass [pop, 3])} for ``snake``."""
    out = {}
    for pop, tab in tables.items():
        simulate(tab[:, :1], snake, device=device)  # compile / load this launch shape
        t0 = time.perf_counter()
        com = simulate(tab, snake, device=device).com[:, -1]
        out[pop] = (time.perf_counter() - t0, com)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 4000])
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args()
    snake = SnakeConfig(n_steps=args.steps)
    rng = np.random.default_rng(0)
    tables = {p: gait_tables(snake, p, rng) for p in args.pops}
    dev = wp.get_device(args.device)
    print(f"# {dev.name} ({args.device}), {args.steps} control steps, warp {wp.__version__}")
    results = {name: run_variant(snake.model_copy(update=opts), tables, args.device)
               for name, opts in VARIANTS.items()}
    base = results["precise"]
    print("| variant | pop | s / trial | vs precise | median end-point distance to precise (m) |")
    print("|---|---|---|---|---|")
    for name, res in results.items():
        for pop, (sec, com) in res.items():
            dist = np.median(np.linalg.norm(com[:, :2] - base[pop][1][:, :2], axis=1))
            print(f"| {name} | {pop} | {sec:.3f} | {base[pop][0] / sec:.2f}x | {dist:.4f} |")


if __name__ == "__main__":
    main()
