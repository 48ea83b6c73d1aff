"""How well the joint solve's sweep cap keeps the servos to their torque limit, and what it
does to fitness.

    python bench/servo_torque.py [--sweeps 3 6 12 24] [--steps 180] [--device cpu|cuda:0]

The joint solve caps a servo's impulse at ``max_torque * h`` with an active set of at most
``SnakeConfig.solver_sweeps`` sweeps a substep; where it has not settled, the last solve may ask
more. For three sets of tables (the reference gaits, random sidewinding serpenoids, the physics
tests' random / bang-bang / NaN tables) the table gives the share of servo-substeps above 1.05
times the limit (``Rollout.over_torque_share``), the worst ratio of any substep
(``Rollout.max_torque_ratio``), the fastest sphere, the fitness against a settled solve
(``TIGHT`` sweeps: the median and worst relative change, of at least 1 fitness point; the
random and extreme tables are chaotic, so only their median says much), and the wall time
against the default cap measured in the same run (one thread on the CPU, so that the times
compare; on a GPU each set is one launch, whose time is its slowest snake's).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "snakewarp")]

from bench.throughput import gait_tables  # noqa: E402
from snakewarp import gaits  # noqa: E402
from snakewarp.fitness import fitness  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402


def table_sets(snake: SnakeConfig) -> dict[str, np.ndarray]:
    from test_physics import _extreme_tables

    return {
        "9 reference gaits": np.stack([g(snake) for g in gaits.REFERENCE_GAITS.values()]),
        "32 random sidewinding": gait_tables(snake, 32, np.random.default_rng(0)),
        "64 extreme (tests)": _extreme_tables(snake, np.random.default_rng(0), 64),
    }


#: the sweep cap of the settled solve that fitness is compared with (no table needs more)
TIGHT = 48


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweeps", nargs="+", type=int, default=[3, 6, 12, 24])
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--device", default="cpu")
    args = ap.parse_args()
    base = SnakeConfig(n_steps=args.steps)
    sets = table_sets(base)
    default = base.solver_sweeps
    caps = sorted(set(args.sweeps) | {default})
    print(f"{args.device}: {args.steps} control steps x {base.substeps} substeps; default cap "
          f"{default} sweeps; fitness against {TIGHT} sweeps")
    print("| tables | sweeps | over-torque share: median, max | worst ratio: median, max | "
          "fastest sphere m/s | fitness change: median, worst | wall s | time vs default |")
    print("|---|---|---|---|---|---|---|---|")
    for name, tables in sets.items():
        rows = {}
        for cap in [TIGHT, *caps]:
            snake = base.model_copy(update={"solver_sweeps": cap})
            # load the kernel (and on a GPU compile the launch shape) outside the timing
            simulate(tables[:, :1], snake, device=args.device, threads=1)
            t0 = time.perf_counter()
            r = simulate(tables, snake, device=args.device, threads=1)
            rows[cap] = (r, time.perf_counter() - t0)
        tight = fitness(rows[TIGHT][0].com, base)
        for cap in caps:
            r, sec = rows[cap]
            share, ratio = r.over_torque_share, r.max_torque_ratio
            rel = np.abs(fitness(r.com, base) - tight) / np.maximum(np.abs(tight), 1.0)
            print(f"| {name} | {cap} | {100 * np.median(share):.2f} %, {100 * share.max():.2f} % | "
                  f"{np.median(ratio):.2f}, {ratio.max():.2f} | {r.max_speed_m_s.max():.1f} | "
                  f"{100 * np.median(rel):.1f} %, {100 * rel.max():.0f} % | {sec:.1f} | "
                  f"{sec / rows[default][1]:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
