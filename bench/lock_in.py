"""When a rolling gait locks into its steady state, in snakewarp and in MuJoCo (same run).

    python bench/lock_in.py [--gait sidewinding_w1.5] [--copies 8] [--seconds 9]
                            [--substeps 20] [--mujoco-timestep 1e-4]

Some sidewinding gaits start with a slipping transient in which the body rolls about its own
axis more slowly than the gait drives it, then lock into a periodic state that rolls once per
gait period. The 9 s average speed then depends on when the lock happens, which is chaotic. For
``--copies`` copies of the gait (copy 0 exact, the others with 1 mrad of noise) the table gives,
per engine: the speed over the whole trial and over its last 5 s, and the lock time, the first
whole second after which the body's roll at the same gait phase stays within 5 degrees of its
final value (roll: the rigid best fit of the commanded pose to the sphere centres, about the
head's axis). MuJoCo (the ``[mujoco]`` extra) is the baseline.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]

from bench.vs_mujoco import chain_pose  # noqa: E402
from snakewarp.gaits import REFERENCE_GAITS, perturbed_copies  # noqa: E402
from snakewarp.physics import simulate  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402

LOCK_TOL_DEG = 5.0


def roll_deg(segments: np.ndarray, table: np.ndarray, snake: SnakeConfig) -> np.ndarray:
    """Roll (deg) about the head's axis at every control step after the first: the rotation of
    the best rigid fit (Kabsch) of the commanded pose ``chain_pose`` to the recorded centres.
    segments [steps+1, n, 3] (m); table [steps, joints, 2] (rad)."""
    out = []
    for s in range(1, segments.shape[0]):
        p, q = chain_pose(table[s - 1], snake), segments[s]
        h = (p - p.mean(0)).T @ (q - q.mean(0))
        u, _, vt = np.linalg.svd(h)
        r = vt.T @ np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))]) @ u.T
        out.append(math.degrees(math.atan2(r[2, 1], r[2, 2])))
    return np.array(out)


def lock_time_s(same_phase_roll: np.ndarray) -> float:
    """First whole second after which the roll sampled once a period stays within
    LOCK_TOL_DEG of its final value; inf unless more than the last two samples agree."""
    d = np.abs((same_phase_roll - same_phase_roll[-1] + 180.0) % 360.0 - 180.0)
    bad = np.nonzero(d > LOCK_TOL_DEG)[0]
    t = bad[-1] + 2 if len(bad) else 1
    return float(t) if t <= len(same_phase_roll) - 2 else math.inf


def summary(segments: np.ndarray, tables: np.ndarray, snake: SnakeConfig,
            period_steps: int) -> list[tuple[float, float, float]]:
    """Per copy: (speed over the trial, speed over its last 5 s, lock time) in m/s, m/s, s."""
    rows = []
    late = snake.n_steps - round(5.0 / snake.dt_control_s)
    for seg, tab in zip(segments, tables, strict=True):
        com = seg.mean(1)
        v = float(np.linalg.norm(com[-1, :2] - com[0, :2]) / snake.trial_s)
        v_late = float(np.linalg.norm(com[-1, :2] - com[late, :2]) / 5.0)
        roll = roll_deg(seg, tab, snake)
        rows.append((v, v_late, lock_time_s(roll[period_steps - 1::period_steps])))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="sidewinding_w1.5", choices=sorted(REFERENCE_GAITS))
    ap.add_argument("--copies", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=9.0)
    ap.add_argument("--substeps", type=int, default=20)
    ap.add_argument("--mujoco-timestep", type=float, default=1e-4)
    ap.add_argument("--period-s", type=float, default=1.0, help="the gait's period (s)")
    args = ap.parse_args()
    base = SnakeConfig()
    snake = base.model_copy(update={"substeps": args.substeps,
                                    "n_steps": round(args.seconds / base.dt_control_s)})
    period = round(args.period_s / snake.dt_control_s)
    one = REFERENCE_GAITS[args.gait](base).astype(np.float32)
    reps = -(-snake.n_steps // len(one))  # the gait is periodic: repeat it for longer trials
    one = np.concatenate([one] * reps)[: snake.n_steps]
    tables = perturbed_copies(one[None], args.copies)
    engines = {f"snakewarp, {args.substeps} substeps":
               simulate(tables, snake, record="segments").segments.astype(np.float64)}
    try:
        from snakewarp.mujoco_twin import simulate_mujoco

        engines[f"MuJoCo, {args.mujoco_timestep * 1e3:g} ms"] = simulate_mujoco(
            tables, snake, timestep=args.mujoco_timestep, record="segments")
    except ImportError:
        print("(mujoco not installed: snakewarp only)")
    print(f"{args.gait}, {args.copies} copies (copy 0 exact, others 1 mrad noise), "
          f"{snake.trial_s:.0f} s trials")
    print("| engine | speed m/s: copy 0, mean [min, max] | last 5 s, mean | locked | "
          "median lock time s | copy 0 lock s |")
    print("|---|---|---|---|---|---|")
    means = {}
    for name, segs in engines.items():
        rows = np.array(summary(segs, tables, snake, period))
        v, v_late, lock = rows[:, 0], rows[:, 1], rows[:, 2]
        means[name] = v.mean()
        print(f"| {name} | {v[0]:.3f}, {v.mean():.3f} [{v.min():.3f}, {v.max():.3f}] | "
              f"{v_late.mean():.3f} | {np.isfinite(lock).sum()}/{len(lock)} | "
              f"{np.median(lock):.1f} | {lock[0]:.0f} |")
    if len(means) == 2:
        sw, mj = means.values()
        print(f"\nmean speed snakewarp / MuJoCo: {sw / mj:.2f}")


if __name__ == "__main__":
    main()
