"""bench/throughput.py's CPU row: the fastest of its rounds of snakewarp and of MuJoCo."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

import bench.throughput as tp  # noqa: E402
from snakewarp.snake import SnakeConfig  # noqa: E402


def test_cpu_row_takes_the_fastest_round_of_each(monkeypatch):
    rates = iter([1000.0, 4000.0, 2000.0])  # MuJoCo steps/s in the three rounds
    seconds = iter([(2.0, 4.0), (1.0, 3.0), (3.0, 6.0)])  # snakewarp (wall, CPU) per round
    monkeypatch.setattr(tp, "mujoco_cpu_rate", lambda snake: next(rates))
    monkeypatch.setattr(tp, "time_snakewarp", lambda tables, snake, device, **o: next(seconds))
    snake = SnakeConfig(n_steps=2)
    row = tp.cpu_row(np.zeros((2, 2, snake.n_joints, 2), np.float32), snake, 3, True)
    trial_steps = snake.trial_s / 0.001
    assert "1.00 s/trial" in row and "1500.0 ms/snake/core" in row  # min wall, min CPU / 2
    assert "MuJoCo CPU 4,000 steps/s/core" in row
    best = trial_steps / 4000.0 / 1.5
    assert f"ratio {best:.1f}x per core" in row
    each = [trial_steps / r / (c / 2) for r, c in [(1000.0, 4.0), (4000.0, 3.0), (2000.0, 6.0)]]
    lo, hi = re.search(r"rounds ([\d.]+)-([\d.]+)x", row).groups()
    assert (float(lo), float(hi)) == (round(min(each), 1), round(max(each), 1))


def test_cpu_row_says_why_mujoco_is_missing(monkeypatch):
    monkeypatch.setattr(tp, "mujoco_cpu_rate", lambda snake: "mujoco not installed")
    monkeypatch.setattr(tp, "time_snakewarp", lambda tables, snake, device, **o: (1.0, 1.0))
    snake = SnakeConfig(n_steps=2)
    row = tp.cpu_row(np.zeros((1, 2, snake.n_joints, 2), np.float32), snake, 1, True)
    assert row.endswith("| mujoco not installed")


def test_cpu_row_runs_snakewarp_on_the_threads_asked_for(monkeypatch):
    asked = []
    monkeypatch.setattr(tp, "mujoco_cpu_rate", lambda snake: 1000.0)
    monkeypatch.setattr(tp, "time_snakewarp",
                        lambda tables, snake, device, **o: asked.append(o) or (1.0, 1.0))
    snake = SnakeConfig(n_steps=2)
    tables = np.zeros((1, 2, snake.n_joints, 2), np.float32)
    tp.cpu_row(tables, snake, 1, True, threads=1)
    tp.cpu_row(tables, snake, 1, True)
    assert asked == [{"threads": 1}, {"threads": None}]  # None: simulate's every core
