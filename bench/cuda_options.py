"""CUDA builds of the physics: seconds per trial against the default build, same results or not.

    python bench/cuda_options.py [--device cuda:0] [--pops 200 2000 20000] [--steps 30]
                                 [--variants precise shared ...]

``SnakeConfig.fast_math`` compiles the kernel (every launch shape) with Warp's ``fast_math``:
NVRTC's approximate reciprocals, square roots and transcendentals, denormals flushed (CPU builds
stay precise); it is the default (it was not in the twentieth and twenty-first sessions: see
``SnakeConfig.fast_math``). The variants but ``precise`` keep the default build's arithmetic
and change only how ptxas places it (``simulate_kernel``'s ``max_registers`` and
``shared_spills``) or where it keeps its values (``store_masked``: the default build computes
the masked blocks where they are used at one thread a snake and stores them at more lanes;
``stored`` and ``computed`` do one or the other in every shape; ``prefetch``: the default
build prefetches the solve's loads one iteration ahead at one thread a snake only, the
``prefetchN`` variants N ahead in every shape), so they must end
bit-identical to it; some also force the threads per snake
(``lanes``), to use the warps that fewer registers let an SM hold. For each variant and
population the table times one trial at the launch shape ``simulate`` picks (or the variant's
lanes), with the ratio against the default build measured in the same run, how far the
centres of mass end from the default's (0 where the variant is the same arithmetic) and whether
they end bit for bit where the default's do. Every
variant's kernels are compiled first, in parallel processes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import warp as wp

from bench.block_dim import precompile
from bench.throughput import FAST_MATH, gait_tables
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig


class Variant(NamedTuple):
    """A build, as the table names it: ``fast_math``, at most ``max_registers`` a thread (0:
    ptxas's choice, 255 here), spills in shared memory, and the threads per snake (None:
    ``cuda_launch``'s)."""

    label: str
    fast_math: bool = FAST_MATH
    max_registers: int = 0
    shared_spills: bool = False
    lanes: int | None = None
    store_masked: bool | None = None  # None: ``simulate``'s choice (``stores_masked_blocks``)
    prefetch: int | None = None  # iterations ahead (0: none); None: ``kernel_options``'s

    def build(self, lanes: int, block: int) -> dict:
        """``simulate_kernel``'s build options for ``lanes`` a snake in blocks of ``block``."""
        stored = (sim.stores_masked_blocks(False, lanes) if self.store_masked is None
                  else self.store_masked)
        return {"max_registers": self.max_registers,
                "shared_spills": block if self.shared_spills else 0,
                "store_masked": stored} | (
                    {} if self.prefetch is None else {"prefetch": self.prefetch})


VARIANTS = {
    "default": Variant(f"{'fast_math' if FAST_MATH else 'precise'} (the default build)"),
    "precise": Variant("precise (`--set snake.fast_math=false`)", fast_math=False),
    "fast": Variant("fast_math (`--set snake.fast_math=true`)", fast_math=True),
    "shared": Variant("spills in shared memory", shared_spills=True),
    "reg168": Variant("at most 168 registers (12 warps an SM)", max_registers=168),
    "reg128": Variant("at most 128 registers (16 warps an SM)", max_registers=128),
    "lanes2": Variant("2 lanes a snake", lanes=2),
    "lanes2_reg200": Variant("2 lanes a snake, at most 200 registers (10 warps an SM)",
                             max_registers=200, lanes=2),
    "lanes2_reg168": Variant("2 lanes a snake, at most 168 registers (12 warps an SM)",
                             max_registers=168, lanes=2),
    "prefetch0": Variant("no prefetches, every shape", prefetch=0),
    "prefetch1": Variant("the solve's loops prefetch one iteration ahead, every shape",
                         prefetch=1),
    "prefetch2": Variant("the solve's loops prefetch two iterations ahead, every shape",
                         prefetch=2),
    "computed": Variant("masked blocks computed where used, every shape", store_masked=False),
    "stored": Variant("masked blocks stored, every shape", store_masked=True),
}


def shape(variant: Variant, pop: int, sm_count: int) -> tuple[int, int]:
    """(lanes, threads per block) of the variant's launch of ``pop`` snakes."""
    return sim.cuda_launch(pop, sm_count, variant.lanes)


def run_variant(variant: Variant, snake: SnakeConfig, tables: dict[int, np.ndarray],
                device: str, sm_count: int) -> dict[int, tuple[float, np.ndarray]]:
    """{pop: (wall seconds of one trial, final centres of mass [pop, 3])}."""
    snake = snake.model_copy(update={"fast_math": variant.fast_math})
    out = {}
    plain, masked = sim.simulate_kernel, sim._MASKED
    sim._MASKED = {None: "auto", True: "stored", False: "computed"}[variant.store_masked]
    try:
        for pop, tab in tables.items():
            build = variant.build(*shape(variant, pop, sm_count))
            sim.simulate_kernel = lambda *a, _b=build, **kw: plain(*a, **(kw | _b))
            simulate(tab[:, :1], snake, device=device, lanes=variant.lanes)  # load the shape
            t0 = time.perf_counter()
            com = simulate(tab, snake, device=device, lanes=variant.lanes).com[:, -1]
            out[pop] = (time.perf_counter() - t0, com)
    finally:
        sim.simulate_kernel, sim._MASKED = plain, masked
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 2000, 20000])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS),
                    help="builds to time beside the default")
    args = ap.parse_args()
    dev = wp.get_device(args.device)
    if dev.is_cpu:
        sys.exit("bench/cuda_options.py: needs a CUDA device (CPU builds ignore these options)")
    snake = SnakeConfig(n_steps=args.steps)
    rng = np.random.default_rng(0)
    tables = {p: gait_tables(snake, p, rng) for p in args.pops}
    names = ["default"] + [n for n in args.variants if n != "default"]
    t0 = time.perf_counter()
    procs = []
    for name in names:
        v = VARIANTS[name]
        for lanes, block in sorted({shape(v, p, dev.sm_count) for p in args.pops}):
            procs += precompile([(lanes, block)], args.device, fast_math=v.fast_math,
                                build=v.build(lanes, block), wait=False)
    for p in procs:
        p.wait()
    print(f"# {dev.name} ({args.device}), {args.steps} control steps, warp {wp.__version__}; "
          f"{len(procs)} kernels compiled in {time.perf_counter() - t0:.0f} s")
    print("| build | pop | lanes x block | s / trial | vs default | median end-point distance "
          "to the default's (m) | same bits |")
    print("|---|---|---|---|---|---|---|", flush=True)
    base = None
    for name in names:
        v = VARIANTS[name]
        res = run_variant(v, snake, tables, args.device, dev.sm_count)
        base = base or res
        for pop, (sec, com) in res.items():
            dist = np.median(np.linalg.norm(com[:, :2] - base[pop][1][:, :2], axis=1))
            lanes, block = shape(v, pop, dev.sm_count)
            same = "yes" if np.array_equal(com, base[pop][1]) else "no"
            print(f"| {v.label} | {pop} | {lanes} x {block} | {sec:.3f} | "
                  f"{base[pop][0] / sec:.2f}x | {dist:.4f} | {same} |", flush=True)


if __name__ == "__main__":
    main()
