"""Throughput of snakewarp's physics: snake-substeps per second and seconds per trial.

    python bench/throughput.py [--devices cpu cuda:0] [--pops 200 2000 20000] [--steps 180]
                               [--repeat 1] [--cpu-threads N]

Prints one row per device and population: wall seconds for one trial of the whole population
(compile excluded), seconds per trial per snake, snake-substeps/s, and, when the optional
the ``mujoco`` package (``snakewarp.mujoco_twin``) is importable, MuJoCo (one CPU core, 1 ms
timestep) and MuJoCo Warp (GPU) on the same model as ratios ``snakewarp speed / MuJoCo speed``.
The CPU ratio is per core: snakewarp's CPU time is divided over the cores it used. With
``--repeat N`` each row times N rounds, snakewarp then MuJoCo's CPU rate in turn, and reports
the fastest of each (the least disturbed by other work on a shared machine) with the range of
the rounds' per-core ratios beside; MuJoCo Warp is timed once. ``--cpu-threads 1`` runs
snakewarp on one host thread, so that both engines are timed with one busy core (with every
core busy, the cores share the last-level cache and the memory).
Tables are random serpenoid sidewinding gaits (contacts and servos busy, like evolved gaits),
or with ``--tables genotypes`` those of random genotypes of ``grammars/snake.bnf`` (ramped
half-and-half, as a run's generation 0 and most of Fig. 5's populations: many bang-bang tables
at the joint limits, coils full of self contacts).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from snakewarp.physics import simulate
from snakewarp.snake import SnakeConfig


def gait_tables(snake: SnakeConfig, pop: int, rng: np.random.Generator) -> np.ndarray:
    """[pop, steps, joints, 2] sidewinding-like serpenoids with random wave numbers and phases."""
    t = (np.arange(snake.n_steps) * snake.dt_control_s)[None, :, None]
    j = np.arange(snake.n_joints)[None, None, :]
    waves = rng.uniform(0.5, 2.0, (pop, 1, 1))
    period = rng.uniform(0.5, 1.5, (pop, 1, 1))
    beta = 2 * np.pi * waves / snake.n_joints
    phase = 2 * np.pi * t / period - beta * j
    tab = np.stack([0.5 * np.sin(phase), -0.25 * np.cos(phase)], axis=-1)
    return np.clip(tab, -snake.joint_limit_rad, snake.joint_limit_rad).astype(np.float32)


def genotype_tables(snake: SnakeConfig, pop: int,
                    rng: np.random.Generator) -> tuple[np.ndarray, list[str]]:
    """([pop, steps, joints, 2] angle tables, their phenotypes) of ``pop`` random genotypes of
    ``grammars/snake.bnf`` (ramped half-and-half, depths 6 to 12: GP's initial population)."""
    import lpcsg
    from snakewarp.controller import angle_table

    grammar = lpcsg.Grammar.from_file(Path(__file__).resolve().parents[1] / "grammars"
                                      / "snake.bnf")
    phenotypes = [lpcsg.phenotype(t) for t in lpcsg.ramped_half_and_half(grammar, rng, pop, 6, 12)]
    return angle_table(phenotypes, snake), phenotypes


#: the tables ``--tables`` names: [pop, steps, joints, 2] for (snake, pop, rng)
TABLES = {"serpenoid": gait_tables,
          "genotypes": lambda snake, pop, rng: genotype_tables(snake, pop, rng)[0]}


def add_tables_option(ap: argparse.ArgumentParser) -> None:
    """``--tables serpenoid`` (the default) or ``genotypes``; read it back as
    ``TABLES[args.tables]``."""
    ap.add_argument("--tables", choices=sorted(TABLES), default="serpenoid",
                    help="random serpenoid gaits, or random genotypes of grammars/snake.bnf")


def time_snakewarp(tables: np.ndarray, snake: SnakeConfig, device: str,
                   **options) -> tuple[float, float]:
    """(wall seconds, process CPU seconds) of one simulate call, after a warm-up compile;
    ``options`` go to ``simulate`` (e.g. ``block_dim``). The warm-up is one control step of the
    whole population, so that it loads the launch shape (and hybrid split) the timing uses."""
    simulate(tables[:, :1], snake, device=device, **options)
    c0, t0 = time.process_time(), time.perf_counter()
    simulate(tables, snake, device=device, **options)
    return time.perf_counter() - t0, time.process_time() - c0


def cpu_row(tables: np.ndarray, snake: SnakeConfig, repeat: int, mujoco: bool,
            threads: int | None = None) -> str:
    """The CPU columns of a row: the fastest of ``repeat`` rounds of snakewarp (wall and CPU
    seconds, on ``threads`` host threads, all cores by default) and of MuJoCo's one-core rate,
    timed in turn, and the per-core ratio."""
    pop = len(tables)
    rounds = []
    for _ in range(repeat):
        wall, cpu = time_snakewarp(tables, snake, "cpu", threads=threads)
        rounds.append((wall, cpu, mujoco_cpu_rate(snake) if mujoco else None))
    wall = min(r[0] for r in rounds)
    cpu = min(r[1] for r in rounds)
    per_core = cpu / pop  # CPU seconds per snake-trial on one core
    line = (speed_columns(wall, pop, snake)
            + f"  {per_core * 1e3:6.1f} ms/snake/core ({cpu / wall:.2f} cores busy)")
    if not mujoco:
        return line + "  | MuJoCo skipped"
    if isinstance(rounds[0][2], str):
        return line + f"  | {rounds[0][2]}"
    sps = max(r[2] for r in rounds)
    ratio = snake.trial_s / 0.001 / sps / per_core
    line += (f"  | MuJoCo CPU {sps:,.0f} steps/s/core ({snake.trial_s / 0.001 / sps:.3f} s/trial)"
             f"  ratio {ratio:.1f}x per core")
    if repeat > 1:
        each = [snake.trial_s / 0.001 / r[2] / (r[1] / pop) for r in rounds]
        line += f" (best of {repeat}; rounds {min(each):.1f}-{max(each):.1f}x)"
    return line


def speed_columns(wall: float, pop: int, snake: SnakeConfig) -> str:
    """A row's speed: seconds per trial of the population, per snake, snake-substeps/s."""
    return (f"{wall:8.2f} s/trial  {wall / pop * 1e3:7.2f} ms/snake "
            f"{pop * snake.n_steps * snake.substeps / wall:10.3e} snake-substeps/s")


def twin():
    """``snakewarp.mujoco_twin``, or None where the ``mujoco`` package is not installed."""
    try:
        import mujoco  # noqa: F401

        from snakewarp import mujoco_twin
    except ImportError:
        return None
    return mujoco_twin


def mujoco_cpu_rate(snake: SnakeConfig) -> float | str:
    """MuJoCo's steps per second on one core at a 1 ms step, or why it cannot run."""
    mujoco_twin = twin()
    if mujoco_twin is None:
        return "mujoco not installed"
    return mujoco_twin.mujoco_cpu_steps_per_s(snake, timestep=0.001)


def mujoco_columns(snake: SnakeConfig, tables: np.ndarray, device: str) -> str:
    """MuJoCo Warp's seconds per trial on ``device`` for the same tables, or why not."""
    mujoco_twin = twin()
    if mujoco_twin is None:
        return "mujoco not installed"
    try:
        sec = mujoco_twin.mujoco_warp_seconds_per_trial(
            tables, snake, timestep=0.001, device=device
        )
    except ImportError:
        return "mujoco_warp not installed"
    return f"MuJoCo Warp {sec:.2f} s/trial"


#: the GPU build benches compile and time unless told ``--precise`` or ``--fast-math``:
#: SnakeConfig's default
FAST_MATH = SnakeConfig().fast_math


def add_precise_option(ap: argparse.ArgumentParser) -> None:
    """``--fast-math`` and ``--precise``: the GPU's approximate build
    (``SnakeConfig.fast_math=True``) or its precise one, SnakeConfig's default when neither is
    given. Read it back as ``not args.precise``."""
    default = " (the default)"
    ap.add_argument("--fast-math", dest="precise", action="store_false", default=not FAST_MATH,
                    help="the approximate GPU build (SnakeConfig.fast_math=True; the CPU is "
                    f"precise either way){default if FAST_MATH else ''}")
    ap.add_argument("--precise", dest="precise", action="store_true", default=not FAST_MATH,
                    help="the precise GPU build (SnakeConfig.fast_math=False)"
                    f"{'' if FAST_MATH else default}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--devices", nargs="+", default=None)
    ap.add_argument("--pops", nargs="+", type=int, default=[200, 2000, 20000])
    ap.add_argument("--steps", type=int, default=180)
    ap.add_argument("--substeps", type=int, default=None)
    add_precise_option(ap)
    add_tables_option(ap)
    ap.add_argument("--mujoco-max-pop", type=int, default=2000,
                    help="skip the MuJoCo columns above this population (0: never run them)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="CPU rows: rounds of snakewarp and MuJoCo in turn, the fastest of each")
    ap.add_argument("--cpu-threads", type=int, default=None,
                    help="CPU rows: snakewarp's host threads (default: every core; 1 times "
                    "both engines with one busy core, as MuJoCo's rate is)")
    args = ap.parse_args()
    import warp as wp

    devices = args.devices or ["cpu"] + [d.alias for d in wp.get_cuda_devices()][:1]
    base = SnakeConfig(n_steps=args.steps, fast_math=not args.precise)
    snake = base if args.substeps is None else base.model_copy(update={"substeps": args.substeps})
    rng = np.random.default_rng(0)
    cores = os.cpu_count() or 1
    print(
        f"snake: {snake.n_segments} spheres, {snake.substeps} substeps x {snake.n_steps} control "
        f"steps ({snake.dt_substep_s * 1e3:.2f} ms step, {snake.trial_s:.1f} s trial); "
        f"{cores} CPU cores ({args.cpu_threads or cores} snakewarp threads); {args.tables} tables"
    )
    for device in devices:
        for pop in args.pops:
            tables = TABLES[args.tables](snake, pop, rng)
            if device == "cpu":
                print(f"{device:10s} pop {pop:6d}: " + cpu_row(
                    tables, snake, args.repeat, pop <= args.mujoco_max_pop, args.cpu_threads),
                    flush=True)
                continue
            wall, _ = time_snakewarp(tables, snake, device)
            line = f"{device:10s} pop {pop:6d}: " + speed_columns(wall, pop, snake)
            gpu = device.split("+")[0]  # a hybrid "cuda:N+cpu" is compared with its GPU
            mj = mujoco_columns(snake, tables, gpu) if pop <= args.mujoco_max_pop \
                else "MuJoCo Warp skipped"
            if mj.startswith("MuJoCo Warp") and "skipped" not in mj:
                mj += f"  ratio {float(mj.split()[2]) / wall:.1f}x"
            print(line + "  | " + mj, flush=True)


if __name__ == "__main__":
    main()
