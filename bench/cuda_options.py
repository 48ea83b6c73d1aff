"""CUDA compile options of the physics module: seconds per trial against Warp's defaults.

    python bench/cuda_options.py [--device cuda:0] [--pops 200 4000] [--steps 30]

The kernel is bound by the serial instruction latency of a snake's thread or lane 0 (6x6
Cholesky factors, square roots, divisions, atan2). The options go to both launch shapes' modules
(one thread per snake, ``COOP_LANES`` threads per snake). ``fast_math`` lets NVRTC use approximate
reciprocals, square roots and transcendentals and flush denormals (CPU builds ignore it). For
every variant the table times one trial per population (the launch shape ``simulate`` picks)
and prints the ratio against the defaults measured in the same run, and how far the centres of
mass end from the defaults' (floating-point order and rounding differ, so chaotic gaits part).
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
from snakewarp.physics._kernels import simulate_kernel  # noqa: E402
from snakewarp.physics import _simulate as sim  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402

VARIANTS = {"default": {"fast_math": False}, "fast_math": {"fast_math": True}}


def set_options(options: dict) -> None:
    for lanes in (1, sim.COOP_LANES):
        wp.set_module_options(options, module=simulate_kernel(lanes).module)


def run_variant(options: dict, tables: dict[int, np.ndarray], snake: SnakeConfig,
                device: str) -> dict[int, tuple[float, np.ndarray]]:
    """{pop: (wall seconds of one trial, final centres of mass [pop, 3])} under ``options``."""
    set_options(options)
    sim._LOADED.clear()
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
    results = {name: run_variant(opts, tables, snake, args.device)
               for name, opts in VARIANTS.items()}
    base = results["default"]
    print("| variant | pop | s / trial | vs default | median end-point distance to default (m) |")
    print("|---|---|---|---|---|")
    for name, res in results.items():
        for pop, (sec, com) in res.items():
            dist = np.median(np.linalg.norm(com[:, :2] - base[pop][1][:, :2], axis=1))
            print(f"| {name} | {pop} | {sec:.3f} | {base[pop][0] / sec:.2f}x | {dist:.4f} |")
    set_options(VARIANTS["default"])


if __name__ == "__main__":
    main()
