"""No NaN or runaway beyond the tests: many more extreme angle tables, on any device and build.

    python bench/robustness.py [--device cuda:0] [--fast-math | --precise]
                               [--seeds 10 11 12 13 14 15 16 17] [--tables 1024] [--steps 30]
                               [--full 1024] [--scene clutter] [--damage 8]
                               [--set snake.FIELD=VALUE ...]

The tests' extreme tables (``_extreme_tables`` of tests/snakewarp/test_physics.py: random,
bang-bang, high-frequency bang-bang, out-of-range with NaN and inf, in turn) of ``--steps``
control steps, ``--tables`` of them per seed, then ``--full`` of them as whole trials (seed 0), on
the flat ground, in a scene of ``snakewarp.scene.SCENES`` (``--scene``), or in ``clutter``: 40
random boxes right around the start, drawn from each set's seed (``Scene.clutter``), with
``--damage`` joints dead (limp, only their limits act; evenly spread, the paper's choice),
and the robot's settings changed by ``--set`` (``snake.max_torque_nm=50``, as ``snakewarp
evolve`` takes them).
Prints per set whether every output is finite, the fastest sphere (m/s), the largest energy
(J), the deepest overlap (mm), the largest joint excess (mrad) and the largest share of
servo-substeps over their torque limit, beside the tests' bounds
(``snakewarp.physics.tolerances``: 10 m/s, 100 J, 5 mm, 100 mrad). Speed, overlap and excess
are the worst at the end of any substep (``simulate(..., audit=True)``), the energy at the
control-step samples. Exits 1 if a set breaks a bound, and names the bound.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "snakewarp")]

from bench.adversary import BOUNDS, bounds_text, harms  # noqa: E402
from bench.throughput import add_precise_option  # noqa: E402
from snakewarp.config import snake_with_sets  # noqa: E402
from snakewarp.damage import evenly_spread  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.scene import SCENES, Scene  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402


def main(argv=None) -> int:
    from test_physics import _extreme_tables

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    add_precise_option(ap)
    ap.add_argument("--seeds", nargs="+", type=int, default=list(range(10, 18)))
    ap.add_argument("--tables", type=int, default=1024, help="tables per seed")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--full", type=int, default=1024, help="whole-trial tables (0: none)")
    ap.add_argument("--scene", default="flat", choices=[*SCENES, "clutter"],
                    help="where (clutter: random boxes around the start, one scene per seed)")
    ap.add_argument("--damage", type=int, default=0, help="dead joints, evenly spread")
    ap.add_argument("--set", action="append", default=None, metavar="snake.FIELD=VALUE",
                    help="a SnakeConfig field, as snakewarp evolve takes it "
                    "(snake.max_torque_nm=50)")
    args = ap.parse_args(argv)
    try:
        full = snake_with_sets(SnakeConfig(fast_math=not args.precise), args.set)
        short = SnakeConfig.model_validate(full.model_dump() | {"n_steps": args.steps})
        dead = evenly_spread(args.damage, full.n_joints)
    except ValueError as e:  # a bad --set (ConfigError), --steps or --damage
        ap.error(str(e))

    def scene(snake: SnakeConfig, seed: int) -> Scene:
        return Scene.clutter(snake, seed) if args.scene == "clutter" else Scene.by_name(
            args.scene, snake, seed)

    sets = [(f"seed {seed}, {args.steps} steps", short, seed, args.tables) for seed in args.seeds]
    if args.full:
        sets.append(("seed 0, full trials", full, 0, args.full))
    print(f"# {args.device}{', precise GPU build' if args.precise else ''}: extreme tables, "
          f"scene {args.scene}{f', dead joints {list(dead)}' if dead else ''}"
          f"{''.join(f', {s}' for s in args.set or [])} (bounds {bounds_text()})")
    print("| set | tables | finite | fastest m/s | most J | deepest overlap mm "
          "| joint excess mrad | servo-substeps over the limit, worst snake | beyond | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    for name, snake, seed, n in sets:
        tables = _extreme_tables(snake, np.random.default_rng(seed), n)
        t0 = time.perf_counter()
        r = simulate(tables, snake, scene=scene(snake, seed), device=args.device,
                     dead_joints=dead, audit=True)
        secs = time.perf_counter() - t0
        finite = all(np.isfinite(np.asarray(v)).all() for v in (
            r.com, r.energy_j, r.max_speed_m_s, r.max_penetration_m, r.max_joint_excess_rad,
            r.max_torque_ratio))
        worst = {h: float(v.max()) for h, v in harms(r).items()}
        beyond = [h for h, bound in BOUNDS.items() if not worst[h] < bound]
        bad += not finite or bool(beyond)
        print(f"| {name} | {n} | {'yes' if finite else 'NO'} | {worst['speed']:.1f} "
              f"| {worst['energy']:.1f} | {worst['overlap']:.2f} | {worst['excess']:.1f} "
              f"| {100 * float(r.over_torque_share.max()):.3f} % "
              f"| {', '.join(beyond) or '-'} | {secs:.1f} |")
    print("all within the bounds" if not bad else f"{bad} set(s) beyond the bounds")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
