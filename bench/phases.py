"""Where a snake's time goes: clock cycles of each phase of the physics kernel, per launch shape.

    python bench/phases.py [--device cuda:0] [--pops 200 4000 20000] [--steps 60]

Runs ``simulate(..., profile=True)`` (``simulate_kernel``'s profiling variant: each snake's first
lane reads the clock after every phase, barrier waits included, so the phases add up to its
critical path) on random serpenoid tables (``--tables genotypes``: random genotypes') at the
launch shape ``simulate`` picks for each population, and prints each phase's share of the
cycles summed over the snakes, with the kernel's wall time beside the profiled variant's (what
the clock reads cost), and how many
active-set sweeps the joint solve makes a substep and how many of its block rows each
refactors (the multiplier of the solve's phases). On the CPU it profiles one thread per snake.
A second table gives what the warps pay for their slowest snake: on a GPU the snakes of a warp
(32 / lanes of them, neighbours in the population) run the sweeps until the last of them
settles, so it prints the mean over substeps of the most sweeps in each group of that many
neighbours, over the mean sweeps (1 = no waiting), for several group sizes.
A third gives the bytes each snake's substep stores into its scratch (a lower bound on its memory
traffic, ``substep_stores``) at the measured sweeps and rows, the population's scratch against
the GPU's L2 cache, and the snake-substeps per second that those stores alone allow at
``--bandwidth`` (the GPU memory's TB/s; 3.35 for an H100 SXM), beside the 3e8 target.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.block_dim import precompile
from bench.throughput import TABLES, add_tables_option
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.physics._kernels import PHASES
from snakewarp.snake import SnakeConfig


def timed(tables, snake, device, profile):
    simulate(tables[:, :1], snake, device=device, profile=profile)  # compile and load
    t0 = time.perf_counter()
    out = simulate(tables, snake, device=device, profile=profile)
    return time.perf_counter() - t0, out


#: bytes stored per snake-substep, counted from ``_kernels.py`` (f25c231): (fixed, per sweep,
#: per refactored block row). Fixed: the prediction (x, q, v, previous x, q: 68 B a sphere),
#: the velocities (24 B), the joint rows (ra, rb, gradients, C, mask, fix, angles, kinds: 148 B
#: a joint), the held inverse masses (108 B a sphere), the first sweep's J W J^T blocks and
#: masked terms of every joint (D, B: 288 B; the right-hand side: 24 B; the masked D and B:
#: 288 B more where the kernel stores them, ``STORES_MASKED_PER_JOINT``) and the position update
#: (28 B a sphere). Per sweep: every joint's multipliers (24 B). Per refactored row: its Cholesky
#: factor, L^-1 B and y (312 B). Later sweeps' recomputed blocks and terms, the contacts and a
#: second Newton step are left out, so this is a lower bound.
STORES_PER_SPHERE = 68 + 24 + 108 + 28
STORES_PER_JOINT = 148 + 288 + 24
STORES_MASKED_PER_JOINT = 288
STORES_PER_SWEEP_JOINT = 24
STORES_PER_ROW = 312
#: snake-substeps per second of issue 3's target at 20,000 snakes (one H100)
TARGET_RATE = 3e8


def substep_stores(n_seg: int, sweeps: float, rows: float, store_masked: bool = True) -> float:
    """Bytes a snake's substep stores at ``sweeps`` sweeps and ``rows`` refactored block rows
    (both per substep), by a kernel that stores the masked blocks or not (``store_masked``)."""
    n_joints = n_seg - 1
    per_joint = STORES_PER_JOINT + (STORES_MASKED_PER_JOINT if store_masked else 0)
    return (n_seg * STORES_PER_SPHERE + n_joints * per_joint
            + sweeps * n_joints * STORES_PER_SWEEP_JOINT + rows * STORES_PER_ROW)


#: group sizes of the waiting table: the snakes a warp holds at 32, 16, 8, 4, 2 and 1 lanes each
GROUPS = (1, 2, 4, 8, 16, 32)


def warp_cost(substep_sweeps: np.ndarray, group: int) -> float:
    """The sweeps that groups of ``group`` neighbouring snakes make when each group runs until
    its slowest snake settles, over the sweeps they need: sum over groups and substeps of the
    group's most sweeps times ``group``, over the sum of all sweeps. ``substep_sweeps``
    [pop, substeps]; a short last group is left out."""
    full = substep_sweeps[: substep_sweeps.shape[0] // group * group]
    worst = full.reshape(-1, group, full.shape[1]).max(axis=1)
    return float(worst.sum() * group / full.sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 4000, 20000])
    ap.add_argument("--steps", type=int, default=60)
    add_tables_option(ap)
    ap.add_argument("--bandwidth", type=float, default=3.35, help="GPU memory, TB/s")
    ap.add_argument("--l2-mb", type=float, default=50.0, help="GPU L2 cache, MB (H100: 50)")
    args = ap.parse_args()
    import warp as wp

    dev = wp.get_device(args.device)
    snake = SnakeConfig(n_steps=args.steps)
    if not dev.is_cpu:  # every variant at once, in parallel processes
        shapes = sorted({sim.cuda_launch(p, dev.sm_count) for p in args.pops})
        for profile in (False, True):
            precompile(shapes, args.device, profile)
    rng = np.random.default_rng(0)
    cols, rows, waits, stores = [], {}, [], []
    for pop in args.pops:
        tables = TABLES[args.tables](snake, pop, rng)
        plain_s, plain = timed(tables, snake, args.device, False)
        prof_s, prof = timed(tables, snake, args.device, True)
        assert np.array_equal(plain.com, prof.com), "the profiled kernel changed the results"
        cyc = prof.phase_cycles.sum(axis=0).astype(float)
        lanes, block = (1, 1) if dev.is_cpu else sim.cuda_launch(pop, dev.sm_count)
        shape = f"{lanes} x {block}"
        opts = sim.kernel_options(dev.is_cpu, lanes)
        stored = opts["store_masked"]
        subs = args.steps * snake.substeps * pop
        sweeps, refactored = prof.solver_sweeps.sum(axis=0)
        cols.append(f"{pop} ({shape}): {plain_s:.2f} s, profiled {prof_s:.2f} s; "
                    f"{sweeps / subs:.2f} sweeps a substep, {refactored / sweeps:.1f} rows each")
        for name, c in zip(PHASES, cyc):
            rows.setdefault(name, []).append(100.0 * c / cyc.sum())
        waits.append((pop, shape, [warp_cost(prof.substep_sweeps, g) for g in GROUPS]))
        size = sim.scratch_bytes(snake, lanes, **sim.layout_options(opts))
        stores.append((pop, substep_stores(snake.n_segments, sweeps / subs, refactored / subs,
                                           stored), size))
    print(f"# {dev.name}; {args.steps} control steps x {snake.substeps} substeps; share of "
          "each snake's first-lane cycles (%); columns: population (lanes x threads per block)")
    print("| phase | " + " | ".join(cols) + " |")
    print("|---|" + "---|" * len(cols))
    for name in sorted(rows, key=lambda n: -rows[n][0]):
        print(f"| {name} | " + " | ".join(f"{v:.1f}" for v in rows[name]) + " |")
    print("\n# sweeps made when groups of neighbouring snakes wait for their slowest one, over "
          "the sweeps needed; a warp holds 32 / lanes snakes")
    print("| population (lanes x threads per block) | " + " | ".join(f"{g} snakes" for g in GROUPS)
          + " |")
    print("|---|" + "---|" * len(GROUPS))
    for pop, shape, costs in waits:
        print(f"| {pop} ({shape}) | " + " | ".join(f"{c:.2f}" for c in costs) + " |")
    print("\n# bytes a snake's substep stores into its scratch, a lower bound on its traffic; "
          f"once the population's scratch exceeds the L2 ({args.l2_mb:.0f} MB), the stores "
          f"reach the memory, and at {args.bandwidth} TB/s they alone allow this rate")
    print("| population | stores per snake-substep (kB) | scratch a snake (kB) | scratch / L2 "
          "| bound (snake-substeps/s) | bound / 3e8 target |")
    print("|---|---|---|---|---|---|")
    for pop, b, scratch in stores:
        bound = args.bandwidth * 1e12 / b
        print(f"| {pop} | {b / 1e3:.1f} | {scratch / 1e3:.1f} | "
              f"{pop * scratch / (args.l2_mb * 1e6):.1f}x | {bound:.2e} | "
              f"{bound / TARGET_RATE:.2f}x |")


if __name__ == "__main__":
    main()
