"""bench/phases.py's table of what the warps pay for their slowest snake."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository root, for bench/

from bench.phases import warp_cost  # noqa: E402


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

