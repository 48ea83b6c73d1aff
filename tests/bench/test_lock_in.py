"""bench/lock_in.py's measures: the roll of a rigidly turned pose and the lock time."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

from bench.lock_in import lock_time_s, roll_deg
from bench.vs_mujoco import chain_pose
from snakewarp.gaits import sidewinding
from snakewarp.snake import SnakeConfig


def test_roll_of_the_commanded_pose_turned_about_its_head_axis():
    snake = SnakeConfig(n_steps=6)
    table = sidewinding(snake)[:6]
    a = math.radians(30.0)
    turn = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    poses = np.stack([chain_pose(table[max(s - 1, 0)], snake) for s in range(7)])
    np.testing.assert_allclose(roll_deg(poses, table, snake), 0.0, atol=1e-6)
    turned = poses @ turn.T + np.array([0.3, -0.2, 0.05])  # any offset: the fit removes it
    np.testing.assert_allclose(roll_deg(turned, table, snake), 30.0, atol=1e-6)


def test_lock_time_is_the_second_after_which_the_roll_stays():
    assert lock_time_s(np.array([10.0, 50.0, -80.0, 20.0, 21.0, 19.0, 20.0])) == 4.0
    assert lock_time_s(np.array([20.0] * 6)) == 1.0
    assert lock_time_s(np.array([179.0, -179.0, 178.0, -178.0])) == 1.0  # across +-180
    assert lock_time_s(np.array([0.0, 90.0, 180.0, 270.0, 271.0])) == math.inf
