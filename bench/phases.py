"""Where a snake's time goes: clock cycles of each phase of the physics kernel, per launch shape.

    python bench/phases.py [--device cuda:0] [--pops 200 4000 20000] [--steps 60]

Runs ``simulate(..., profile=True)`` (``simulate_kernel``'s profiling variant: each snake's first
lane reads the clock after every phase, barrier waits included, so the phases add up to its
critical path) on random serpenoid tables at the launch shape ``simulate`` picks for each
population, and prints each phase's share of the cycles summed over the snakes, with the
kernel's wall time beside the profiled variant's (what the clock reads cost), and how many
active-set sweeps the joint solve makes a substep and how many of its block rows each
refactors (the multiplier of the solve's phases). On the CPU it profiles one thread per snake.
A second table gives what the warps pay for their slowest snake: on a GPU the snakes of a warp
(32 / lanes of them, neighbours in the population) run the sweeps until the last of them
settles, so it prints the mean over substeps of the most sweeps in each group of that many
neighbours, over the mean sweeps (1 = no waiting), for several group sizes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.block_dim import precompile
from bench.throughput import gait_tables
from snakewarp.physics import _simulate as sim
from snakewarp.physics import simulate
from snakewarp.physics._kernels import PHASES
from snakewarp.snake import SnakeConfig


def timed(tables, snake, device, profile):
    simulate(tables[:, :1], snake, device=device, profile=profile)  # compile and load
    t0 = time.perf_counter()
    out = simulate(tables, snake, device=device, profile=profile)
    return time.perf_counter() - t0, out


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
    args = ap.parse_args()
    import warp as wp

    dev = wp.get_device(args.device)
    snake = SnakeConfig(n_steps=args.steps)
    if not dev.is_cpu:  # every variant at once, in parallel processes
        shapes = sorted({sim.cuda_launch(p, dev.sm_count) for p in args.pops})
        for profile in (False, True):
            precompile(shapes, args.device, profile)
    rng = np.random.default_rng(0)
    cols, rows, waits = [], {}, []
    for pop in args.pops:
        tables = gait_tables(snake, pop, rng)
        plain_s, plain = timed(tables, snake, args.device, False)
        prof_s, prof = timed(tables, snake, args.device, True)
        assert np.array_equal(plain.com, prof.com), "the profiled kernel changed the results"
        cyc = prof.phase_cycles.sum(axis=0).astype(float)
        shape = "1 x 1" if dev.is_cpu else "{} x {}".format(*sim.cuda_launch(pop, dev.sm_count))
        subs = args.steps * snake.substeps * pop
        sweeps, refactored = prof.solver_sweeps.sum(axis=0)
        cols.append(f"{pop} ({shape}): {plain_s:.2f} s, profiled {prof_s:.2f} s; "
                    f"{sweeps / subs:.2f} sweeps a substep, {refactored / sweeps:.1f} rows each")
        for name, c in zip(PHASES, cyc):
            rows.setdefault(name, []).append(100.0 * c / cyc.sum())
        waits.append((pop, shape, [warp_cost(prof.substep_sweeps, g) for g in GROUPS]))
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


if __name__ == "__main__":
    main()
