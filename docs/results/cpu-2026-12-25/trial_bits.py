"""Whole CPU trials, bit for bit, of the tree first on PYTHONPATH: extreme tables (as the tests
make them) in the challenging scene with joint 3 dead, zero tables, coils (self contacts).

    PYTHONPATH=_baseline python docs/results/cpu-2026-12-25/trial_bits.py base.npz
    PYTHONPATH=. python docs/results/cpu-2026-12-25/trial_bits.py new.npz
    python docs/results/cpu-2026-12-25/trial_bits.py --compare base.npz new.npz
"""
import sys
from pathlib import Path

import numpy as np


def save(out: str) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "snakewarp"))
    from test_physics import _extreme_tables

    from snakewarp.physics import simulate
    from snakewarp.scene import Scene
    from snakewarp.snake import SnakeConfig

    snake = SnakeConfig(n_steps=40)
    tab = _extreme_tables(snake, np.random.default_rng(7), 12)
    r = simulate(tab, snake, scene=Scene.challenging(snake, seed=1), record="segments",
                 dead_joints=[3])
    z = simulate(np.zeros((2, 40, snake.n_joints, 2), np.float32), snake, record="segments")
    coil = np.zeros((3, 40, snake.n_joints, 2), np.float32)
    coil[0, :, :, 0] = snake.joint_limit_rad
    coil[1, :, :, 0] = snake.joint_limit_rad * np.sign(np.sin(np.arange(40) / 3.0))[:, None]
    coil[2, :, :, 1] = snake.joint_limit_rad
    c = simulate(coil, snake, record="segments")
    np.savez(out, extreme=r.segments, energy=r.energy_j, zero=z.segments, coil=c.segments)


def compare(a: str, b: str) -> None:
    x, y = np.load(a), np.load(b)
    for k in x.files:
        same = np.array_equal(x[k].view(np.uint32), y[k].view(np.uint32))
        print(k, x[k].shape, "bits" if same else "DIFFER")


if __name__ == "__main__":
    compare(*sys.argv[2:4]) if sys.argv[1] == "--compare" else save(sys.argv[1])
