"""bench/phases.py's table of what the warps pay for their slowest snake."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

from bench.phases import substep_stores, warp_cost  # noqa: E402


def test_warp_cost_is_the_groups_most_sweeps_over_the_sweeps_needed():
    # 4 snakes x 2 substeps: pairs (1, 3) and (2, 2) wait for 3 and 2 in substep 0, (1, 1) and
    # (4, 2) for 1 and 4 in substep 1
    sweeps = np.array([[1, 1], [3, 1], [2, 4], [2, 2]])
    assert warp_cost(sweeps, 1) == 1.0
    assert warp_cost(sweeps, 2) == (3 + 2 + 1 + 4) * 2 / sweeps.sum()
    assert warp_cost(sweeps, 4) == (3 + 4) * 4 / sweeps.sum()
    # a short last group is left out: the first 2 snakes alone
    assert warp_cost(sweeps[:3], 2) == (3 + 1) * 2 / sweeps[:2].sum()
    assert warp_cost(np.full((8, 3), 2), 8) == 1.0  # equal snakes never wait


def test_substep_stores_count_every_joint_once_and_grow_with_the_solve_effort():
    # 15 spheres, 14 joints: 228 B a sphere and 748 B a joint at no sweep
    assert substep_stores(15, 0, 0) == 15 * 228 + 14 * 748
    assert substep_stores(15, 0, 0) - substep_stores(15, 0, 0, store_masked=False) == 14 * 288
    # a sweep stores every joint's 6 multipliers (24 B), a refactored row its factors (312 B)
    assert substep_stores(15, 1, 0) - substep_stores(15, 0, 0) == 14 * 24
    assert substep_stores(15, 3.5, 10.0) - substep_stores(15, 3.5, 9.0) == 312
    assert substep_stores(3, 0, 0) < substep_stores(15, 0, 0)
