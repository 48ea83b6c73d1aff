"""Which part of the default step makes upright arcs roll on: the rolling-on count of
``arcs_by_step.py`` at 20 substeps with one setting changed at a time, and at 10 and 30 substeps.

    python docs/results/cpu-2026-12-25g/arcs_by_setting.py
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path[:0] = [str(ROOT), str(ROOT / "tests/snakewarp")]
from test_physics import _constant_limit_poses, _last_second_speed  # noqa: E402

from snakewarp import SnakeConfig, simulate  # noqa: E402

snake = SnakeConfig()
tab = np.concatenate([_constant_limit_poses(snake, np.random.default_rng(s), 200)
                      for s in range(6, 26)])
base = _last_second_speed(simulate(tab, snake), snake) > 0.05
print(f"| setting | poses rolling faster than 5 cm/s (of {len(tab)}) | of them also at the default |")
print("|---|---|---|")
print(f"| default (20 substeps) | {base.sum()} | {base.sum()} |", flush=True)
for name, update in [("10 substeps", {"substeps": 10}), ("30 substeps", {"substeps": 30}),
                     ("48 solver sweeps", {"solver_sweeps": 48}),
                     ("frictionless self contacts", {"self_friction": 0.0}),
                     ("self contacts not held", {"self_static_friction": False}),
                     ("rolling resistance 0.01 mm", {"rolling_resistance_m": 1e-5}),
                     ("friction 0.8 / 0.8 (static = dynamic)", {"friction_dynamic": 0.8})]:
    cfg = snake.model_copy(update=update)
    r = _last_second_speed(simulate(tab, cfg), cfg) > 0.05
    print(f"| {name} | {r.sum()} | {(r & base).sum()} |", flush=True)
