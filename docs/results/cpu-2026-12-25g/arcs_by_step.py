"""How many constant limit poses roll on (faster than 5 cm/s over the last second) at each step.

    python docs/results/cpu-2026-12-25g/arcs_by_step.py

The 200 poses of each of seeds 6-25 of ``_constant_limit_poses`` (the tables of
``test_constant_poses_at_the_limits_come_to_rest`` and of the rolling-resistance test), at 20,
40 and 80 substeps: how many roll, and whether the same ones do. Those that roll at 20
substeps are run in MuJoCo at 0.1 ms too.
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT), str(ROOT / "tests/snakewarp")]
from test_physics import _constant_limit_poses, _last_second_speed  # noqa: E402

from snakewarp import SnakeConfig, simulate  # noqa: E402
from snakewarp.mujoco_twin import simulate_mujoco  # noqa: E402

snake = SnakeConfig()
tab = np.concatenate([_constant_limit_poses(snake, np.random.default_rng(s), 200)
                      for s in range(6, 26)])
rolling = {}
for n in (20, 40, 80):
    cfg = snake.model_copy(update={"substeps": n})
    rolling[n] = _last_second_speed(simulate(tab, cfg), cfg) > 0.05
    print(f"{n} substeps: {rolling[n].sum()} of {len(tab)} poses roll faster than 5 cm/s",
          flush=True)
print(f"rolling at 20 and 40: {(rolling[20] & rolling[40]).sum()}, 20 and 80: "
      f"{(rolling[20] & rolling[80]).sum()}, 40 and 80: {(rolling[40] & rolling[80]).sum()}, "
      f"all three: {(rolling[20] & rolling[40] & rolling[80]).sum()}")


class Com:
    def __init__(self, com):
        self.com = com


idx = np.flatnonzero(rolling[20])
v = _last_second_speed(Com(simulate_mujoco(tab[idx], snake, timestep=1e-4)), snake)
print(f"MuJoCo 0.1 ms on the {len(idx)} that roll at 20 substeps: {int((v > 0.05).sum())} roll, "
      f"speeds {np.round(np.sort(v), 3).tolist()}")
