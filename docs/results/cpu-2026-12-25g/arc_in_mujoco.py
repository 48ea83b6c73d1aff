"""Why the upright arc that rolls on here stops in MuJoCo: its contacts' softness, or what?

    python docs/results/cpu-2026-12-25g/arc_in_mujoco.py

The constant limit pose of ``test_rolling_resistance_brings_the_rolling_arc_to_rest`` (seed 25,
table 21 of ``_constant_limit_poses``), here and in MuJoCo (0.1 ms) with contacts of several
solref time constants (the twin's default 0.5 ms; MuJoCo needs at least 2 timesteps) and
damping ratios, and with the no-slip pass: the centre of mass's speed over the last second, and
how far it travelled.
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT), str(ROOT / "tests/snakewarp")]
from test_physics import _constant_limit_poses, _last_second_speed  # noqa: E402

from snakewarp import SnakeConfig, simulate  # noqa: E402
from snakewarp.mujoco_twin import MujocoSnakeOptions, simulate_mujoco  # noqa: E402

snake = SnakeConfig()
tab = _constant_limit_poses(snake, np.random.default_rng(25), 200)[21:22]


class Com:  # the last-second speed helper reads .com
    def __init__(self, com):
        self.com = com


def row(name, com):
    v = _last_second_speed(Com(com), snake)[0]
    d = np.linalg.norm(com[0, -1, :2] - com[0, 0, :2])
    print(f"| {name} | {v:.4f} | {d:.3f} |", flush=True)


print("| engine | speed over the last second (m/s) | travelled (m) |\n|---|---|---|")


for tc in (0.0002, 0.0005, 0.002, 0.01):
    row(f"MuJoCo 0.1 ms, contact timeconst {tc * 1e3:g} ms",
        simulate_mujoco(tab, snake, timestep=1e-4,
                        options=MujocoSnakeOptions(contact_timeconst_s=tc)))
row("MuJoCo 0.1 ms, 0.5 ms, no-slip 10",
    simulate_mujoco(tab, snake, timestep=1e-4, options=MujocoSnakeOptions(noslip_iterations=10)))
row("MuJoCo 0.1 ms, 0.5 ms, frictionless self contacts",
    simulate_mujoco(tab, snake, timestep=1e-4, options=MujocoSnakeOptions(self_friction=0.0)))
print("\n| snakewarp substeps | speed over the last second (m/s) | travelled (m) |\n|---|---|---|")
for n in (10, 20, 40, 80, 160, 320):
    row(f"{n}", simulate(tab, snake.model_copy(update={"substeps": n})).com)
row("20, rolling resistance 0.1 mm",
    simulate(tab, snake.model_copy(update={"rolling_resistance_m": 1e-4})).com)
row("20, frictionless self contacts",
    simulate(tab, snake.model_copy(update={"self_friction": 0.0})).com)
row("20, self contacts not held (self_static_friction off)",
    simulate(tab, snake.model_copy(update={"self_static_friction": False})).com)
