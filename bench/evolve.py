"""Time one full evolution of the paper's setup and compare with MuJoCo measured in the same run.

    python bench/evolve.py [--device cpu|cuda:0] [--population 200] [--generations 40]

All generations run (the fitness target is set out of reach) so that the figure is for a full
40-generation run. The baseline is the physics alone of the same evaluations in MuJoCo at a 1 ms
timestep: MuJoCo (CPU) on every core of this machine, and MuJoCo Warp when on a GPU, each timed
here on a sample of the run's own genotypes and scaled to the run's number of evaluations.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

import numpy as np  # noqa: E402

from bench.block_dim import warm_up  # noqa: E402
from snakewarp.config import EvolveConfig, merge  # noqa: E402
from snakewarp.controller import angle_table  # noqa: E402
from snakewarp.runner import run_until_done, start_run  # noqa: E402


class TimedEvaluator:
    """Wraps the run's evaluator to add up physics seconds and keep evaluated phenotypes."""

    def __init__(self, inner):
        self.inner, self.seconds, self.calls, self.phenotypes = inner, 0.0, 0, []

    def __call__(self, phenotypes, generations=None):
        t0 = time.perf_counter()
        out = self.inner(phenotypes, generations)
        self.seconds += time.perf_counter() - t0
        self.calls += 1
        self.phenotypes.extend(phenotypes[: max(0, 64 - len(self.phenotypes))])
        return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--generations", type=int, default=40)
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="lms")
    ap.add_argument("--out", default=None, help="keep the run directory here (default: temp)")
    ap.add_argument("--baseline-trials", type=int, default=4,
                    help="MuJoCo CPU trials timed to estimate its cost (0 skips it)")
    ap.add_argument("--mujoco-warp", action="store_true",
                    help="on CUDA, also time one generation in MuJoCo Warp (slow to compile)")
    args = ap.parse_args(argv)

    cfg = merge(EvolveConfig(), {"device": args.device, "seed": args.seed,
                                 "gp.population_size": args.population,
                                 "gp.max_generations": args.generations,
                                 "gp.target_fitness": float("inf"), "gp.variant": args.variant,
                                 "snake.n_steps": args.steps})
    from snakewarp.evaluate import SnakeEvaluator
    from snakewarp.runner import evaluator_key

    grammar_text = (ROOT / "grammars" / "snake.bnf").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        run = start_run(Path(args.out) if args.out else Path(tmp) / "run", cfg, grammar_text)
        ev = TimedEvaluator(SnakeEvaluator.from_config(cfg))
        warm_up(args.device, args.population)  # compile kernels outside the timing
        t0 = time.perf_counter()
        run_until_done([run], evaluators={evaluator_key(cfg): ev})
        total = time.perf_counter() - t0
        run.rundir.close()
    gens = run.history[-1]["generation"] + 1
    evals = run.evaluations
    snake = cfg.snake
    rows = [("snakewarp", args.device, total, ev.seconds, total - ev.seconds)]

    sample = angle_table(ev.phenotypes[: max(1, args.baseline_trials)], snake)
    if args.baseline_trials > 0:
        try:
            from snakewarp.mujoco_twin import simulate_mujoco

            t0 = time.perf_counter()
            simulate_mujoco(sample[: args.baseline_trials], snake)
            per_trial = (time.perf_counter() - t0) / args.baseline_trials
            cores = os.cpu_count() or 1
            mj = per_trial * evals / cores
            rows.append(("MuJoCo 1 ms (est.)", f"cpu x{cores}", mj, mj, float("nan")))
        except ImportError:
            print("(mujoco not installed: no CPU baseline)")
    if args.device.startswith("cuda") and args.mujoco_warp:
        try:
            from snakewarp.mujoco_twin import mujoco_warp_seconds_per_trial

            tile = np.repeat(sample, int(np.ceil(args.population / len(sample))), axis=0)
            per_gen = mujoco_warp_seconds_per_trial(tile[: args.population], snake,
                                                    device=args.device)
            rows.append(("MuJoCo Warp 1 ms (est.)", args.device, per_gen * gens,
                         per_gen * gens, float("nan")))
        except ImportError:
            print("(mujoco_warp not installed: no GPU baseline)")

    print(f"\nfull evolution: population {args.population}, {gens} generations, "
          f"{snake.n_steps} x {snake.dt_control_s * 1000:.0f} ms trial, {evals} evaluations, "
          f"best fitness {run.best_fitness:.2f}, {ev.inner.implausible} implausible trials "
          "scored 0")
    print(f"{'engine':26s} {'device':9s} {'total s':>9s} {'physics s':>10s} {'GP s':>8s} "
          f"{'x snakewarp':>12s}")
    for name, dev, tot, phys, gp in rows:
        print(f"{name:26s} {dev:9s} {tot:9.2f} {phys:10.2f} {gp:8.2f} {tot / total:12.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
